// The shells' and fins' extrusion normal (src/render/mesh/extrude.rs, its twin and the table's
// layout): the area-weighted average of the host's normals of every copy of the vertex's
// position, so a crease's copies move together; the vertex's own normal where the table says
// so (count 0) or the mesh has no table (mesh.atlas_stream.z = 0). Mesh space.
#ifndef FURPRT_EXTRUDE_GLSL
#define FURPRT_EXTRUDE_GLSL

layout(std430, set = 0, binding = 11) readonly buffer Welds { uvec2 welds[]; };
layout(std430, set = 0, binding = 12) readonly buffer Normals { float normal_data[]; };

vec3 normal_at(uint v) {
    uint o = mesh.frames.x + v * mesh.frames.y;
    return vec3(normal_data[o], normal_data[o + 1u], normal_data[o + 2u]);
}

vec3 extrusion_normal(uint v, vec3 own) {
    if (mesh.atlas_stream.z == 0u) {
        return own;
    }
    uvec2 r = welds[v];
    if (r.y == 0u) {
        return own;
    }
    vec3 sum = vec3(0.0);
    for (uint i = 0u; i < r.y; ++i) {
        uvec2 c = welds[r.x + i];
        sum += uintBitsToFloat(c.y) * normal_at(c.x);
    }
    return dot(sum, sum) > 1e-30 ? sum : own;
}

#endif
