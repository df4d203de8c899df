// The strand highlight (src/render/specular.rs explains it; `strand` there is the twin):
// sin(T', H)^p with T' = normalize(T + shift N), N = +z (the surface frame's normal) and
// H = normalize(l + v). The SPECULAR specialization constant (constant_id 2) is false without
// a tangent array, and no highlight is computed.
#ifndef FURPRT_STRAND_GLSL
#define FURPRT_STRAND_GLSL

layout(constant_id = 2) const bool SPECULAR = false;

float strand(vec3 t, vec3 l, vec3 v, float shift, float exponent) {
    float tl = length(t);
    vec3 ts = (tl > 0.0 ? t / tl : t) + vec3(0.0, 0.0, shift);
    ts = dot(ts, ts) > 1e-12 ? normalize(ts) : vec3(0.0, 0.0, 1.0);
    vec3 h = l + v;
    if (dot(h, h) <= 1e-12) {
        return 0.0;
    }
    float th = dot(ts, normalize(h));
    return pow(max(1.0 - th * th, 0.0), 0.5 * exponent);
}

#endif
