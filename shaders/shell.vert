#version 450
// One instanced draw for all shells: instance s is the quad at z = (s + 1/2) * spacing (the
// plane through shell s's voxel centres); at a level of detail, instance j is the quad at its
// group's middle height (lod.glsl); with is_skin the same quad lies at z = 0.
#extension GL_GOOGLE_include_directive : require
#include "shell_io.glsl"
#include "lod.glsl"

layout(location = 0) out vec2 tile_uv;       // tile coordinates (repeat every 1.0)
layout(location = 1) flat out uint drawn;    // the drawn shell j (lod.glsl; at level 0, s)
layout(location = 2) out vec3 patch_pos;     // the strand highlight's view vector (strand.glsl)

void main() {
    // Two triangles: (0,1,2) (2,1,3) over the corners of [-1, 1]^2.
    const vec2 corners[4] = vec2[](vec2(-1.0, -1.0), vec2(1.0, -1.0), vec2(-1.0, 1.0), vec2(1.0, 1.0));
    const int order[6] = int[](0, 1, 2, 2, 1, 3);
    vec2 c = corners[order[gl_VertexIndex]] * pc.half_extent;
    LodShell l = lod_shell(uint(gl_InstanceIndex), pc.lod_group, pc.lod_offset, pc.shells);
    float z = pc.is_skin == 1u ? 0.0 : l.height * pc.shell_spacing;
    tile_uv = c / pc.tile_size;
    drawn = uint(gl_InstanceIndex);
    patch_pos = vec3(c, z);
    gl_Position = pc.mvp * vec4(c, z, 1.0);
}
