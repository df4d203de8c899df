#version 450
// The renderer's filtered copy of the transfer for fragment mode (docs/filtering.md): level 0
// of a mip chain the host side then builds by blits. With PREMULTIPLY (constant 2) each
// shell's coefficients are scaled by the light weight its alpha absorbs, T_{s+1} - T_s (the
// transmittance pair of shell s, `trans_tex` layer s, level 0), so the filtered dot product
// e . t' is the footprint's mean of the light the shell adds, W_s (linear in the transfer);
// without, a plain copy (the `mip` filter). One invocation per texel and shell, over its
// ceil(K/4) layers (LAYERS, constant 0), or its own layers with PER_SHELL (constant 1).
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require
#define TRANSFER_SHELL_TABLE 3
#include "transfer_layout.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2DArray transfer_tex;
layout(set = 0, binding = 1) uniform sampler2DArray trans_tex;
layout(set = 0, binding = 2, OUT_FORMAT) uniform writeonly image2DArray filtered;

layout(constant_id = 0) const uint LAYERS = 1u;
layout(constant_id = 1) const bool PER_SHELL = false;
layout(constant_id = 2) const bool PREMULTIPLY = false;
layout(push_constant) uniform FilterPush {
    uint shells;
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
    if (PREMULTIPLY) {
        vec2 t = texelFetch(trans_tex, ivec3(p, int(id.z)), 0).rg;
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
