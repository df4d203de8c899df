#version 450
// Mesh shell fragments (MODE, LAYERS and EXACT set by tools/furprt-shaders), shaded by mesh_shade.glsl; with
// pc.is_skin = 1 (the floor variant), the opaque skin.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#define SHELL_IO_NO_PUSH
#define SHELL_IO_NO_FRAME
#include "shell_io.glsl"
#include "mesh_io.glsl"
#include "transfer_layout.glsl"
#include "lod.glsl"
// Depth tests before the shader, discard or not (the sorted order's slabs discard): the
// shells and fins write no depth, the skin discards nothing, so the image is the same, and
// fragments behind the skin are never shaded.
layout(early_fragment_tests) in;
#ifdef EXACT
// The exact order: the fragment goes to its pixel's list (include/oit.glsl), not the target.
#include "oit.glsl"
#endif

layout(location = 0) in vec4 uvs;            // xy: tile coordinates, zw: the atlas's
layout(location = 1) flat in uint drawn;     // the drawn shell j (lod.glsl; at level 0, s)
layout(location = 2) in vec4 spec_l;   // w: the fur mask
layout(location = 3) in vec3 spec_v;
#if LAYERS > 0
layout(location = 4) in vec4 env[LAYERS];
#endif
layout(location = 0) out vec4 colour;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 4) uniform sampler2DArray lit_tex;   // the lit atlas: rg = light, density

#include "mesh_shade.glsl"

void main() {
    if (pc.is_skin == 1u) {
        colour = vec4(mesh.skin_colour.rgb, 1.0);
        return;
    }
    if (outside_slab()) {
        discard;
    }
    LodShell l = lod_shell(drawn, pc.lod_group, pc.lod_offset, mesh.counts.y);
    colour = mesh_shade(uvs, l.light_shell, l.alpha_layer, LOD_ALPHA, spec_l, spec_v);
#ifdef EXACT
    oit_store(colour);
    colour = vec4(0.0);
#endif
}
