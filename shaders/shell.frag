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
// detail, the group's combined opacity: lod.glsl).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "shell_io.glsl"
#include "transfer_layout.glsl"
#include "lod.glsl"
#include "tint.glsl"

layout(location = 0) in vec2 tile_uv;
layout(location = 1) flat in uint drawn;     // the drawn shell j (lod.glsl; at level 0, s)
layout(location = 0) out vec4 colour;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;   // r: density per shell
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;  // the bake's texture array
layout(set = 0, binding = 2) uniform sampler2DArray lit_tex;       // rg: light, density
layout(set = 0, binding = 4) uniform sampler2DArray tint_tex;      // rg: value, hue angle
#if MODE == MODE_FRAGMENT
layout(constant_id = 0) const uint LAYERS = 1u; // ceil(K/4) transfer layers per shell
#endif
void main() {
    LodShell l = lod_shell(drawn, pc.lod_group, pc.lod_offset, pc.shells);
    uint shell = l.light_shell;
    uint alpha_layer = l.alpha_layer;
    if (pc.is_skin == 1u) {
        colour = vec4(frame.skin_colour.rgb, 1.0);
        return;
    }
#if MODE == MODE_FRAGMENT
    float alpha = texture(density_tex, vec3(tile_uv, float(alpha_layer))).r;
    float light = 0.0;
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        light += dot(frame.e[j], texture(transfer_tex, vec3(tile_uv, float(transfer_layer(shell, LAYERS, j)))));
    }
#elif MODE == MODE_TEXTURE
    vec2 lit = texture(lit_tex, vec3(tile_uv, float(shell))).rg;
    float radiance = lit.r;
    float alpha = pc.lod_group == 1u ? lit.g : texture(density_tex, vec3(tile_uv, float(alpha_layer))).r;
#else
    float alpha = texture(density_tex, vec3(tile_uv, float(alpha_layer))).r;
    float radiance = 1.0;
#endif
#if MODE == MODE_FRAGMENT
    float radiance = light * INV_4PI;
#endif
    // Negative light (SH ringing) is clamped to 0; very bright light saturates at F16_MAX.
    vec3 albedo = frame.fur_colour.rgb;
    if (TINT) {
        albedo = tint(texture(tint_tex, vec3(tile_uv, float(shell))).rg, albedo);
    }
    colour = vec4(min(albedo * clamp(radiance, 0.0, F16_MAX), vec3(F16_MAX)), alpha);
}
