#version 450
// The fur tips' springs, once per frame before the rotation pass (src/render/mesh/dynamics.rs;
// the f64 reference is fur::dynamics, docs/dynamics.md). Per vertex: the posed position taken
// to the world; a jump past `teleport` restarts the tip at rest; the surface's acceleration
// from its last three positions (the second divided difference over the last two frame
// times, once three are known); the force g - a + wind held over the frame; `substeps` equal
// trapezoidal substeps of the spring x'' = -k x - c x' + f.
layout(local_size_x = 64) in;

struct Tip {
    vec4 offset;    // xyz: the tip's offset (world)
    vec4 velocity;  // xyz
    vec4 last;      // xyz: the last frame's world position; w: positions seen (0, 1, 2)
    vec4 before;    // xyz: the one before
};

layout(std430, set = 0, binding = 0) buffer State { Tip tips[]; };
layout(std430, set = 0, binding = 1) readonly buffer Positions { float positions[]; };

layout(push_constant) uniform DynamicsPush {
    mat4 model;
    vec4 gravity;   // xyz; w: this frame's dt (s)
    vec4 wind;      // xyz; w: the previous frame's dt (s)
    vec4 spring;    // x: k, y: c, z: the teleport bound (world), w: unused
    uvec4 counts;   // x: vertices, y: substeps, z, w: position offset and stride (floats)
} pc;

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= pc.counts.x) {
        return;
    }
    uint o = pc.counts.z + v * pc.counts.w;
    vec3 p = (pc.model * vec4(positions[o], positions[o + 1u], positions[o + 2u], 1.0)).xyz;
    Tip t = tips[v];
    float seen = t.last.w;
    if (seen > 0.0 && !(length(p - t.last.xyz) <= pc.spring.z)) {
        seen = 0.0;
        t.offset = vec4(0.0);
        t.velocity = vec4(0.0);
    }
    float dt = pc.gravity.w;
    float dt0 = pc.wind.w;
    vec3 a = vec3(0.0);
    if (seen >= 2.0 && dt > 0.0 && dt0 > 0.0) {
        vec3 v0 = (t.last.xyz - t.before.xyz) / dt0;
        vec3 v1 = (p - t.last.xyz) / dt;
        a = 2.0 * (v1 - v0) / (dt0 + dt);
    }
    vec3 f = pc.gravity.xyz - a + pc.wind.xyz;
    if (dt > 0.0) {
        float k = pc.spring.x;
        float c = pc.spring.y;
        float h = dt / float(pc.counts.y);
        float s = 0.5 * h * c + 0.25 * h * h * k;
        float keep = (1.0 - s) / (1.0 + s);
        float gain = 1.0 / (1.0 + s);
        vec3 x = t.offset.xyz;
        vec3 u = t.velocity.xyz;
        for (uint i = 0u; i < pc.counts.y; i++) {
            vec3 u2 = keep * u + gain * h * (f - k * x);
            x += 0.5 * h * (u + u2);
            u = u2;
        }
        t.offset.xyz = x;
        t.velocity.xyz = u;
    }
    t.before = t.last;
    t.last = vec4(p, min(seen + 1.0, 2.0));
    tips[v] = t;
}
