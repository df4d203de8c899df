#version 450
// Linear blend skinning, once per frame before the rotation pass (src/render/mesh/skinning.rs;
// the f64 reference is mesh::skin::Rig::skin). Per vertex, over its four influences (zero
// weights skipped): M = sum_k w_k J[j_k] / sum_k w_k (so weights need not sum to 1),
// p' = M p; n' = sign(det L) * normalize(C n) with L = M's linear part and C its cofactor
// matrix (= det(L) * inverse(transpose(L)); no division, so a singular blend gives a zero
// normal and the bind normal is kept); t' = L t made orthogonal to n' (any unit vector across
// n' when parallel), its handedness flipped when det L < 0. Written into the output streams
// at their offsets and strides (in floats), which may interleave in one buffer.
layout(local_size_x = 64) in;

struct BindVertex {
    vec4 position;  // xyz
    vec4 normal;    // xyz
    vec4 tangent;   // xyz, w the handedness
};
struct Influence {
    uvec4 joints;
    vec4 weights;
};

layout(std430, set = 0, binding = 0) readonly buffer Bind { BindVertex bind[]; };
layout(std430, set = 0, binding = 1) readonly buffer Influences { Influence influences[]; };
layout(std430, set = 0, binding = 2) readonly buffer Joints { mat4 joints[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Positions { float positions[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Normals { float normals[]; };
layout(std430, set = 0, binding = 5) writeonly buffer Tangents { float tangents[]; };

layout(push_constant) uniform SkinPush {
    uvec4 streams;  // position offset, stride; normal offset, stride (floats)
    uvec4 more;     // tangent offset, stride; the vertex count; unused
} pc;

// glam's Vec3::any_orthonormal_vector (Duff et al. 2017), so the GPU and the CPU pick the same.
vec3 any_orthonormal(vec3 n) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float b = n.x * n.y * a;
    return vec3(b, s + n.y * n.y * a, -n.y);
}

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= pc.more.z) {
        return;
    }
    Influence inf = influences[v];
    mat4 m = mat4(0.0);
    float sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        float w = inf.weights[k];
        if (w != 0.0) {
            m += w * joints[inf.joints[k]];
            sum += w;
        }
    }
    BindVertex b = bind[v];
    vec3 p = b.position.xyz;
    vec3 n = b.normal.xyz;
    vec4 t = b.tangent;
    if (sum > 0.0) {
        m /= sum;
        p = (m * vec4(p, 1.0)).xyz;
        mat3 l = mat3(m);
        float det = dot(l[0], cross(l[1], l[2]));
        mat3 c = mat3(cross(l[1], l[2]), cross(l[2], l[0]), cross(l[0], l[1]));
        vec3 cn = c * b.normal.xyz;
        if (dot(cn, cn) > 0.0) {
            n = (det < 0.0 ? -1.0 : 1.0) * normalize(cn);
        }
        vec3 lt = l * b.tangent.xyz;
        vec3 o = lt - n * dot(n, lt);
        vec3 tt = dot(o, o) > 0.0 ? normalize(o) : any_orthonormal(n);
        t = vec4(tt, det < 0.0 ? -b.tangent.w : b.tangent.w);
    }
    uint po = pc.streams.x + v * pc.streams.y;
    uint no = pc.streams.z + v * pc.streams.w;
    uint to = pc.more.x + v * pc.more.y;
    for (uint i = 0u; i < 3u; ++i) {
        positions[po + i] = p[i];
        normals[no + i] = n[i];
    }
    for (uint i = 0u; i < 4u; ++i) {
        tangents[to + i] = t[i];
    }
}
