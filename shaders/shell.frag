#version 450
// Shell fragments in one of three modes (MODE, set by tools/furprt-shaders):
// * MODE_FRAGMENT: the paper's reconstruction, light = sum_i e_i t_i over the shell's
//   ceil(K/4) transfer layers (K-term dot product per fragment), alpha from the density. The
//   layer count is a specialization constant (LAYERS), so the loop has a constant trip count
//   and only the scene's K is compiled.
// * MODE_TEXTURE: one fetch of the lit texture (light, density) that lit.comp shaded per voxel
//   this frame.
// * MODE_FLOOR: the raster floor: one density fetch and a constant colour.
// Output colour = fur albedo * light / (4 pi) (see shell_io.glsl), alpha = density (at a level of
// detail, the group's combined opacity: lod.glsl). With SPECULAR, plus the strand highlight
// (strand.glsl): its light S = sum_i (E Y_i(d)) t_i / 4pi in the same loop (fragment), the lit
// texture's g (texture; the density is then fetched), or E / 4pi unshadowed (floor).
// With COMPRESSED (constant 3, fragment mode; src/compress/) the transfer array holds per voxel
// a cluster id and M weights, which cannot be filtered: the fragment fetches the four texels
// the bilinear filter would blend, lights each exactly as lit.comp does (the cluster's
// projections cluster_e against the stored values, the id's slot counting 1), and blends the
// four lights with the filter's weights. The light is linear in the transfer, so this is the
// bilinear filter of the reconstructed transfer, lit. With PER_SHELL (constant 4, fragment
// mode) each shell reads its own layers: the shells are drawn in runs of equal layer counts,
// each run's pipeline specialized to its count (push constants run_shell, run_layer), and a
// fin, whose shell varies per fragment, reads the shell table (transfer_layout.glsl).
// With FIN (shell_fin.vert) the fragment is on a fin: it shows the voxels of shell
// s = floor(height * S) (at a level of detail, the light shell of s's group, with that shell's
// own density: a fin is crossed sideways, one voxel at a time), its alpha times the fin's
// view-angle opacity.
// With PREFILTER (constant 6; docs/filtering.md, "The prefiltered shells") a shell's alpha is
// A / T_b, from one trilinear sample of the transmittance pairs (A, T_b, plain, Y)
// (`trans_tex`): level 0 the shell alone (A its alpha, T_b = 1, Y = 1 - A), levels 1 and
// above the footprint's column (A = T_b - T_a, the light it absorbs there, Y = 0), so the
// blended column telescopes to the footprint's mean. Its light is W over its weight: fragment
// mode's W is the dot product with the renderer's copy of the transfer (`filtered_tex`: level
// 0 plain, above premultiplied by A) over A + Y; texture mode's lit array holds
// (W, weight, W_S, 0), level 0 the shell alone (L, 1, S, 0), above (L A, A, S A, 0), so level
// 0's light, the highlight's too, is the unfiltered one. One path, no branch: llvmpipe runs
// both sides of every branch. Where the shells' footprints slide apart at an angle the alpha
// leans toward the plain filtered opacity (`lean`, the pairs' third channel). A fin keeps its
// own filtered density for alpha. Every
// array is sampled with the derivatives taken at the top (textureGrad), so the level holds in
// the loops below. With LEVEL_ZERO (constant 7: arrays without mips, or a frame in which no
// pixel covers more than a texel, src/render/shells/pipelines.rs) every array is sampled at
// level 0 (textureLod): on llvmpipe a trilinear sampler's level selection costs a fifth of
// the frame even where it picks level 0.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "shell_io.glsl"
#if MODE == MODE_FRAGMENT
#define TRANSFER_SHELL_TABLE 7
#endif
#include "transfer_layout.glsl"
#include "lod.glsl"
#include "tint.glsl"
#include "strand.glsl"

layout(location = 0) in vec2 tile_uv;
#ifdef FIN
layout(location = 1) in float height;        // 0 at the skin, 1 at the fur's top
layout(location = 3) flat in float opacity;
#else
layout(location = 1) flat in uint drawn;     // the drawn shell j (lod.glsl; at level 0, s)
#endif
layout(location = 2) in vec3 patch_pos;
layout(location = 0) out vec4 colour;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;   // r: density per shell
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;  // the bake's texture array
layout(set = 0, binding = 2) uniform sampler2DArray lit_tex;       // rg: light, density (or S);
                                                                   // PREFILTER: W, weight, W_S, 0
layout(set = 0, binding = 4) uniform sampler2DArray tint_tex;      // rg: value, hue angle
layout(set = 0, binding = 5) uniform sampler2DArray tangent_tex;   // xyz: the hairs' mean tangent
layout(set = 0, binding = 8) uniform sampler2DArray trans_tex;     // PREFILTER: A, T_b, plain, Y
layout(set = 0, binding = 9) uniform sampler2DArray filtered_tex;  // the weighted transfer copy
layout(constant_id = 6) const bool PREFILTER = false;
layout(constant_id = 7) const bool LEVEL_ZERO = false;
// The drawn shells stand for groups of shells (a level of detail > 0): in texture mode their
// alpha is the group's combined opacity from the density array, not the lit array's g (the
// light shell's); prefiltered in fragment mode, their light's scale is the light shell's pair.
layout(constant_id = 5) const bool LOD_ALPHA = false;

