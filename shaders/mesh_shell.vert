#version 450
// The skin (pc.is_skin = 1) or shell s = gl_InstanceIndex of a mesh: the vertex moved along its
// world extrusion normal (extrude.glsl) to h (s + 1/2) / S (at a level of detail, drawn shell j to its group's middle
// height: lod.glsl). Tile coordinates are UV * repeat; the lit atlas is read at atlas_uv. With LAYERS > 0 (set by
// tools/furprt-shaders) the vertex's rotated light (mesh_rotate.comp) is passed on for the fragment to
// dot with the transfer: interpolated across the triangle like any attribute. With SPECULAR
// (strand.glsl) the strand highlight's light and view directions in the vertex's surface frame
// (surface_frame, from the host's tangent stream) are passed on too. With fur that moves the
// vertex is shifted by its tip's bend (bend.glsl).
#extension GL_GOOGLE_include_directive : require
#define MESH_VERTEX_SHADER
#include "mesh_io.glsl"
#include "extrude.glsl"
#include "lod.glsl"
#include "strand.glsl"
#define BEND_BINDING 15
#include "bend.glsl"
#define FURPRT_MASK_BUFFER
#include "mask.glsl"

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec2 atlas_uv;   // the lit atlas's chart (UV0 where that is unique)

layout(set = 0, binding = 5) uniform sampler2DArray length_map;  // maps.rs: scales the height
layout(std430, set = 0, binding = 10) readonly buffer Tangents { float tangent_data[]; };

layout(location = 0) out vec4 uvs;          // xy: tile coordinates, zw: the atlas's
layout(location = 1) flat out uint drawn;    // the drawn shell j (lod.glsl; at level 0, s)
layout(location = 2) out vec4 spec_l;        // xyz: toward the dominant light, surface frame (without SPECULAR the world normal); w: the fur mask (mask.glsl)
layout(location = 3) out vec3 spec_v;        // toward the eye (unnormalised), surface frame (without SPECULAR the world's)
#if LAYERS > 0
layout(location = 4) out vec4 env[LAYERS];
layout(std430, set = 0, binding = 3) readonly buffer Local { vec4 local_env[]; };
#endif

void main() {
    // Moved along the extrusion normal (extrude.glsl), shaded with its own.
    vec3 N = normalize(mesh_normal_matrix() * extrusion_normal(uint(gl_VertexIndex), normal));
    LodShell l = lod_shell(uint(gl_InstanceIndex), pc.lod_group, pc.lod_offset, mesh.counts.y);
    float len = textureLod(length_map, vec3(uv, 0.0), 0.0).r;
    float h = pc.is_skin == 1u ? 0.0 : mesh.fur.x * len * l.height * mesh.fur.w;
    vec3 p = (mesh.model * vec4(position, 1.0)).xyz + N * h;
    if (mesh.bend.x == 1.0) {
        p += bent(bend_offset(uint(gl_VertexIndex), N), h);
    }
    uvs = vec4(uv * mesh.fur.yz, atlas_uv);
    drawn = uint(gl_InstanceIndex);
    // Without the highlight, the normal and the view ray in the world (the prefiltered
    // shells' lean, mesh_shade.glsl).
    spec_l = vec4(N, mask_at(uint(gl_VertexIndex)));
    spec_v = mesh.eye.xyz - p;
    if (SPECULAR) {
        uint to = mesh.frames.z + uint(gl_VertexIndex) * mesh.frames.w;
        vec4 t = vec4(tangent_data[to], tangent_data[to + 1u], tangent_data[to + 2u], tangent_data[to + 3u]);
        mat3 local = transpose(surface_frame(normal, t));
        spec_l.xyz = local * mesh.light.xyz;
        spec_v = local * (mesh.eye.xyz - p);
    }
#if LAYERS > 0
    for (uint j = 0u; j < uint(LAYERS); ++j) {
        env[j] = local_env[uint(gl_VertexIndex) * uint(LAYERS) + j];
    }
#endif
    gl_Position = mesh.view_proj * vec4(p, 1.0);
    write_slab(p);
}
