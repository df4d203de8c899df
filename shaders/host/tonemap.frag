#version 450
// `furprt view`: the linear frame to the window, as `furprt render` writes a PNG
// (`render::tonemap`): exposure, then 1 − exp(−x) per channel, then sRGB encoding — by the
// swapchain's _SRGB format, or here when it has only a UNORM one (SRGB_ENCODE).
layout(constant_id = 0) const bool SRGB_ENCODE = false;
layout(set = 0, binding = 0) uniform sampler2DArray frame;
layout(push_constant) uniform Push {
    float exposure;
} pc;
layout(location = 0) out vec4 out_colour;

vec3 encode(vec3 x) {
    vec3 lo = 12.92 * x;
    vec3 hi = 1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(x, vec3(0.0031308)));
}

void main() {
    vec3 v = texelFetch(frame, ivec3(ivec2(gl_FragCoord.xy), 0), 0).rgb;
    vec3 x = 1.0 - exp(-max(v, vec3(0.0)) * pc.exposure);
    out_colour = vec4(SRGB_ENCODE ? encode(x) : x, 1.0);
}
