// The mesh shells' and fins' shading (MODE and LAYERS set by tools/furprt-shaders): colour = fur albedo *
// light / (4 pi), alpha = density, as on the patch (shell.frag). The including shader declares
// the textures (density_tex, transfer_tex, lit_tex), the MeshFrame block and, with LAYERS > 0,
// the interpolated rotated light env[LAYERS].
// * MODE_FRAGMENT: light = sum_j dot(env_j, transfer_j): LAYERS transfer fetches.
// * MODE_TEXTURE: one fetch of the lit atlas (mesh_lit.comp) at the atlas UV: (light, density);
//   prefiltered (W, weight, W_S, 0), the alpha from trans_tex.
// * MODE_FLOOR: one density fetch and a constant colour (the raster floor).
// With SPECULAR (strand.glsl), plus the strand highlight from the interpolated surface-frame
// light and view directions: its light S = E / 4pi * sum_i Y_i(l) t_i (fragment: Y evaluated per
// fragment), the lit atlas's g (texture; the density is then fetched), or E / 4pi (floor).
#ifndef FURPRT_MESH_SHADE_GLSL
#define FURPRT_MESH_SHADE_GLSL

#include "mask.glsl"

// MIPS (constant 7): the arrays have mip chains (`mip` and `prefiltered`,
// docs/filtering.md), sampled at the level the fragment's derivatives choose (textureGrad,
// the derivatives taken once in mesh_shade, in uniform control flow); else (no mips, or a
// level-zero frame: src/render/mesh/level_zero.rs) every array is sampled at an explicit
// level 0, which on llvmpipe costs less than letting the sampler choose it. PREFILTER (constant 6): the prefiltered shells, alpha A / T_b from the
// tile's (A, T_b, plain, Y) array and, in texture mode, light W / weight from the atlas.
layout(constant_id = 6) const bool PREFILTER = false;
layout(constant_id = 7) const bool MIPS = false;
layout(set = 0, binding = 14) uniform sampler2DArray trans_tex;  // PREFILTER: A, T_b, plain, Y

vec2 tile_dx, tile_dy, atlas_dx, atlas_dy;

// Layer p.z of tile array t at tile coordinates p.xy (d = 1), or of a map at UV0 (d = the
// repeat).
vec4 tile_fetch(sampler2DArray t, vec3 p, vec2 d) {
    if (!MIPS) {
        return textureLod(t, p, 0.0);
    }
    return textureGrad(t, p, tile_dx / d, tile_dy / d);
}

vec4 atlas_fetch(sampler2DArray t, vec3 p) {
    if (!MIPS) {
        return textureLod(t, p, 0.0);
    }
    return textureGrad(t, p, atlas_dx, atlas_dy);
}

// How far the shells' footprints slide apart over the fur's height H against the footprint
// (docs/filtering.md, "At an angle" and "Meshes"): 1 / rho^2 = foot^2 / (H^2 sin^2 theta),
// foot the pixel's width across the ray here (pc.pixel per unit of clip w: exact for
// perspective and orthographic projections), theta the angle between the view ray v and the
// normal n (with the highlight both in the surface frame, n = z; else both in the world). The
// weight 1 - 1/rho^3 moves the alpha toward the plain filtered opacity, as on the patch.
float mesh_lean(float alpha, float plain, vec3 n, vec3 v, float height) {
    float vv = dot(v, v) * dot(n, n);
    float vn = dot(v, n);
    float foot = pc.pixel / gl_FragCoord.w;
    float q2 = foot * foot * vv / max((vv - vn * vn) * (height * height), 1e-30);
    float apart = max(1.0 - q2 * sqrt(q2), 0.0);
    return mix(alpha, plain, apart);
}

// Specialization constants, so that the density is fetched only where it is read (llvmpipe
// evaluates both sides of a select whose sides sample): LOD_ALPHA, the shells of a level of
// detail > 0 (their alpha is the group's combined opacity); ATLAS_APART, a lit atlas on a chart
// apart from UV0 (its density would blur the hairs; src/render/mesh/mod.rs).
layout(constant_id = 4) const bool LOD_ALPHA = false;
layout(constant_id = 5) const bool ATLAS_APART = false;

