// Per-pixel fragment lists of the exact order (src/render/mesh/exact.rs; docs/meshes.md,
// "Three orders"): set 1. Each shell or fin fragment with alpha > 0 is appended to its pixel's
// list (a head per pixel, a node per fragment); `oit_resolve.frag` sorts each list by depth and
// composites it back to front over the opaque frame.
//
// Invariants: a head of OIT_END ends a list; a node is (depth bits, packHalf2x16(r, g),
// packHalf2x16(b, a), next) with straight (not premultiplied) colour; node i lives in buffer
// i >> shift at i & (2^shift - 1) (OIT_BUFFERS buffers, each within the device's storage
// range; the host binds the unused ones to buffer 0); a fragment past `capacity` is counted
// in `overflow`, never written, so the host can refuse the frame.
#ifndef FURPRT_OIT_GLSL
#define FURPRT_OIT_GLSL

const uint OIT_END = 0xffffffffu;

layout(std430, set = 1, binding = 0) buffer OitHeads { uint oit_heads[]; };
layout(std430, set = 1, binding = 1) buffer OitCounts {
    uint count;     // nodes taken (may pass capacity: those past it are dropped)
    uint overflow;  // fragments dropped for want of nodes
    uint deep;      // pixels whose list was longer than the resolve sorts (OIT_MAX)
    uint width;     // the frame's width in pixels (heads are row-major)
    uint capacity;  // nodes in oit_nodes
    uint far_low;   // 1: a smaller depth is farther (reverse-Z), 0: a larger one
    uint shift;     // log2 of the nodes per buffer
} oit;

const uint OIT_BUFFERS = 8u;
layout(std430, set = 1, binding = 2) buffer OitNodes0 { uvec4 n[]; } oit_nodes0;
layout(std430, set = 1, binding = 3) buffer OitNodes1 { uvec4 n[]; } oit_nodes1;
layout(std430, set = 1, binding = 4) buffer OitNodes2 { uvec4 n[]; } oit_nodes2;
layout(std430, set = 1, binding = 5) buffer OitNodes3 { uvec4 n[]; } oit_nodes3;
layout(std430, set = 1, binding = 6) buffer OitNodes4 { uvec4 n[]; } oit_nodes4;
layout(std430, set = 1, binding = 7) buffer OitNodes5 { uvec4 n[]; } oit_nodes5;
layout(std430, set = 1, binding = 8) buffer OitNodes6 { uvec4 n[]; } oit_nodes6;
layout(std430, set = 1, binding = 9) buffer OitNodes7 { uvec4 n[]; } oit_nodes7;

// Node i (buffers are picked by constant index: no dynamic indexing of descriptor arrays).
uvec4 oit_node(uint i) {
    uint j = i & ((1u << oit.shift) - 1u);
    switch (i >> oit.shift) {
    case 0u: return oit_nodes0.n[j];
    case 1u: return oit_nodes1.n[j];
    case 2u: return oit_nodes2.n[j];
    case 3u: return oit_nodes3.n[j];
    case 4u: return oit_nodes4.n[j];
    case 5u: return oit_nodes5.n[j];
    case 6u: return oit_nodes6.n[j];
    default: return oit_nodes7.n[j];
    }
}

// The most fragments the resolve sorts per pixel. Its insertion sort then runs at most
// OIT_MAX² / 2 comparisons, under llvmpipe's 65535 loop iterations per invocation.
const uint OIT_MAX = 256u;

#ifndef OIT_RESOLVE
void oit_store(vec4 c) {
    if (!(c.a > 0.0)) {
        return;
    }
    uint i = atomicAdd(oit.count, 1u);
    if (i >= oit.capacity) {
        atomicAdd(oit.overflow, 1u);
        return;
    }
    uint p = uint(gl_FragCoord.y) * oit.width + uint(gl_FragCoord.x);
    uint next = atomicExchange(oit_heads[p], i);
    uvec4 node = uvec4(floatBitsToUint(gl_FragCoord.z), packHalf2x16(c.rg), packHalf2x16(c.ba), next);
    uint j = i & ((1u << oit.shift) - 1u);
    switch (i >> oit.shift) {
    case 0u: oit_nodes0.n[j] = node; break;
    case 1u: oit_nodes1.n[j] = node; break;
    case 2u: oit_nodes2.n[j] = node; break;
    case 3u: oit_nodes3.n[j] = node; break;
    case 4u: oit_nodes4.n[j] = node; break;
    case 5u: oit_nodes5.n[j] = node; break;
    case 6u: oit_nodes6.n[j] = node; break;
    default: oit_nodes7.n[j] = node; break;
    }
}
#endif

#endif
