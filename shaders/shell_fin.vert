#version 450
// The patch's fins (src/render/fins.rs, its twin): instance i is one segment of a grid line,
// first the (n_y + 1) lines y = const cut into n_x segments, then the (n_x + 1) lines
// x = const cut into n_y; the lines lie every tile_size / fin_slices from the patch's edge, and
// the last on the opposite edge. Each fin stands from the skin to the fur's top (S shell
// spacings). Its opacity comes from the view angle at its midpoint (fin.glsl; every face's
// normal is +z, and the lines on the patch's edges have one face); a fin of opacity 0 is
// collapsed to a point (no fragments).
#extension GL_GOOGLE_include_directive : require
#include "shell_io.glsl"
#include "fin.glsl"

layout(location = 0) out vec2 tile_uv;       // tile coordinates (repeat every 1.0)
layout(location = 1) out float height;       // 0 at the skin, 1 at the fur's top
layout(location = 2) out vec3 patch_pos;     // the strand highlight's view vector (strand.glsl)
layout(location = 3) flat out float opacity;

void main() {
    uint nx = pc.fin_segments.x;
    uint ny = pc.fin_segments.y;
    uint i = uint(gl_InstanceIndex);
    uint first = (ny + 1u) * nx;
    bool along_x = i < first;
    uint r = along_x ? i : i - first;
    uint segs = along_x ? nx : ny;
    uint lines = along_x ? ny : nx;
    // Scalar division (llvmpipe has no vector integer division).
    uint line = r / segs;
    uint seg = r - line * segs;
    vec2 step = pc.tile_size / float(pc.fin_slices);
    float s_along = along_x ? step.x : step.y;
    float s_across = along_x ? step.y : step.x;
    float h = pc.half_extent;
    float a0 = -h + float(seg) * s_along;
    float a1 = min(a0 + s_along, h);
    float c = line == lines ? h : min(-h + float(line) * s_across, h);
    // A strip of the corners (along, up): (0,0) (1,0) (0,1) (1,1), the triangles (0,1,2) and
    // (1,2,3) (the same diagonal as a list's (0,1,2) (2,1,3)).
    uint corner = uint(gl_VertexIndex);
    float a = (corner & 1u) == 0u ? a0 : a1;
    float up = float(corner >> 1u);
    float am = 0.5 * (a0 + a1);
    vec2 mid = along_x ? vec2(am, c) : vec2(c, am);
    float d = normalize(frame.eye.xyz - vec3(mid, 0.0)).z;
    opacity = fin_opacity(d, d, line == 0u || line == lines, pc.fin_fade);
    vec2 xy = along_x ? vec2(a, c) : vec2(c, a);
    vec3 p = vec3(xy, up * float(pc.shells) * pc.shell_spacing);
    tile_uv = xy / pc.tile_size;
    height = up;
    patch_pos = p;
    gl_Position = opacity > 0.0 ? pc.mvp * vec4(p, 1.0) : vec4(0.0, 0.0, 0.0, 1.0);
}