// The maps over the UV chart (src/render/mesh/maps.rs): 1x1 white where none is given.
layout(set = 0, binding = 5) uniform sampler2DArray length_map;
layout(set = 0, binding = 6) uniform sampler2DArray density_map;
layout(set = 0, binding = 7) uniform sampler2DArray colour_map;
layout(set = 0, binding = 8) uniform sampler2DArray tint_tex;   // tint.glsl: value, hue angle
layout(set = 0, binding = 9) uniform sampler2DArray tangent_tex; // xyz: the hairs' mean tangent

#include "tint.glsl"
#include "strand.glsl"
#include "sh.glsl"

#if MODE == MODE_FRAGMENT
// The most bands LAYERS transfer layers hold (bands^2 <= 4 LAYERS): the highlight's Y(d) is
// evaluated to this compile-time count (so its loops unroll and y is indexed by constants),
// then zeroed past the frame's bands^2 (mesh.counts.w).
#if LAYERS >= 16
#define LAYER_BANDS 8
#elif LAYERS >= 13
#define LAYER_BANDS 7
#elif LAYERS >= 9
#define LAYER_BANDS 6
#elif LAYERS >= 7
#define LAYER_BANDS 5
#elif LAYERS >= 4
#define LAYER_BANDS 4
#elif LAYERS >= 3
#define LAYER_BANDS 3
#else
#define LAYER_BANDS 2
#endif
#endif

