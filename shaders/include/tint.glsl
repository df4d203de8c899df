// Per-hair colour variation (src/fur/tint.rs, whose `apply` is the twin): value * R(angle)
// albedo, R the rotation about the grey axis (Rodrigues). The TINT specialization constant
// (constant_id 1) is false without variation, and the albedo is then used as it is.
#ifndef FURPRT_TINT_GLSL
#define FURPRT_TINT_GLSL

layout(constant_id = 1) const bool TINT = false;

vec3 tint(vec2 value_angle, vec3 albedo) {
    const float k = 0.5773502691896258; // 1 / sqrt(3)
    float s = sin(value_angle.y);
    float c = cos(value_angle.y);
    float d = k * (albedo.r + albedo.g + albedo.b);
    vec3 cr = k * vec3(albedo.b - albedo.g, albedo.r - albedo.b, albedo.g - albedo.r);
    return value_angle.x * (albedo * c + cr * s + k * d * (1.0 - c));
}

#endif
