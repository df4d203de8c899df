#version 450
// The lit atlas: once per frame, every texel of the mesh's UV chart and every shell relit,
// light = sum_i e_i t_i with e the rotated light of the texel's triangle (mesh_rotate.comp)
// interpolated at the texel's centre and t the tile's transfer at UV0 * repeat (UV0 there from
// the map: the atlas may be a chart apart from UV0, src/mesh/chart.rs); stored as
// (light / 4pi, density), so each shell fragment does one fetch (docs/meshes.md). One
// invocation per texel walks all shells, reusing its interpolated light. BANDS is a
// specialization constant; ALIGNED (1 when the atlas is UV0 and tile size x repeat is whole in
// u and v, so every atlas texel centre is a tile texel centre) reads the tile with texelFetch
// instead of bilinear samples that would land on texel centres anyway. With SPECULAR (strand.glsl), g holds
// the strand highlight's light S = E / 4pi * sum_i Y_i(d) t_i instead of the density, d the
// direction of the interpolated rotated light's first band (sh/dominant.rs). At a level of
// detail (lod.glsl; push constant lod_group = k > 1) only the drawn shells' light shells are
// relit, the layers their fragments read.
// With PREFILTER (tools/furprt-shaders; docs/filtering.md, "Meshes") the atlas is (W, weight, W_S, 0), in
// FORMAT (rgba16f with the highlight, else rg16f: (W, weight), W_S then unread):
// level 0 the shell alone (L, 1, S, 0), and `column` the light the footprint's column adds
// (L A, A, S A, 0) with A = T_b - T_a of the light shell (the tile's pairs at level 0), from
// which a compute pass builds levels 1 and above. An uncovered texel is zero in both, so a
// coarser texel's W / weight is the light of the chart texels it covers alone.
#extension GL_GOOGLE_include_directive : require
#define SHELL_IO_NO_PUSH
#define SHELL_IO_NO_FRAME
#define MESH_IO_NO_PUSH
#include "shell_io.glsl"
#include "mesh_io.glsl"
#include "transfer_layout.glsl"
#include "strand.glsl"
#include "sh.glsl"
#include "lod.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int BANDS = 1;
layout(constant_id = 1) const uint ALIGNED = 0u;
const uint LAYERS = TRANSFER_LAYERS(uint(BANDS * BANDS));
layout(push_constant) uniform AtlasPush {
    uint lod_group;   // shells per drawn shell (1: every shell)
} ap;

struct AtlasTexel {
    uvec4 v;    // the triangle's vertices; v.x = 0xffffffff: no triangle
    vec4 bary;  // barycentrics of v.y and v.z
};

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
layout(std430, set = 0, binding = 3) readonly buffer Local { vec4 local_env[]; };
layout(std430, set = 0, binding = 4) readonly buffer Map { AtlasTexel atlas[]; };
#ifdef PREFILTER
layout(set = 0, binding = 5, FORMAT) uniform writeonly image2DArray lit_out;
layout(set = 0, binding = 6) uniform sampler2DArray pairs_tex;   // (T_a, T_b) per layer, level 0
layout(set = 0, binding = 7, FORMAT) uniform writeonly image2DArray column;
#else
layout(set = 0, binding = 5, rg16f) uniform writeonly image2DArray lit_out;
#endif

void main() {
    ivec3 size = imageSize(lit_out);
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= size.x || p.y >= size.y) {
        return;
    }
    AtlasTexel a = atlas[p.y * size.x + p.x];
    if (a.v.x == 0xffffffffu) {
        for (int s = 0; s < size.z; ++s) {
            imageStore(lit_out, ivec3(p, s), vec4(0.0));
#ifdef PREFILTER
            imageStore(column, ivec3(p, s), vec4(0.0));
#endif
        }
        return;
    }
    float w0 = 1.0 - a.bary.x - a.bary.y;
    vec4 e[16];
    for (uint j = 0u; j < LAYERS; ++j) {
        e[j] = w0 * local_env[a.v.x * LAYERS + j] + a.bary.x * local_env[a.v.y * LAYERS + j]
             + a.bary.y * local_env[a.v.z * LAYERS + j];
    }
    // UV0 at the texel's centre (atlas.rs): the texel centre itself when the atlas is UV0.
    vec2 tile_uv = (ALIGNED == 1u ? (vec2(p) + 0.5) / vec2(size.xy) : a.bary.zw) * mesh.fur.yz;
    ivec2 tile = textureSize(transfer_tex, 0).xy;
    // The tile texel under this atlas texel (scalar remainders: llvmpipe has no vector
    // integer division).
    ivec2 q = ivec2(p.x % tile.x, p.y % tile.y);
    // The highlight's E Y_i(d) / 4pi (zero without SPECULAR or without a first band).
    float y[SH_MAX_COEFFS];
    for (int i = 0; i < SH_MAX_COEFFS; ++i) {
        y[i] = 0.0;
    }
    vec3 d = vec3(-e[0].w, -e[0].y, e[0].z);
    if (SPECULAR && dot(d, d) > 0.0) {
        sh_eval(normalize(d), BANDS, y);
        for (int i = 0; i < BANDS * BANDS; ++i) {
            y[i] *= mesh.light.w;
        }
    }
    for (uint j = 0u; j * ap.lod_group < uint(size.z); ++j) {
        int s = int(lod_shell(j, ap.lod_group, 0u, uint(size.z)).light_shell);
        float light = 0.0;
        float shadowed = 0.0;
        float density;
        for (uint j = 0u; j < LAYERS; ++j) {
            vec4 t = ALIGNED == 1u
                ? texelFetch(transfer_tex, ivec3(q, int(transfer_layer(uint(s), LAYERS, j))), 0)
                : textureLod(transfer_tex, vec3(tile_uv, float(transfer_layer(uint(s), LAYERS, j))), 0.0);
            light += dot(e[j], t);
            if (SPECULAR) {
                uint b = 4u * j;
                shadowed += dot(vec4(y[b], y[b + 1u], y[b + 2u], y[b + 3u]), t);
            }
        }
#ifdef PREFILTER
        vec2 t = ALIGNED == 1u ? texelFetch(pairs_tex, ivec3(q, s), 0).rg
                               : textureLod(pairs_tex, vec3(tile_uv, float(s)), 0.0).rg;
        float absorbed = max(t.y - t.x, 0.0);
        float l = clamp(light * INV_4PI, -F16_MAX, F16_MAX);
        float sl = SPECULAR ? clamp(shadowed, -F16_MAX, F16_MAX) : 0.0;
        imageStore(lit_out, ivec3(p, s), vec4(l, 1.0, sl, 0.0));
        imageStore(column, ivec3(p, s), vec4(l * absorbed, absorbed, sl * absorbed, 0.0));
        continue;
#endif
        if (SPECULAR) {
            density = shadowed;
        } else if (ALIGNED == 1u) {
            density = texelFetch(density_tex, ivec3(q, s), 0).r;
        } else {
            density = textureLod(density_tex, vec3(tile_uv, float(s)), 0.0).r;
        }
        imageStore(lit_out, ivec3(p, s), vec4(clamp(light * INV_4PI, -F16_MAX, F16_MAX), clamp(density, -F16_MAX, F16_MAX), 0.0, 0.0));
    }
}
