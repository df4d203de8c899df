// Fur that moves (docs/dynamics.md; the f64 twins are fur::dynamics's bend and bend_offset): the tip's offset x from dynamics.comp's state, its part along the
// extrusion normal N removed and its length capped at mesh.bend.z; the point at height h of
// the nominal H = mesh.fur.x moves by x (h / H)^p. The light is not turned (a shear keeps the
// shells' layers; docs/dynamics.md, "Light on bent fur"). Invariant: a zero offset moves
// nothing, bit for bit, so still fur without forces draws the frame without
// dynamics. Needs BEND_BINDING (the state's binding in set 0) defined before inclusion.
#ifndef FURPRT_BEND_GLSL
#define FURPRT_BEND_GLSL

struct BendTip {
    vec4 offset;
    vec4 velocity;
    vec4 last;
    vec4 before;
};
layout(std430, set = 0, binding = BEND_BINDING) readonly buffer BendState { BendTip bend_tips[]; };

// The tangential, bounded offset of vertex v's tip at world normal N (unit); read only where
// mesh.bend.x == 1 (the fur moves this frame: the callers' guard).
vec3 bend_offset(uint v, vec3 N) {
    vec3 x = bend_tips[v].offset.xyz;
    vec3 t = x - N * dot(x, N);
    float l = length(t);
    return l > mesh.bend.z ? t * (mesh.bend.z / l) : t;
}

// The shift of the point at height h.
vec3 bent(vec3 offset, float h) {
    return offset * pow(clamp(h / mesh.fur.x, 0.0, 1.0), mesh.bend.y);
}

#endif
