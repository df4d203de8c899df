#version 450
// The exact order's resolve (include/oit.glsl): one pixel's fragment list, sorted back to front
// by depth (ties by colour bits, so the result does not depend on the order fragments were
// appended), composited with the shells' own blend, c·a + dst·(1 − a), from the farthest:
// acc = Σ c_i a_i Π_{j nearer} (1 − a_j), T = Π (1 − a_i). Written as (acc / (1 − T), 1 − T)
// under the blend SRC_ALPHA, ONE_MINUS_SRC_ALPHA, it gives acc + T·dst: every fragment blended
// over the opaque frame in depth order, once.
#extension GL_GOOGLE_include_directive : require
#define OIT_RESOLVE
#include "oit.glsl"

layout(location = 0) out vec4 colour;

// Sort keys: farther first.
uint depth_key[OIT_MAX];
uint node_of[OIT_MAX];

bool before(uint ka, uint na, uint kb, uint nb) {
    if (ka != kb) {
        return ka < kb;
    }
    uvec4 a = oit_node(na);
    uvec4 b = oit_node(nb);
    return a.y < b.y || (a.y == b.y && a.z < b.z);
}

void main() {
    uint p = uint(gl_FragCoord.y) * oit.width + uint(gl_FragCoord.x);
    uint i = oit_heads[p];
    uint n = 0u;
    while (i != OIT_END && n < OIT_MAX) {
        uvec4 node = oit_node(i);
        // Depths are in [0, 1], so their bits order as the depths do; flipped where a larger
        // depth is farther, so the key ascends from the farthest.
        depth_key[n] = oit.far_low == 1u ? node.x : ~node.x;
        node_of[n] = i;
        n++;
        i = node.w;
    }
    if (i != OIT_END) {
        atomicAdd(oit.deep, 1u);
    }
    for (uint a = 1u; a < n; a++) {
        uint k = depth_key[a];
        uint m = node_of[a];
        uint b = a;
        while (b > 0u && before(k, m, depth_key[b - 1u], node_of[b - 1u])) {
            depth_key[b] = depth_key[b - 1u];
            node_of[b] = node_of[b - 1u];
            b--;
        }
        depth_key[b] = k;
        node_of[b] = m;
    }
    vec3 acc = vec3(0.0);
    float t = 1.0;
    for (uint a = 0u; a < n; a++) {
        uvec4 node = oit_node(node_of[a]);
        vec2 rg = unpackHalf2x16(node.y);
        vec2 ba = unpackHalf2x16(node.z);
        acc = vec3(rg, ba.x) * ba.y + acc * (1.0 - ba.y);
        t *= 1.0 - ba.y;
    }
    float alpha = 1.0 - t;
    colour = alpha > 0.0 ? vec4(acc / alpha, alpha) : vec4(0.0);
}
