#version 450
// Shell fragments in one of three modes (MODE, set by build.rs):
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
// With PREFILTER (constant 6; docs/filtering.md, "The prefiltered shells") the shells hold
// their look at every distance. Where the level of detail of the tile's sampling, lambda, is
// at most 0 the fragment is the one above, from level 0 (textureLod). From lambda = 1 on it is
// the prefiltered shell, from levels >= 1 (the derivatives scaled up where lambda < 1): alpha
// 1 - T_a / T_b from the filtered transmittance pair (`trans_tex`) and light W / (T_b - T_a),
// the filtered light the shell adds over the light it absorbs, so the blended column
// telescopes to the footprint's mean. W is the lit array's b (texture), or the dot product
// with the renderer's premultiplied copy of the transfer (`filtered_tex`, fragment). Between
// the two, both are mixed by lambda. A fin keeps its own filtered density for alpha. Every
// array is sampled with explicit derivatives or level (textureGrad, textureLod), so the level
// holds in the branches and loops below.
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
layout(set = 0, binding = 2) uniform sampler2DArray lit_tex;       // rg: light, density (or S)
                                                                   // ba (PREFILTER): W, W_spec
layout(set = 0, binding = 4) uniform sampler2DArray tint_tex;      // rg: value, hue angle
layout(set = 0, binding = 5) uniform sampler2DArray tangent_tex;   // xyz: the hairs' mean tangent
layout(set = 0, binding = 8) uniform sampler2DArray trans_tex;     // rg: T_a, T_b (PREFILTER)
layout(set = 0, binding = 9) uniform sampler2DArray filtered_tex;  // premultiplied transfer
layout(constant_id = 6) const bool PREFILTER = false;
#if MODE == MODE_TEXTURE
// The drawn shells stand for groups of shells (a level of detail > 0): their alpha is the
// group's combined opacity from the density array, not the lit array's g (the light shell's).
layout(constant_id = 5) const bool LOD_ALPHA = false;
#else
const bool LOD_ALPHA = false;
#endif

// The tile coordinates' derivatives, and (PREFILTER) those scaled to a level of at least 1.
vec2 uv_dx;
vec2 uv_dy;
vec2 pre_dx;
vec2 pre_dy;

// Layer `layer` of `t` at this fragment: the level the derivatives choose.
vec4 fetch(sampler2DArray t, uint layer) {
    return textureGrad(t, vec3(tile_uv, float(layer)), uv_dx, uv_dy);
}

// As `fetch` for the unfiltered look: with PREFILTER level 0 alone.
vec4 fetch_base(sampler2DArray t, uint layer) {
    vec3 p = vec3(tile_uv, float(layer));
    return PREFILTER ? textureLod(t, p, 0.0) : textureGrad(t, p, uv_dx, uv_dy);
}

// As `fetch` from levels >= 1: the prefiltered shells.
vec4 fetch_pre(sampler2DArray t, uint layer) {
    return textureGrad(t, vec3(tile_uv, float(layer)), pre_dx, pre_dy);
}

// What a shell shows: its alpha, its light (radiance) and the highlight's light.
struct Shade {
    float alpha;
    float radiance;
    float spec;
};

// The prefiltered shell's alpha 1 - T_a / T_b for its filtered pair t = (T_a, T_b).
float prefiltered_alpha(vec2 t) {
    return t.y > 0.0 ? clamp((t.y - t.x) / t.y, 0.0, 1.0) : 0.0;
}

// 1 / (T_b - T_a): W times it is the shell's light; 0 where it absorbs nothing.
float inv_absorbed(vec2 t) {
    float a = t.y - t.x;
    return a > 0.0 ? 1.0 / a : 0.0;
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

// Light and highlight light (times 4 pi) of `shell` from the transfer layers of its run, from
// `tex` at the base level (`pre` false) or the prefiltered levels.
vec2 transfer_light(uint shell, bool pre) {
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
        vec4 t = pre ? fetch_pre(filtered_tex, base + j) : fetch_base(transfer_tex, base + j);
        light.x += dot(frame.e[j], t);
        if (SPECULAR) {
            light.y += dot(frame.ye[j], t);
        }
    }
    return light;
}
#endif

// The unfiltered shell (or, with mips but without PREFILTER, its plain mips).
Shade shade_base(uint shell, uint alpha_layer, bool lit_alpha) {
    Shade r;
#if MODE == MODE_FRAGMENT
    r.alpha = fetch_base(density_tex, alpha_layer).r;
    vec2 light = transfer_light(shell, false) * INV_4PI;
    r.radiance = light.x;
    r.spec = light.y;
#elif MODE == MODE_TEXTURE
    vec2 lit = fetch_base(lit_tex, shell).rg;
    r.radiance = lit.r;
    // With SPECULAR the lit texture's g is S, not the density.
    r.alpha = lit_alpha && !SPECULAR ? lit.g : fetch_base(density_tex, alpha_layer).r;
    r.spec = lit.g;
#else
    r.alpha = fetch_base(density_tex, alpha_layer).r;
    r.radiance = 1.0;
    r.spec = frame.light.w;
#endif
    return r;
}

