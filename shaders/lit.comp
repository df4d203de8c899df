#version 450
// Texture-space relighting: once per voxel per frame, light = sum_i e_i t_i from the transfer
// texture array, stored as (light / 4pi, density) in the lit texture array.
// 64 x 64 x 32 texels are shaded instead of pixels x shells, and the fragment cost no longer
// depends on the SH order. The layer count ceil(K/4) is a specialization constant (LAYERS).
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require
#define SHELL_IO_NO_PUSH
#include "shell_io.glsl"
#include "transfer_layout.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 2, rg16f) uniform writeonly image2DArray lit_out;

layout(constant_id = 0) const uint LAYERS = 1u; // ceil(K/4) transfer layers per shell

void main() {
    uvec3 v = gl_GlobalInvocationID;
    uvec3 dims = uvec3(imageSize(lit_out));
    if (v.x >= dims.x || v.y >= dims.y || v.z >= dims.z) {
        return;
    }
    ivec2 p = ivec2(v.xy);
    float light = 0.0;
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        light += dot(frame.e[j], texelFetch(transfer_tex, ivec3(p, int(transfer_layer(v.z, LAYERS, j))), 0));
    }
    float density = texelFetch(density_tex, ivec3(p, int(v.z)), 0).r;
    imageStore(lit_out, ivec3(p, int(v.z)), vec4(clamp(light * INV_4PI, -F16_MAX, F16_MAX), density, 0.0, 0.0));
}
