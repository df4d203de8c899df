#version 450
// Fin fragments (MODE, LAYERS and EXACT set by tools/furprt-shaders): the fur volume's vertical slice under the
// edge, shell s = floor(height * S), shaded like that shell's voxels (mesh_shade.glsl), its
// alpha scaled by the fin's view-angle opacity (mesh_fin.vert). At a level of detail the fin
// shows, over each group of shells, the group's light shell (lod.glsl: the shell the level
// relights in texture mode) with that shell's own density: a fin is crossed sideways, one
// voxel of the group at a time, not along the group's normal path.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#define SHELL_IO_NO_PUSH
#define SHELL_IO_NO_FRAME
#define MESH_FIN
#include "shell_io.glsl"
#include "mesh_io.glsl"
#include "transfer_layout.glsl"
#include "lod.glsl"
// Depth tests before the shader, discard or not (the sorted order's slabs discard): the
// shells and fins write no depth, the skin discards nothing, so the image is the same, and
// fragments behind the skin are never shaded.
layout(early_fragment_tests) in;
#ifdef EXACT
#include "oit.glsl"
#endif

layout(location = 0) in vec4 tile_uv;        // xy: tile coordinates, zw: the lit atlas's
layout(location = 1) in float height;        // 0 at the skin, 1 at the fur's top
layout(location = 2) flat in float opacity;
layout(location = 3) in vec4 spec_l;   // w: the fur mask
layout(location = 4) in vec3 spec_v;
#if LAYERS > 0
layout(location = 5) in vec4 env[LAYERS];
#endif
layout(location = 0) out vec4 colour;

layout(set = 0, binding = 0) uniform sampler2DArray density_tex;
layout(set = 0, binding = 1) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 4) uniform sampler2DArray lit_tex;

#include "mesh_shade.glsl"

void main() {
    if (outside_slab()) {
        discard;
    }
    uint shells = mesh.counts.y;
    uint s = min(uint(max(height, 0.0) * float(shells)), shells - 1u);
    uint light = lod_shell(s / pc.lod_group, pc.lod_group, pc.lod_offset, shells).light_shell;
    vec4 c = mesh_shade(tile_uv, light, light, false, spec_l, spec_v);
    colour = vec4(c.rgb, c.a * opacity);
#ifdef EXACT
    oit_store(colour);
    colour = vec4(0.0);
#endif
}
