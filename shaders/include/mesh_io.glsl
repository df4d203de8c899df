// Shared interface of the mesh pipelines (src/render/mesh/abi.rs mirrors it with size asserts):
// the per-frame uniform block, the rotated-light buffer and the draws' push constants.
#ifndef FURPRT_MESH_IO_GLSL
#define FURPRT_MESH_IO_GLSL

layout(set = 0, binding = 2) uniform MeshFrame {
    mat4 model;           // mesh -> world
    mat4 view_proj;       // world -> Vulkan clip
    vec4 normal_cols[3];  // columns of the inverse transpose of model's linear part
    vec4 e[16];           // the world environment's SH coefficients, packed by 4
    vec4 fur_colour;
    vec4 skin_colour;
    vec4 fur;             // x: fur height (world units), yz: uv repeat, w: 1 / shells
    uvec4 frames;         // x, y: normal offset and stride; z, w: tangent's (in floats)
    uvec4 counts;         // x: vertices, y: shells, z: -1 if model mirrors else +1 (as int)
    vec4 eye;             // the eye in world space (the fins' view angle)
    uvec4 streams;        // x, y: position offset and stride; z, w: UV's (in floats; fins)
} mesh;

mat3 mesh_normal_matrix() {
    return mat3(mesh.normal_cols[0].xyz, mesh.normal_cols[1].xyz, mesh.normal_cols[2].xyz);
}

#ifndef MESH_IO_NO_PUSH
layout(push_constant) uniform MeshPush {
    uint is_skin;         // 1: the skin at the surface, else the shells (one per instance)
    uint lod_group;       // shells per drawn shell (lod.glsl; 1: every shell)
    uint lod_offset;      // the density-array layer of the level's first combined opacity
    float fin_fade;       // the fins' fade (mesh_fin.vert)
} pc;
#endif

#endif
