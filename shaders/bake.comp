#version 450
// Pass 2 of the GPU bake (the paper's §2.2-2.3): one invocation per voxel marches toward
// directions [first_dir, first_dir + dir_count) (eq. 4) and accumulates
// t_i = sum_d T(x, d) * w_d * Y_i(d) in registers.
// * Each dispatch covers voxels [first_voxel, first_voxel + voxel_count), so a long bake is
//   split across submissions.
// * Directions come in batches only where the driver caps loop iterations per invocation
//   (llvmpipe stops every loop of a shader after 65535 iterations in total): a batch that is
//   not the first reads the f32 accumulator back, one that is not the last writes it. With one
//   batch (real GPUs) nothing reads or rewrites an accumulator.
// * The last batch stores ceil(K/4) RGBA texels: layer = shell * ceil(K/4) + i/4, channel i % 4.
// * The density and the SH table are read through r32f texel views: on llvmpipe a texel fetch
//   is a plain gather, where a storage-buffer load is a masked scalar load per lane (about 15 %
//   of the march's time; the same bits).
// OUT_FORMAT is rgba32f or rgba16f (set by tools/furprt-shaders).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "sh.glsl"
#include "transfer_layout.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Directions { vec4 dirs[]; };
layout(set = 0, binding = 1) uniform samplerBuffer ytab; // r32f
layout(set = 0, binding = 2) uniform samplerBuffer density; // r32f
layout(set = 0, binding = 3, OUT_FORMAT) uniform writeonly image2DArray transfer_out;
layout(std430, set = 0, binding = 4) buffer Accumulator { float acc_buf[]; };

#include "march.glsl"

// The coefficient count is a specialization constant: the accumulator holds exactly the
// scene's K values (padded to whole texels) and every K loop has a constant trip count.
layout(constant_id = 0) const int NUM_COEFFS = 25;
const int LAYERS = TRANSFER_LAYERS(NUM_COEFFS);

#define FLAG_FIRST_BATCH 1u
#define FLAG_LAST_BATCH 2u

layout(push_constant) uniform Push {
    uvec3 dims;        // width, height, shells
    uint num_dirs;
    vec3 size;         // texel, texel, shell spacing (world units)
    float absorption;  // the paper's r
    float max_len;
    uint skin;
    uint first_voxel;
    uint voxel_count;
    int num_coeffs;
    uint layers_per_shell;
    uint first_dir;
    uint dir_count;
    uint flags;
} pc;

void main() {
    uint local = gl_GlobalInvocationID.x;
    if (local >= pc.voxel_count) {
        return;
    }
    uint v = pc.first_voxel + local;
    uint plane = pc.dims.x * pc.dims.y;
    uvec3 voxel = uvec3(v % pc.dims.x, (v % plane) / pc.dims.x, v / plane);
    const int k = NUM_COEFFS;
    uint base = v * uint(k);

    float acc[LAYERS * 4];
    [[unroll]] for (int i = 0; i < LAYERS * 4; ++i) {
        acc[i] = 0.0;
    }
    if ((pc.flags & FLAG_FIRST_BATCH) == 0u) {
        [[unroll]] for (int i = 0; i < k; ++i) {
            acc[i] = acc_buf[base + uint(i)];
        }
    }
    for (uint d = pc.first_dir; d < pc.first_dir + pc.dir_count; ++d) {
        float path = march_optical_path(voxel, dirs[d].xyz, pc.dims, pc.size, pc.max_len, pc.skin);
        if (path < 0.0) {
            continue; // blocked by the skin: T = 0
        }
        float tr = path == 0.0 ? 1.0 : exp(-pc.absorption * path);
        if (tr == 0.0) {
            continue;
        }
        uint row = d * uint(k);
        [[unroll]] for (int i = 0; i < k; ++i) {
            acc[i] += tr * texelFetch(ytab, int(row + uint(i))).r;
        }
    }
    if ((pc.flags & FLAG_LAST_BATCH) == 0u) {
        [[unroll]] for (int i = 0; i < k; ++i) {
            acc_buf[base + uint(i)] = acc[i];
        }
        return;
    }
    // Padding entries stay 0, so unused channels of the last layer store 0.
    [[unroll]] for (int j = 0; j < LAYERS; ++j) {
        vec4 texel = vec4(acc[4 * j], acc[4 * j + 1], acc[4 * j + 2], acc[4 * j + 3]);
        imageStore(transfer_out, ivec3(voxel.x, voxel.y, transfer_layer(voxel.z, uint(LAYERS), uint(j))), texel);
    }
}
