#version 450
// The sorted order's per-frame pass (src/render/mesh/sorted.rs; docs/meshes.md, "Three
// orders"): the mesh cut into depth slices, farthest first, each slice's shells innermost
// first. Two dispatches of this shader:
// * pass 0 (one workgroup): each cluster's view-depth range, over the 8 corners of its
//   bounding box of the posed positions it indexes (so the bounds follow the host's skinning)
//   taken to the world, widened by the fur height; the mesh's range cut into `slices` equal
//   slabs, written to `planes` (slab k from the far end, its first and last open); and per slab
//   the clusters whose range, widened further by bent fur's reach, meets it (a wider reach
//   only adds clusters whose fragments in the slab it discards, so it leaves the image of
//   straight fur as it was), their index ranges packed into the slab's region of
//   `sliced` (offsets) and one indexed draw of `instances` shells over them;
// * pass 1 (a workgroup per cluster): the cluster's indices copied into each slab it meets.
// Every slab's draw keeps only the fragments whose interpolated view depth lies in its
// half-open [near, far) (mesh_io.glsl; its clip distances, a margin wider, spare the rest), so
// each fragment is drawn once, in the slab that holds its depth, and the slabs composite in
// depth order.
//
// Invariants: view depth d = dot(P - anchor, forward) (anchor: the model's origin, so d stays
// small and precise however far the eye) grows along every ray from the eye, so
// fragments in a farther slab are farther along their ray; every triangle of the mesh lies in
// the draws of every slab its fur can reach; slab k's region of `sliced` starts at k × the
// mesh's index count.
layout(local_size_x = 256) in;

const uint MAX_CLUSTERS = 2048u;
const uint MAX_SLICES = 32u;
const uint NONE = 0xffffffffu;

struct ClusterRecord {
    uint first_index;  // into the cluster-ordered indices
    uint index_count;
    uint first_fin;    // into the fin records, grouped by cluster
    uint fin_count;
};

layout(std430, set = 0, binding = 0) readonly buffer Positions { float positions[]; };
layout(std430, set = 0, binding = 1) readonly buffer Clusters { ClusterRecord clusters[]; };
layout(std430, set = 0, binding = 2) readonly buffer Indices { uint indices[]; };
layout(std430, set = 0, binding = 3) buffer Sliced { uint sliced[]; };
// VkDrawIndexedIndirectCommand per slab: index count, instance count, first index, vertex
// offset, first instance.
layout(std430, set = 0, binding = 4) buffer Draws { uint draws[]; };
// planes[0] = (forward, 0), planes[1] = (anchor, the fin count's bits); planes[2 + k] = slab k's (near, far,
// near - margin, far + margin): the fragments keep [near, far), the clip distances the margin
// wider.
layout(std430, set = 0, binding = 5) buffer Planes { vec4 planes[]; };
// Per slab and cluster: the offset of its indices in `sliced` (k × n + c), then of its fins in
// `sliced_fins` (slabs × n + k × n + c); NONE where it does not reach the slab.
layout(std430, set = 0, binding = 6) buffer Offsets { uint offsets[]; };
// Per slab, the fin records it draws (slab k's from k × the fin count), and its fin draw
// (VkDrawIndirectCommand: 4 vertices, its fins as instances).
layout(std430, set = 0, binding = 7) buffer SlicedFins { uint sliced_fins[]; };
layout(std430, set = 0, binding = 8) buffer FinDraws { uint fin_draws[]; };

layout(push_constant) uniform SlicePush {
    mat4 model;
    vec4 fur;       // x: the fur height (world units), the bounds' margin; y: bent fur's
                    // further reach (the slabs' membership only)
    vec4 forward;   // xyz: the view direction (world, unit)
    uvec4 counts;   // x: clusters, y: slabs, z: shell instances, w: the pass
    uvec4 stream;   // x, y: position offset and stride (floats); z: the mesh's index count;
                    // w: its fin count
} pc;

