#version 450
// Pass 1 of the GPU bake: the weighted SH table ytab[d * K + i] = w_d * Y_i(dir_d), once per
// direction, so the per-voxel pass reads it instead of re-evaluating the basis per voxel.
// Also used by the tests to check the GLSL basis against the Rust one.
#extension GL_GOOGLE_include_directive : require
#include "sh.glsl"

layout(local_size_x = 64) in;

// xyz: unit direction, w: quadrature weight.
layout(std430, set = 0, binding = 0) readonly buffer Directions { vec4 dirs[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Table { float ytab[]; };

layout(push_constant) uniform Push {
    uint num_dirs;
    int bands;
} pc;

void main() {
    uint d = gl_GlobalInvocationID.x;
    if (d >= pc.num_dirs) {
        return;
    }
    float y[SH_MAX_COEFFS];
    vec4 dw = dirs[d];
    sh_eval(dw.xyz, pc.bands, y);
    int k = pc.bands * pc.bands;
    for (int i = 0; i < k; ++i) {
        ytab[d * uint(k) + uint(i)] = dw.w * y[i];
    }
}