// The tile coordinates' derivatives.
vec2 uv_dx;
vec2 uv_dy;

// Layer `layer` of `t` at this fragment: the level the derivatives choose.
vec4 fetch(sampler2DArray t, uint layer) {
    if (LEVEL_ZERO) {
        return textureLod(t, vec3(tile_uv, float(layer)), 0.0);
    }
    return textureGrad(t, vec3(tile_uv, float(layer)), uv_dx, uv_dy);
}

// The prefiltered shell's alpha A / T_b for t = (A, T_b).
float prefiltered_alpha(vec2 t) {
    return t.y > 0.0 ? clamp(t.x / t.y, 0.0, 1.0) : 0.0;
}

// 1 / w for the light's weight w: W times it is the shell's light; 0 where it absorbs nothing.
float inv_weight(float w) {
    return w > 0.0 ? 1.0 / w : 0.0;
}

// How far the shells' footprints slide apart over the fur's height against the footprint
// (docs/filtering.md, "At an angle"): rho = H tan(theta) / footprint, along the footprint's
// major axis. The prefiltered columns hold where rho <= 1; past it a ray crosses rho
// footprints of independent hairs, and the weight 1 - 1/rho^3 (fitted to the measurements at
// 30 to 80 degrees) moves the alpha toward the plain filtered opacity `plain`. Computed as
// 1 - q^3 from q^2 = 1 / rho^2 = footprint^2 v_z^2 / (|v_xy / tile|^2 H^2): one square root and
// one division, where each vector instruction costs about a millisecond of a full-screen frame
// on llvmpipe. Looking straight down (v_xy = 0) the weight is 0.
float lean(float alpha, float plain) {
    vec3 v = frame.eye.xyz - patch_pos;
    vec2 s = v.xy / pc.tile_size;
    float height = float(pc.shells) * pc.shell_spacing;
    float foot2 = max(dot(uv_dx, uv_dx), dot(uv_dy, uv_dy));
    float q2 = foot2 * (v.z * v.z) / max(dot(s, s) * (height * height), 1e-30);
    float apart = max(1.0 - q2 * sqrt(q2), 0.0);
    return mix(alpha, plain, apart);
}

#if MODE == MODE_FRAGMENT
layout(constant_id = 0) const uint LAYERS = 1u; // ceil(K/4) transfer layers per shell
layout(constant_id = 3) const bool COMPRESSED = false;
layout(constant_id = 4) const bool PER_SHELL = false; // the shell table (transfer_layout.glsl)
layout(std430, set = 0, binding = 6) readonly buffer Clusters { vec4 cluster_e[]; };

// The light of texel p of shell s of the compressed form (the repeat wrap already applied).
float compressed_light(ivec2 p, uint s) {
    vec4 first = texelFetch(transfer_tex, ivec3(p, int(transfer_layer(s, LAYERS, 0u))), 0);
    uint cluster = uint(first.x + 0.5);
    first.x = 1.0;
    float light = 0.0;
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        vec4 t = j == 0u ? first : texelFetch(transfer_tex, ivec3(p, int(transfer_layer(s, LAYERS, j))), 0);
        light += dot(cluster_e[cluster * LAYERS + j], t);
    }
    return light;
}

// The bilinear filter (repeat wrap, texel centres at half-integers) of compressed_light. The
// wrap is done in float: llvmpipe has no vector integer division.
float compressed_bilinear(vec2 uv, uint s) {
    vec2 size = vec2(textureSize(transfer_tex, 0).xy);
    vec2 p = uv * size - 0.5;
    vec2 b = floor(p);
    vec2 f = p - b;
    vec2 lo = b - size * floor(b / size);
    vec2 hi = lo + 1.0;
    hi -= size * vec2(greaterThanEqual(hi, size));
    ivec2 a = ivec2(lo), c = ivec2(hi);
    return mix(mix(compressed_light(a, s), compressed_light(ivec2(c.x, a.y), s), f.x),
               mix(compressed_light(ivec2(a.x, c.y), s), compressed_light(c, s), f.x), f.y);
}

// Light and highlight light (times 4 pi) of `shell` from the transfer layers of its run: the
// bake's, or with PREFILTER the premultiplied copy.
vec2 transfer_light(uint shell) {
    vec2 light = vec2(0.0);
    if (COMPRESSED) {
        light.x = compressed_bilinear(tile_uv, shell);
        return light;
    }
    uint base = transfer_layer(shell, LAYERS, 0u);
    uint count = LAYERS;
#ifdef FIN
    // A fin's shell varies per fragment: its layers from the table.
    if (PER_SHELL) {
        uvec2 row = shell_table[shell];
        base = row.x;
        count = row.y;
    }
#else
    // The shells are drawn in runs of equal layer counts, LAYERS specialized per run: the
    // loop keeps its constant trip count.
    if (PER_SHELL) {
        base = pc.run_layer + (shell - pc.run_shell) * LAYERS;
    }
#endif
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        if (j >= count) {
            break;
        }
        vec4 t = PREFILTER ? fetch(filtered_tex, base + j) : fetch(transfer_tex, base + j);
        light.x += dot(frame.e[j], t);
        if (SPECULAR) {
            light.y += dot(frame.ye[j], t);
        }
    }
    return light;
}
#endif