shared float lo[MAX_CLUSTERS];
shared float hi[MAX_CLUSTERS];
shared float range_lo;
shared float range_hi;

vec3 position(uint v) {
    uint o = pc.stream.x + v * pc.stream.y;
    return vec3(positions[o], positions[o + 1u], positions[o + 2u]);
}

void main() {
    uint t = gl_LocalInvocationID.x;
    uint n = pc.counts.x;
    uint slabs = pc.counts.y;
    if (pc.counts.w == 1u) {
        uint c = gl_WorkGroupID.x;
        ClusterRecord r = clusters[c];
        for (uint k = 0u; k < slabs; k++) {
            uint o = offsets[k * n + c];
            if (o == NONE) {
                continue;
            }
            for (uint i = t; i < r.index_count; i += 256u) {
                sliced[o + i] = indices[r.first_index + i];
            }
            uint of = offsets[slabs * n + k * n + c];
            for (uint i = t; i < r.fin_count; i += 256u) {
                sliced_fins[of + i] = r.first_fin + i;
            }
        }
        return;
    }
    vec3 f = pc.forward.xyz;
    float margin = pc.fur.x;
    for (uint c = t; c < n; c += 256u) {
        ClusterRecord r = clusters[c];
        vec3 a = vec3(3.0e38);
        vec3 b = vec3(-3.0e38);
        for (uint i = 0u; i < r.index_count; i++) {
            vec3 p = position(indices[r.first_index + i]);
            a = min(a, p);
            b = max(b, p);
        }
        float dl = 3.0e38;
        float dh = -3.0e38;
        for (uint k = 0u; k < 8u; k++) {
            vec3 corner = vec3((k & 1u) != 0u ? b.x : a.x, (k & 2u) != 0u ? b.y : a.y, (k & 4u) != 0u ? b.z : a.z);
            float d = dot((pc.model * vec4(corner, 1.0)).xyz - pc.model[3].xyz, f);
            dl = min(dl, d);
            dh = max(dh, d);
        }
        lo[c] = dl - margin;
        hi[c] = dh + margin;
    }
    barrier();
    if (t == 0u) {
        float l = 3.0e38;
        float h = -3.0e38;
        for (uint c = 0u; c < n; c++) {
            l = min(l, lo[c]);
            h = max(h, hi[c]);
        }
        range_lo = l;
        range_hi = h;
        planes[0] = vec4(f, 0.0);
        planes[1] = vec4(pc.model[3].xyz, uintBitsToFloat(pc.stream.w));
    }
    barrier();
    if (t < slabs) {
        uint k = t;
        float step = (range_hi - range_lo) / float(slabs);
        // Slab 0 is the farthest; the outer planes are open, so nothing is lost at the ends.
        float far = k == 0u ? 3.0e38 : range_hi - float(k) * step;
        float near = k + 1u == slabs ? -3.0e38 : range_hi - float(k + 1u) * step;
        float margin = step / 256.0;
        planes[2u + k] = vec4(near, far, near - margin, far + margin);
        uint base = k * pc.stream.z;
        uint fin_base = k * pc.stream.w;
        uint count = 0u;
        uint fins = 0u;
        for (uint c = 0u; c < n; c++) {
            if (hi[c] + pc.fur.y >= near && lo[c] - pc.fur.y <= far) {
                offsets[k * n + c] = base + count;
                offsets[slabs * n + k * n + c] = fin_base + fins;
                count += clusters[c].index_count;
                fins += clusters[c].fin_count;
            } else {
                offsets[k * n + c] = NONE;
            }
        }
        fin_draws[4u * k + 0u] = 4u;
        fin_draws[4u * k + 1u] = fins;
        fin_draws[4u * k + 2u] = 0u;
        fin_draws[4u * k + 3u] = 0u;
        draws[5u * k + 0u] = count;
        draws[5u * k + 1u] = pc.counts.z;
        draws[5u * k + 2u] = base;
        draws[5u * k + 3u] = 0u;
        draws[5u * k + 4u] = 0u;
    }
}
