#version 450
// Texture-space relighting: once per voxel per frame, light = sum_i e_i t_i from the transfer
// texture array, stored as (light / 4pi, density) in the lit texture array; with SPECULAR
// (strand.glsl), (light / 4pi, S) with S = sum_i (E Y_i(d)) t_i / 4pi, the strand highlight's
// light. 64 x 64 x 32 texels are shaded instead of pixels x shells, and the fragment cost no
// longer depends on the SH order. The layer count ceil(K/4) is a specialization constant
// (LAYERS). At a level of detail (lod.glsl; push constant lod_group = k > 1) invocation z
// relights only drawn shell z's light shell, the one layer its fragments read. With COMPRESSED
// (constant 3; src/compress/) the array holds per voxel its cluster id (layer 0, x) and M
// weights, and the light is the same dot product against the cluster's projections
// cluster_e (m.e, b_1.e, ...; the host writes them each frame), the id's slot counting 1.
// With PER_SHELL (constant 4) each shell reads its own layers from the shell table.
// With PREFILTER (tools/furprt-shaders; docs/filtering.md, "The prefiltered shells") the lit array is
// (W, weight, W_S, 0), in FORMAT (rgba16f with SPECULAR, else rg16f: (W, weight)); the shells
// take their alpha from the transmittance pairs. Into the lit array the drawn shell alone,
// (L, 1, S, 0), so level 0's light W / weight is the unfiltered one, the highlight's too. Into
// `lit_global`, from which a compute pass builds the lit array's levels 1 and above
// (src/gpu/downsample.rs), the light the column adds: (L A, A, S A, 0), A = T_b - T_a of the
// drawn shell's transmittance pair (`pairs0`).
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require
#define SHELL_IO_NO_PUSH
#define TRANSFER_SHELL_TABLE 5
#include "shell_io.glsl"
#include "transfer_layout.glsl"
#include "strand.glsl"
#include "lod.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
#ifdef PREFILTER
layout(set = 0, binding = 2, FORMAT) uniform writeonly image2DArray lit_out;
layout(set = 0, binding = 6) uniform sampler2DArray pairs0;
layout(set = 0, binding = 7, FORMAT) uniform writeonly image2DArray lit_global;
#else
layout(set = 0, binding = 2, rg16f) uniform writeonly image2DArray lit_out;
#endif

layout(constant_id = 0) const uint LAYERS = 1u; // ceil(K/4) transfer layers per shell
layout(constant_id = 3) const bool COMPRESSED = false;
layout(constant_id = 4) const bool PER_SHELL = false; // the shell table (transfer_layout.glsl)
layout(std430, set = 0, binding = 4) readonly buffer Clusters { vec4 cluster_e[]; };
layout(push_constant) uniform LitPush {
    uint lod_group;   // shells per drawn shell (1: every shell)
    uint lod_offset;  // the density-array layer of the level's first combined opacity
} lp;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    uvec3 dims = uvec3(imageSize(lit_out));
    if (id.x >= dims.x || id.y >= dims.y || id.z * lp.lod_group >= dims.z) {
        return;
    }
    LodShell ls = lod_shell(id.z, lp.lod_group, lp.lod_offset, dims.z);
    uvec3 v = uvec3(id.xy, ls.light_shell);
    ivec2 p = ivec2(v.xy);
    float light = 0.0;
    float shadowed = 0.0;
    // The shell's first layer, fetched once: with COMPRESSED its x is the cluster id.
    uint base = transfer_layer(v.z, LAYERS, 0u);
    uint count = LAYERS;
    if (PER_SHELL) {
        uvec2 row = shell_table[v.z];
        base = row.x;
        count = row.y;
    }
    vec4 first = texelFetch(transfer_tex, ivec3(p, int(base)), 0);
    uint cluster = COMPRESSED ? uint(first.x + 0.5) : 0u;
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        if (j >= count) {
            break;
        }
        vec4 t = j == 0u ? first : texelFetch(transfer_tex, ivec3(p, int(base + j)), 0);
        vec4 e = frame.e[j];
        if (COMPRESSED) {
            e = cluster_e[cluster * LAYERS + j];
            t.x = j == 0u ? 1.0 : t.x;
        }
        light += dot(e, t);
        if (SPECULAR) {
            shadowed += dot(frame.ye[j], t);
        }
    }
#ifdef PREFILTER
    vec2 t = texelFetch(pairs0, ivec3(p, int(ls.alpha_layer)), 0).rg;
    float absorbed = max(t.y - t.x, 0.0);
    vec2 lo = vec2(-F16_MAX), hi = vec2(F16_MAX);
    vec2 l = clamp(vec2(light, shadowed) * INV_4PI, lo, hi);
    vec2 g = clamp(l * absorbed, lo, hi);
    imageStore(lit_out, ivec3(p, int(v.z)), vec4(l.x, 1.0, SPECULAR ? l.y : 0.0, 0.0));
    imageStore(lit_global, ivec3(p, int(v.z)), vec4(g.x, absorbed, SPECULAR ? g.y : 0.0, 0.0));
#else
    float g = SPECULAR ? clamp(shadowed * INV_4PI, -F16_MAX, F16_MAX)
                       : texelFetch(density_tex, ivec3(p, int(v.z)), 0).r;
    imageStore(lit_out, ivec3(p, int(v.z)), vec4(clamp(light * INV_4PI, -F16_MAX, F16_MAX), g, 0.0, 0.0));
#endif
}
