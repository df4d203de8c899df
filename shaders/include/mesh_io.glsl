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
    uvec4 counts;         // x: vertices, y: shells, z: -1 if model mirrors else +1 (as int),
                          // w: bands
    vec4 eye;             // the eye in world space (the fins' view angle, the highlight's)
    uvec4 streams;        // x, y: position offset and stride; z, w: UV's (in floats; fins)
    vec4 light;           // the strand highlight (strand.glsl): xyz the dominant light's
                          // direction (world), w its E / 4pi
    vec4 specular;        // rgb: the highlight's colour (0: none), a: the exponent p
    vec4 strand;          // x: the tangent's shift toward the normal
    uvec4 atlas_stream;   // x, y: the lit atlas UVs' offset and stride (in floats; fins);
                          // z: 1 with a smoothed extrusion (extrude.glsl); w: unused (0;
                          // a chart apart from UV0 is mesh_shade.glsl's ATLAS_APART)
    vec4 bend;            // fur that moves (bend.glsl): x: 1 bends by the tips' state, y: the
                          // exponent p, z: the tangential offset's bound (world), w: unused
} mesh;

mat3 mesh_normal_matrix() {
    return mat3(mesh.normal_cols[0].xyz, mesh.normal_cols[1].xyz, mesh.normal_cols[2].xyz);
}

// The surface frame [T B N] in world space of a vertex with mesh-space normal n and tangent t
// (w: the bitangent's sign): N by the normal matrix, T by the model turned and made
// perpendicular to N, B = w N x T (w also flipped by a mirroring model). The fur's tile frame
// (x, y, z) lies along (T, B, N) (docs/meshes.md).
mat3 surface_frame(vec3 n, vec4 t) {
    vec3 N = normalize(mesh_normal_matrix() * n);
    vec3 T = mat3(mesh.model) * t.xyz;
    T = T - N * dot(N, T);
    float len = length(T);
    // A tangent parallel to the normal: any unit vector across it (the fur's turn is then
    // arbitrary, its light still upright).
    T = len > 1e-12 ? T / len : normalize(abs(N.x) < 0.9 ? cross(N, vec3(1, 0, 0)) : cross(N, vec3(0, 1, 0)));
    float w = (t.w < 0.0 ? -1.0 : 1.0) * float(int(mesh.counts.z));
    return mat3(T, w * cross(N, T), N);
}

#ifndef MESH_IO_NO_PUSH
layout(push_constant) uniform MeshPush {
    uint is_skin;         // 1: the skin at the surface, else the shells (one per instance)
    uint lod_group;       // shells per drawn shell (lod.glsl; 1: every shell)
    uint lod_offset;      // the density-array layer of the level's first combined opacity
    float fin_fade;       // the fins' fade (mesh_fin.vert)
    float pixel;          // the pixel's width across the ray per unit of clip w (mesh_shade.glsl)
    uint slice;           // the sorted order's depth slab of this draw (SLICED)
} pc;

// The sorted order's depth slabs (cluster_slice.comp). Every mesh vertex shader writes the
// vertex's view depth and its draw's slab, and every mesh fragment shader with SLICED
// (specialization constant 8) keeps a fragment only inside its draw's half-open slab
// [near, far): a fragment of a primitive two slabs' draws rasterize is kept by exactly one,
// since both interpolate the same depth. The clip distances, widened by a margin, only spare
// the rasterizer the rest.
#ifdef MESH_VERTEX_SHADER
layout(location = 30) out float slab_depth;
layout(location = 31) flat out vec2 slab;
#ifdef SLICED
// planes[0] = (forward, 0), planes[1] = (anchor, the fin count bits), planes[2 + k] = slab k's (near, far,
// near - margin, far + margin), view depths measured from the anchor.
layout(std430, set = 1, binding = 0) readonly buffer SlicePlanes { vec4 slice_planes[]; };
// Per slab, the fin records its fin draw shows (slab k's from k × the fin count, planes[1].w).
layout(std430, set = 1, binding = 1) readonly buffer SliceFins { uint slice_fins[]; };
out gl_PerVertex {
    vec4 gl_Position;
    float gl_ClipDistance[2];
};
#endif

void write_slab(vec3 world) {
#ifdef SLICED
    float d = dot(world - slice_planes[1].xyz, slice_planes[0].xyz);
    vec4 s = slice_planes[2u + pc.slice];
    slab_depth = d;
    slab = s.xy;
    gl_ClipDistance[0] = d - s.z;
    gl_ClipDistance[1] = s.w - d;
#else
    slab_depth = 0.0;
    slab = vec2(-3.0e38, 3.0e38);
#endif
}
#else
layout(location = 30) in float slab_depth;
layout(location = 31) flat in vec2 slab;
layout(constant_id = 8) const bool SLICED = false;

// Whether this fragment lies outside its draw's slab (and so belongs to another draw).
bool outside_slab() {
    return SLICED && (slab_depth < slab.x || slab_depth >= slab.y);
}
#endif
#endif

#endif