void main() {
    uv_dx = dFdx(tile_uv);
    uv_dy = dFdy(tile_uv);
#ifdef FIN
    uint s = min(uint(max(height, 0.0) * float(pc.shells)), pc.shells - 1u);
    LodShell l = lod_shell(s / pc.lod_group, pc.lod_group, pc.lod_offset, pc.shells);
    l.alpha_layer = l.light_shell;
    // The lit texture's g is the light shell's own density (without SPECULAR).
    bool lit_alpha = true;
#else
    LodShell l = lod_shell(drawn, pc.lod_group, pc.lod_offset, pc.shells);
    // At a level of detail the alpha is the group's combined opacity (LOD_ALPHA's pipeline).
    // A specialization constant, not pc.lod_group: llvmpipe evaluates both sides of a select
    // whose sides sample, so a runtime choice fetched the density at level 0 too (+36 % of
    // the texture-mode frame, docs/performance.md).
    bool lit_alpha = !LOD_ALPHA;
#endif
    uint shell = l.light_shell;
    uint alpha_layer = l.alpha_layer;
    if (pc.is_skin == 1u) {
        colour = vec4(frame.skin_colour.rgb, 1.0);
        return;
    }
#if MODE == MODE_FRAGMENT
    float alpha;
    // The light's scale: 1 / (A + Y) of the light shell for the copy.
    float scale = 1.0;
    if (PREFILTER) {
        vec4 t = fetch(trans_tex, alpha_layer);
#ifdef FIN
        alpha = fetch(density_tex, alpha_layer).r;
#else
        alpha = lean(prefiltered_alpha(t.xy), t.z);
#endif
        // The copy is weighted by the light shell's own A: at a level of detail (or in runs
        // of per-shell bands, which serve every level) not the drawn shell's.
        vec4 own = LOD_ALPHA || PER_SHELL ? fetch(trans_tex, shell) : t;
        scale = COMPRESSED ? 1.0 : inv_weight(own.x + own.w);
    } else {
        alpha = fetch(density_tex, alpha_layer).r;
    }
    vec2 light = transfer_light(shell) * (INV_4PI * scale);
    float radiance = light.x;
    float spec_light = light.y;
#elif MODE == MODE_TEXTURE
    float radiance, alpha, spec_light;
    if (PREFILTER) {
        // (W, weight, W_S, 0): the light and the highlight's over their weight.
        vec4 lit = fetch(lit_tex, shell);
        float scale = inv_weight(lit.g);
        radiance = lit.r * scale;
        spec_light = SPECULAR ? lit.b * scale : 0.0;
#ifdef FIN
        alpha = fetch(density_tex, alpha_layer).r;
#else
        // (A, T_b, plain, Y): the alpha and the lean's plain filtered opacity.
        vec4 t = fetch(trans_tex, alpha_layer);
        alpha = lean(prefiltered_alpha(t.xy), t.z);
#endif
    } else {
        vec2 lit = fetch(lit_tex, shell).rg;
        radiance = lit.r;
        // With SPECULAR the lit texture's g is S, not the density.
        alpha = lit_alpha && !SPECULAR ? lit.g : fetch(density_tex, alpha_layer).r;
        spec_light = lit.g;
    }
#else
#ifdef FIN
    float alpha = fetch(density_tex, alpha_layer).r;
#else
    float alpha;
    if (PREFILTER) {
        vec4 t = fetch(trans_tex, alpha_layer);
        alpha = lean(prefiltered_alpha(t.xy), t.z);
    } else {
        alpha = fetch(density_tex, alpha_layer).r;
    }
#endif
    float radiance = 1.0;
    float spec_light = frame.light.w;
#endif
    // Negative light (SH ringing) is clamped to 0; very bright light saturates at F16_MAX.
    vec3 albedo = frame.fur_colour.rgb;
    if (TINT) {
        albedo = tint(fetch(tint_tex, shell).rg, albedo);
    }
    vec3 c = albedo * clamp(radiance, 0.0, F16_MAX);
    // Empty voxels (most of the upper shells) draw nothing: no highlight to compute.
    if (SPECULAR && alpha > 0.0) {
        vec3 t = fetch(tangent_tex, shell).xyz;
        vec3 v = normalize(frame.eye.xyz - patch_pos);
        float lobe = strand(t, frame.light.xyz, v, frame.strand.x, frame.specular.a);
        c += frame.specular.rgb * (clamp(spec_light, 0.0, F16_MAX) * lobe);
    }
#ifdef FIN
    alpha *= opacity;
#endif
    colour = vec4(min(c, vec3(F16_MAX)), alpha);
}
