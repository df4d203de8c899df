#version 450
// The renderer's filtered copy of the transfer for fragment mode (docs/filtering.md): level 0
// of a mip chain, which blits fill from it. Push constant `weight`: 0, a plain copy (the `mip`
// filter, and the prefiltered chain's level 0: the unfiltered look); 1, each shell's
// coefficients scaled by the light its alpha absorbs in the column, T_{s+1} - T_s (its
// transmittance pair, `pairs0` layer s), so the filtered dot product e . t' is the
// footprint's mean of the light the shell adds (linear in the transfer): what the prefiltered
// levels above 0 are built from. One invocation per texel and shell, over its ceil(K/4)
// layers (LAYERS, constant 0), or its own with PER_SHELL (constant 1).
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require
#define TRANSFER_SHELL_TABLE 3
#include "transfer_layout.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 1) uniform sampler2DArray pairs0;
layout(set = 0, binding = 2, OUT_FORMAT) uniform writeonly image2DArray filtered;

layout(constant_id = 0) const uint LAYERS = 1u;
layout(constant_id = 1) const bool PER_SHELL = false;
layout(push_constant) uniform FilterPush {
    uint shells;
    uint weight;   // 0: none, 1: T_{s+1} - T_s
} fp;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    uvec2 dims = uvec2(imageSize(filtered).xy);
    if (id.x >= dims.x || id.y >= dims.y || id.z >= fp.shells) {
        return;
    }
    ivec2 p = ivec2(id.xy);
    uint base = transfer_layer(id.z, LAYERS, 0u);
    uint count = LAYERS;
    if (PER_SHELL) {
        uvec2 row = shell_table[id.z];
        base = row.x;
        count = row.y;
    }
    float weight = 1.0;
    if (fp.weight == 1u) {
        vec2 t = texelFetch(pairs0, ivec3(p, int(id.z)), 0).rg;
        weight = max(t.y - t.x, 0.0);
    }
    [[unroll]] for (uint j = 0u; j < LAYERS; ++j) {
        if (j >= count) {
            break;
        }
        ivec3 at = ivec3(p, int(base + j));
        imageStore(filtered, at, texelFetch(transfer_tex, at, 0) * weight);
    }
}
