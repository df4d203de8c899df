// The per-vertex fur mask (src/render/mesh/maps.rs): a factor in [0, 1] on the fur's opacity,
// as the density map is (0: bare skin). MASK (constant_id 3) is false without a mask: the
// vertex shaders then read no buffer (a one-entry placeholder is bound) and the fragments
// multiply by nothing, so an unmasked frame is the frame without this file bit for bit. The
// vertex shaders define FURPRT_MASK_BUFFER for the buffer and mask_at.
#ifndef FURPRT_MASK_GLSL
#define FURPRT_MASK_GLSL

layout(constant_id = 3) const bool MASK = false;

#ifdef FURPRT_MASK_BUFFER
layout(std430, set = 0, binding = 13) readonly buffer FurMask { float fur_mask[]; };

float mask_at(uint v) {
    return MASK ? fur_mask[v] : 1.0;
}
#endif

#endif