// How far the shells' footprints slide apart over the fur's height against the footprint
// (docs/filtering.md, "At an angle"): rho = H tan(theta) / footprint, along the footprint's
// major axis. The prefiltered columns hold where rho <= 1; past it a ray crosses rho
// footprints of independent hairs, and the returned weight 1 - 1/rho^3 (fitted to the
// measurements at 30 to 80 degrees) moves the alpha toward the shell's own filtered opacity.
float decorrelation() {
    vec3 v = frame.eye.xyz - patch_pos;
    float height = float(pc.shells) * pc.shell_spacing;
    vec2 shift = v.xy / max(abs(v.z), 1e-6 * length(v)) * height / pc.tile_size;
    float foot = max(length(pre_dx), length(pre_dy));
    float rho = length(shift) / max(foot, 1e-20);
    return rho > 1.0 ? 1.0 - 1.0 / (rho * rho * rho) : 0.0;
}

// The prefiltered shell: `pair_layer` is the drawn shell's density-array layer (its group's
// pair), `shell` its light shell.
Shade shade_pre(uint shell, uint pair_layer) {
    Shade r;
    vec2 t = fetch_pre(trans_tex, pair_layer).rg;
#ifdef FIN
    r.alpha = fetch_pre(density_tex, shell).r;
#else
    r.alpha = prefiltered_alpha(t);
    float apart = decorrelation();
    if (apart > 0.0) {
        r.alpha = mix(r.alpha, fetch_pre(density_tex, pair_layer).r, apart);
    }
#endif
#if MODE == MODE_FRAGMENT
    // The copy is premultiplied by the light shell's own pair (at level 0, the drawn shell's).
    vec2 own = pair_layer == shell ? t : fetch_pre(trans_tex, shell).rg;
    float scale = COMPRESSED ? 1.0 : inv_absorbed(own);
    vec2 light = transfer_light(shell, !COMPRESSED) * (INV_4PI * scale);
    r.radiance = light.x;
    r.spec = light.y;
#elif MODE == MODE_TEXTURE
    vec2 w = fetch_pre(lit_tex, shell).ba;
    float scale = inv_absorbed(t);
    r.radiance = w.x * scale;
    r.spec = w.y * scale;
#else
    r.radiance = 1.0;
    r.spec = frame.light.w;
#endif
    return r;
}

void main() {
    uv_dx = dFdx(tile_uv);
    uv_dy = dFdy(tile_uv);
    // 0: the base look alone, 1: the prefiltered shell alone.
    float w = 0.0;
    if (PREFILTER) {
        float lambda = textureQueryLod(density_tex, tile_uv).y;
        w = clamp(lambda, 0.0, 1.0);
        float up = exp2(max(1.0 - lambda, 0.0));
        pre_dx = uv_dx * up;
        pre_dy = uv_dy * up;
    }
#ifdef FIN
    uint s = min(uint(max(height, 0.0) * float(pc.shells)), pc.shells - 1u);
    LodShell l = lod_shell(s / pc.lod_group, pc.lod_group, pc.lod_offset, pc.shells);
    // The group's layer (its transmittance pair); the fin's alpha is the light shell's own.
    uint pair_layer = l.alpha_layer;
    l.alpha_layer = l.light_shell;
    // The lit texture's g is the light shell's own density (without SPECULAR).
    bool lit_alpha = true;
#else
    LodShell l = lod_shell(drawn, pc.lod_group, pc.lod_offset, pc.shells);
    uint pair_layer = l.alpha_layer;
    // At a level of detail the alpha is the group's combined opacity (LOD_ALPHA's pipeline).
    // A specialization constant, not pc.lod_group: llvmpipe evaluates both sides of a select
    // whose sides sample, so a runtime choice fetched the density at level 0 too (+36 % of
    // the texture-mode frame, docs/performance.md).
    bool lit_alpha = !LOD_ALPHA;
#endif
    uint shell = l.light_shell;
    if (pc.is_skin == 1u) {
        colour = vec4(frame.skin_colour.rgb, 1.0);
        return;
    }
    Shade b = Shade(0.0, 0.0, 0.0);
    Shade p = Shade(0.0, 0.0, 0.0);
    if (w < 1.0) {
        b = shade_base(shell, l.alpha_layer, lit_alpha);
    }
    if (w > 0.0) {
        p = shade_pre(shell, pair_layer);
    }
    // Between the two looks, a mix of what each shell adds (alpha times light).
    float alpha = mix(b.alpha, p.alpha, w);
    float radiance = b.radiance;
    float spec_light = b.spec;
    if (PREFILTER && w > 0.0) {
        float inv = alpha > 0.0 ? 1.0 / alpha : 0.0;
        radiance = mix(b.alpha * b.radiance, p.alpha * p.radiance, w) * inv;
        spec_light = mix(b.alpha * b.spec, p.alpha * p.spec, w) * inv;
    }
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
