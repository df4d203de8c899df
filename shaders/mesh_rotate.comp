#version 450
// Once per frame: the world environment rotated into every vertex's surface frame
// (surface_frame in mesh_io.glsl: normal N, tangent T, bitangent B = w N x T), so that
// sum_i e_local,i t_i is the light of the tile's transfer laid down at that vertex
// (docs/meshes.md). Output: ceil(K/4) vec4 per vertex, zero past K. BANDS is a
// specialization constant; the normal and tangent streams are the host's vertex buffers.
#extension GL_GOOGLE_include_directive : require
#define MESH_IO_NO_PUSH
#include "mesh_io.glsl"
#include "sh_rotate.glsl"
#include "transfer_layout.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const int BANDS = 1;
const uint LAYERS = TRANSFER_LAYERS(uint(BANDS * BANDS));

layout(std430, set = 0, binding = 0) readonly buffer Normals { float normal_data[]; };
layout(std430, set = 0, binding = 1) readonly buffer Tangents { float tangent_data[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Local { vec4 local_env[]; };

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= mesh.counts.x) {
        return;
    }
    uint no = mesh.frames.x + v * mesh.frames.y;
    uint to = mesh.frames.z + v * mesh.frames.w;
    vec3 n = vec3(normal_data[no], normal_data[no + 1u], normal_data[no + 2u]);
    vec4 t = vec4(tangent_data[to], tangent_data[to + 1u], tangent_data[to + 2u], tangent_data[to + 3u]);
    // Local direction = F^T world with F = [T B N]: rotate the light by F^T.
    // Bent fur keeps this frame: a shear leaves the shells' layers, and so the transfer's
    // self-shadowing, as they were (docs/dynamics.md, "Light on bent fur").
    mat3 R = transpose(surface_frame(n, t));
    float c[SH_MAX_COEFFS];
    for (int i = 0; i < SH_MAX_COEFFS; ++i) {
        c[i] = i < BANDS * BANDS ? mesh.e[i >> 2][i & 3] : 0.0;
    }
    sh_rotate(R, BANDS, c);
    for (uint j = 0u; j < LAYERS; ++j) {
        int b = int(j) * 4;
        local_env[v * LAYERS + j] = vec4(c[b], c[b + 1], c[b + 2], c[b + 3]);
    }
}
