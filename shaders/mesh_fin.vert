#version 450
// Fins: instance i is the quad on edge i (fins[i] = a, b, c0, c1: the edge, the third vertex of
// its first face and of its second, or NO_FACE), standing along the vertices' extrusion normals
// (extrude.glsl) from the skin to the fur height. Vertices are pulled from the host's streams (offsets and strides in
// mesh.streams and mesh.frames), so a host's animated mesh moves its fins. The opacity comes
// from the two faces' view angle (fin.glsl, twin of src/render/fins.rs); a fin of
// opacity 0 is collapsed to a point (no fragments). With SPECULAR, the strand highlight's light
// and view directions in the vertex's surface frame, as mesh_shell.vert passes them. With fur
// that moves the top corners follow their tips' bend (bend.glsl) like the shells.
#extension GL_GOOGLE_include_directive : require
#define MESH_VERTEX_SHADER
#include "mesh_io.glsl"
#include "extrude.glsl"
#include "strand.glsl"
#include "fin.glsl"
#define BEND_BINDING 15
#include "bend.glsl"
#define FURPRT_MASK_BUFFER
#include "mask.glsl"

layout(set = 0, binding = 5) uniform sampler2DArray length_map;  // maps.rs: scales the height
layout(std430, set = 0, binding = 10) readonly buffer Tangents { float tangent_data[]; };
layout(std430, set = 0, binding = 16) readonly buffer Fins { uvec4 fins[]; };
layout(std430, set = 0, binding = 17) readonly buffer Positions { float positions[]; };
layout(std430, set = 0, binding = 18) readonly buffer Uvs { float uvs[]; };
layout(std430, set = 0, binding = 19) readonly buffer AtlasUvs { float atlas_uvs[]; };
#if LAYERS > 0
layout(std430, set = 0, binding = 3) readonly buffer Local { vec4 local_env[]; };
layout(location = 5) out vec4 env[LAYERS];
#endif
layout(location = 0) out vec4 tile_uv;      // xy: tile coordinates, zw: the lit atlas's
layout(location = 1) out float height;
layout(location = 2) flat out float opacity;
layout(location = 3) out vec4 spec_l;      // xyz: toward the light; w: the fur mask (mask.glsl)
layout(location = 4) out vec3 spec_v;

const uint NO_FACE = 0xffffffffu;

vec3 world(uint v) {
    uint o = mesh.streams.x + v * mesh.streams.y;
    return (mesh.model * vec4(positions[o], positions[o + 1u], positions[o + 2u], 1.0)).xyz;
}

void main() {
#ifdef SLICED
    // The slab's own fins (cluster_slice.comp), slab k's from k × the fin count.
    uvec4 f = fins[slice_fins[pc.slice * floatBitsToUint(slice_planes[1].w) + uint(gl_InstanceIndex)]];
#else
    uvec4 f = fins[gl_InstanceIndex];
#endif
    // A strip of the corners (along, up): (0,0) (1,0) (0,1) (1,1), the triangles (0,1,2) and
    // (1,2,3) (the same diagonal as a list's (0,1,2) (2,1,3)).
    uint corner = uint(gl_VertexIndex);
    uint v = (corner & 1u) == 0u ? f.x : f.y;
    float up = float(corner >> 1u);
    vec3 pa = world(f.x);
    vec3 pb = world(f.y);
    vec3 e = normalize(mesh.eye.xyz - 0.5 * (pa + pb));
    bool boundary = f.w == NO_FACE;
    float d0 = face_dot(e, pa, pb, world(f.z));
    float d1 = boundary ? 0.0 : face_dot(e, pb, pa, world(f.w));
    opacity = fin_opacity(d0, d1, boundary, pc.fin_fade);
    vec3 normal = normal_at(v);
    vec3 N = normalize(mesh_normal_matrix() * extrusion_normal(v, normal));
    uint u = mesh.streams.z + v * mesh.streams.w;
    vec2 uv = vec2(uvs[u], uvs[u + 1u]);
    uint a = mesh.atlas_stream.x + v * mesh.atlas_stream.y;
    tile_uv = vec4(uv * mesh.fur.yz, atlas_uvs[a], atlas_uvs[a + 1u]);
    float len = textureLod(length_map, vec3(uv, 0.0), 0.0).r;
    height = up;
#if LAYERS > 0
    for (uint j = 0u; j < uint(LAYERS); ++j) {
        env[j] = local_env[v * uint(LAYERS) + j];
    }
#endif
    float h = up * mesh.fur.x * len;
    vec3 p = (v == f.x ? pa : pb) + N * h;
    if (mesh.bend.x == 1.0) {
        p += bent(bend_offset(v, N), h);
    }
    spec_l = vec4(0.0, 0.0, 0.0, mask_at(v));
    spec_v = vec3(0.0);
    if (SPECULAR) {
        uint to = mesh.frames.z + v * mesh.frames.w;
        vec4 t = vec4(tangent_data[to], tangent_data[to + 1u], tangent_data[to + 2u], tangent_data[to + 3u]);
        mat3 local = transpose(surface_frame(normal, t));
        spec_l.xyz = local * mesh.light.xyz;
        spec_v = local * (mesh.eye.xyz - p);
    }
    gl_Position = opacity > 0.0 ? mesh.view_proj * vec4(p, 1.0) : vec4(0.0, 0.0, 0.0, 1.0);
    write_slab(p);
}
