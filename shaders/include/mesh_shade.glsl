// The mesh shells' and fins' shading (MODE and LAYERS set by build.rs): colour = fur albedo *
// light / (4 pi), alpha = density, as on the patch (shell.frag). The including shader declares
// the textures (density_tex, transfer_tex, lit_tex), the MeshFrame block and, with LAYERS > 0,
// the interpolated rotated light env[LAYERS].
// * MODE_FRAGMENT: light = sum_j dot(env_j, transfer_j): LAYERS transfer fetches.
// * MODE_TEXTURE: one fetch of the lit atlas (mesh_lit.comp) at the chart UV: (light, density).
// * MODE_FLOOR: one density fetch and a constant colour (the raster floor).
#ifndef FURPRT_MESH_SHADE_GLSL
#define FURPRT_MESH_SHADE_GLSL

// The maps over the UV chart (src/render/mesh/maps.rs): 1x1 white where none is given.
layout(set = 0, binding = 5) uniform sampler2DArray length_map;
layout(set = 0, binding = 6) uniform sampler2DArray density_map;
layout(set = 0, binding = 7) uniform sampler2DArray colour_map;
layout(set = 0, binding = 8) uniform sampler2DArray tint_tex;   // tint.glsl: value, hue angle

#include "tint.glsl"

// The shaded fur at tile coordinates `tile_uv`, lit as shell `shell`, with alpha from density
// layer `alpha_layer` (with `lod_alpha`; else the shell's own density), then the maps: alpha
// times the density map, compressed by the length map L (1 - (1 - alpha)^L; skipped at L = 1,
// so white maps change no bit), colour times the colour map.
vec4 mesh_shade(vec2 tile_uv, uint shell, uint alpha_layer, bool lod_alpha) {
#if MODE == MODE_TEXTURE
    vec2 lit = texture(lit_tex, vec3(tile_uv / mesh.fur.yz, float(shell))).rg;
    float alpha = lod_alpha ? texture(density_tex, vec3(tile_uv, float(alpha_layer))).r : lit.g;
    float radiance = lit.r;
#else
    float alpha = texture(density_tex, vec3(tile_uv, float(alpha_layer))).r;
#endif
#if MODE == MODE_FRAGMENT
    float light = 0.0;
    for (uint j = 0u; j < uint(LAYERS); ++j) {
        light += dot(env[j], texture(transfer_tex, vec3(tile_uv, float(transfer_layer(shell, uint(LAYERS), j)))));
    }
    float radiance = light * INV_4PI;
#elif MODE == MODE_FLOOR
    float radiance = 1.0;
#endif
    vec3 chart = vec3(tile_uv / mesh.fur.yz, 0.0);
    float len = texture(length_map, chart).r;
    alpha *= texture(density_map, chart).r;
    if (len != 1.0) {
        alpha = len > 0.0 ? 1.0 - pow(1.0 - alpha, len) : 0.0;
    }
    vec3 albedo = mesh.fur_colour.rgb;
    if (TINT) {
        albedo = tint(texture(tint_tex, vec3(tile_uv, float(shell))).rg, albedo);
    }
    albedo *= texture(colour_map, chart).rgb;
    return vec4(min(albedo * clamp(radiance, 0.0, F16_MAX), vec3(F16_MAX)), alpha);
}

#endif
