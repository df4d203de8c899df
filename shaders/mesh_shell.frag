#version 450
// Mesh shell fragments (MODE and LAYERS set by build.rs):
// * MODE_FRAGMENT: light = sum_j dot(env_j, transfer_j), env the vertex-rotated light
//   interpolated to the fragment: LAYERS transfer fetches per fragment.
// * MODE_TEXTURE: one fetch of the lit atlas (mesh_lit.comp) at the chart UV: (light, density).
// * MODE_FLOOR: one density fetch and a constant colour (the raster floor); with
//   pc.is_skin = 1, the opaque skin.
// Output colour = fur albedo * light / (4 pi), alpha = density, as on the patch (shell.frag).
#extension GL_GOOGLE_include_directive : require
#define SHELL_IO_NO_PUSH
#define SHELL_IO_NO_FRAME
#include "shell_io.glsl"
#include "mesh_io.glsl"
#include "transfer_layout.glsl"
#include "lod.glsl"

layout(location = 0) in vec2 tile_uv;
layout(location = 1) flat in uint drawn;     // the drawn shell j (lod.glsl; at level 0, s)
#if LAYERS > 0
layout(location = 2) in vec4 env[LAYERS];
#endif
layout(location = 0) out vec4 colour;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 4) uniform sampler2DArray lit_tex;   // the lit atlas: rg = light, density

void main() {
    LodShell l = lod_shell(drawn, pc.lod_group, pc.lod_offset, mesh.counts.y);
    uint shell = l.light_shell;
    uint alpha_layer = l.alpha_layer;
    if (pc.is_skin == 1u) {
        colour = vec4(mesh.skin_colour.rgb, 1.0);
        return;
    }
#if MODE == MODE_TEXTURE
    vec2 lit = texture(lit_tex, vec3(tile_uv / mesh.fur.yz, float(shell))).rg;
    float alpha = pc.lod_group == 1u ? lit.g : texture(density_tex, vec3(tile_uv, float(alpha_layer))).r;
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
    colour = vec4(min(mesh.fur_colour.rgb * clamp(radiance, 0.0, F16_MAX), vec3(F16_MAX)), alpha);
}