// The shaded fur at tile coordinates `uvs.xy` (the lit atlas's at `uvs.zw`), lit as shell
// `shell`, with alpha from density layer `alpha_layer` (with `lod_alpha`; else the shell's own
// density; PREFILTER: the prefiltered alpha of that layer, a fin's its plain filtered
// density), then the maps: alpha times the density map, compressed by the length map L
// (1 - (1 - alpha)^L; skipped at L = 1, so white maps change no bit), colour times the colour
// map.
vec4 mesh_shade(vec4 uvs, uint shell, uint alpha_layer, bool lod_alpha, vec4 spec_lm, vec3 spec_v) {
    vec3 spec_l = spec_lm.xyz;
    vec2 tile_uv = uvs.xy;
    tile_dx = dFdx(uvs.xy);
    tile_dy = dFdy(uvs.xy);
    atlas_dx = dFdx(uvs.zw);
    atlas_dy = dFdy(uvs.zw);
    vec2 one = vec2(1.0);
    vec3 chart = vec3(tile_uv / mesh.fur.yz, 0.0);
    float len = tile_fetch(length_map, chart, mesh.fur.yz).r;
    float alpha;
    if (PREFILTER) {
#ifdef MESH_FIN
        // A fin is crossed sideways: its own plain filtered density.
        alpha = tile_fetch(density_tex, vec3(tile_uv, float(alpha_layer)), one).r;
#else
        vec4 t = tile_fetch(trans_tex, vec3(tile_uv, float(alpha_layer)), one);
        float a = t.y > 0.0 ? clamp(t.x / t.y, 0.0, 1.0) : 0.0;
        // The view ray and the normal: the surface frame's with the highlight, else the
        // world's (mesh_shell.vert).
        vec3 n = SPECULAR ? vec3(0.0, 0.0, 1.0) : spec_l;
        alpha = mesh_lean(a, t.z, n, spec_v, mesh.fur.x * len);
#endif
    }
#if MODE == MODE_TEXTURE
    float radiance, spec_light;
    if (PREFILTER) {
        // (W, weight, W_S, 0): mesh_lit.comp.
        vec4 lit = atlas_fetch(lit_tex, vec3(uvs.zw, float(shell)));
        float scale = lit.g > 0.0 ? 1.0 / lit.g : 0.0;
        radiance = lit.r * scale;
        spec_light = lit.b * scale;
    } else {
        vec2 lit = atlas_fetch(lit_tex, vec3(uvs.zw, float(shell))).rg;
        // With SPECULAR the atlas's g is S, not the density. On a chart apart from UV0 the
        // atlas has fewer texels over the surface than the tile: its density would blur the
        // hairs, so the density is read at the tile's own resolution (the light varies
        // slowly).
        bool own_density = lod_alpha || SPECULAR || ATLAS_APART;
        alpha = own_density ? tile_fetch(density_tex, vec3(tile_uv, float(alpha_layer)), one).r : lit.g;
        radiance = lit.r;
        spec_light = lit.g;
    }
#else
    if (!PREFILTER) {
        alpha = tile_fetch(density_tex, vec3(tile_uv, float(alpha_layer)), one).r;
    }
#endif
#if MODE == MODE_FRAGMENT
    float y[SH_MAX_COEFFS];
    [[unroll]] for (int i = 0; i < SH_MAX_COEFFS; ++i) {
        y[i] = 0.0;
    }
    // Empty voxels (most of the upper shells) draw nothing: no highlight to compute.
    if (SPECULAR && alpha > 0.0 && dot(spec_l, spec_l) > 0.0) {
        sh_eval(normalize(spec_l), LAYER_BANDS, y);
        int k = int(mesh.counts.w * mesh.counts.w);
        [[unroll]] for (int i = 0; i < LAYER_BANDS * LAYER_BANDS; ++i) {
            y[i] = i < k ? y[i] : 0.0;
        }
    }
    float light = 0.0;
    float shadowed = 0.0;
    [[unroll]] for (uint j = 0u; j < uint(LAYERS); ++j) {
        vec4 t = tile_fetch(transfer_tex, vec3(tile_uv, float(transfer_layer(shell, uint(LAYERS), j))), one);
        light += dot(env[j], t);
        if (SPECULAR) {
            uint b = 4u * j;
            shadowed += dot(vec4(y[b], y[b + 1u], y[b + 2u], y[b + 3u]), t);
        }
    }
    // Prefiltered, the transfer is the renderer's copy, weighted above level 0 by the light the
    // shell absorbs (src/render/filtered_transfer.rs): the light is W / (A + Y) of the light
    // shell's pair, as on the patch (shell.frag).
    float scale = 1.0;
    if (PREFILTER) {
        vec4 own = tile_fetch(trans_tex, vec3(tile_uv, float(shell)), one);
        scale = own.x + own.w > 0.0 ? 1.0 / (own.x + own.w) : 0.0;
    }
    float radiance = light * (INV_4PI * scale);
    float spec_light = mesh.light.w * shadowed * scale;
#elif MODE == MODE_FLOOR
    float radiance = 1.0;
    float spec_light = mesh.light.w;
#endif
    alpha *= tile_fetch(density_map, chart, mesh.fur.yz).r;
    if (MASK) {
        alpha *= spec_lm.w;  // the fur mask (mask.glsl)
    }
    if (len != 1.0) {
        alpha = len > 0.0 ? 1.0 - pow(1.0 - alpha, len) : 0.0;
    }
    vec3 albedo = mesh.fur_colour.rgb;
    if (TINT) {
        albedo = tint(tile_fetch(tint_tex, vec3(tile_uv, float(shell)), one).rg, albedo);
    }
    albedo *= tile_fetch(colour_map, chart, mesh.fur.yz).rgb;
    vec3 c = albedo * clamp(radiance, 0.0, F16_MAX);
    if (SPECULAR && alpha > 0.0 && dot(spec_l, spec_l) > 0.0 && dot(spec_v, spec_v) > 0.0) {
        vec3 t = tile_fetch(tangent_tex, vec3(tile_uv, float(shell)), one).xyz;
        float lobe = strand(t, normalize(spec_l), normalize(spec_v), mesh.strand.x, mesh.specular.a);
        c += mesh.specular.rgb * (clamp(spec_light, 0.0, F16_MAX) * lobe);
    }
    return vec4(min(c, vec3(F16_MAX)), alpha);
}

#endif
