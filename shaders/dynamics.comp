#version 450
// The fur tips' springs, once per frame before the rotation pass (src/render/mesh/dynamics.rs;
// the f64 reference is fur::dynamics, docs/dynamics.md). Per vertex: the posed position taken
// to the world; the first time and after a jump past `teleport` the tip restarts at rest in
// its static deflection under gravity and the wind; the surface's acceleration from its last
// three positions (the second divided difference over the last two frame times, once three
// are known) or, with host velocities, from its last two velocities; the force
// g - a + wind(p, t) held over the frame; `substeps` equal trapezoidal substeps of the spring
// x'' = -k x - c x' + f.
layout(local_size_x = 64) in;

struct Tip {
    vec4 offset;    // xyz: the tip's offset (world)
    vec4 velocity;  // xyz
    vec4 last;      // xyz: the last frame's world position; w: positions seen (0, 1, 2)
    vec4 before;    // xyz: the one before, or with host velocities the last world velocity
};

layout(std430, set = 0, binding = 0) buffer State { Tip tips[]; };
layout(std430, set = 0, binding = 1) readonly buffer Positions { float positions[]; };
layout(std430, set = 0, binding = 2) readonly buffer Velocities { float velocities[]; };

// src/render/mesh/dynamics.rs's DynamicsUniform (std140, size asserted there).
layout(set = 0, binding = 3) uniform DynamicsFrame {
    mat4 model;
    vec4 gravity;    // xyz; w: this frame's dt (s)
    vec4 wind;       // xyz: the mean; w: the previous frame's dt (s)
    vec4 spring;     // x: k, y: c, z: the teleport bound (world), w: the time (s)
    uvec4 counts;    // x: vertices, y: substeps, z, w: position offset and stride (floats)
    uvec4 host;      // x: 1 with host velocities; y, z: their offset and stride (floats)
    vec4 wave_k[3];  // xyz: k_i, w: omega_i (fur::dynamics::Wind)
    vec4 wave_a[3];  // xyz: the direction times the amplitude, w: the phase
} u;

vec3 wind_at(vec3 p) {
    vec3 w = u.wind.xyz;
    for (int i = 0; i < 3; ++i) {
        w += u.wave_a[i].xyz * sin(dot(u.wave_k[i].xyz, p) - u.wave_k[i].w * u.spring.w + u.wave_a[i].w);
    }
    return w;
}

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= u.counts.x) {
        return;
    }
    uint o = u.counts.z + v * u.counts.w;
    vec3 p = (u.model * vec4(positions[o], positions[o + 1u], positions[o + 2u], 1.0)).xyz;
    vec3 vel = vec3(0.0);
    bool host = u.host.x == 1u;
    if (host) {
        uint h = u.host.y + v * u.host.z;
        vel = mat3(u.model) * vec3(velocities[h], velocities[h + 1u], velocities[h + 2u]);
    }
    Tip t = tips[v];
    float seen = t.last.w;
    vec3 still = u.gravity.xyz + wind_at(p);
    float k = u.spring.x;
    if (seen == 0.0 || !(length(p - t.last.xyz) <= u.spring.z)) {
        seen = 0.0;
        t.offset = vec4(still / k, 0.0);
        t.velocity = vec4(0.0);
    }
    float dt = u.gravity.w;
    float dt0 = u.wind.w;
    vec3 a = vec3(0.0);
    if (host) {
        if (seen >= 1.0 && dt > 0.0) {
            a = (vel - t.before.xyz) / dt;
        }
    } else if (seen >= 2.0 && dt > 0.0 && dt0 > 0.0) {
        vec3 v0 = (t.last.xyz - t.before.xyz) / dt0;
        vec3 v1 = (p - t.last.xyz) / dt;
        a = 2.0 * (v1 - v0) / (dt0 + dt);
    }
    vec3 f = still - a;
    if (dt > 0.0) {
        float c = u.spring.y;
        float h = dt / float(u.counts.y);
        float s = 0.5 * h * c + 0.25 * h * h * k;
        float keep = (1.0 - s) / (1.0 + s);
        float gain = 1.0 / (1.0 + s);
        vec3 x = t.offset.xyz;
        vec3 w = t.velocity.xyz;
        for (uint i = 0u; i < u.counts.y; i++) {
            vec3 w2 = keep * w + gain * h * (f - k * x);
            x += 0.5 * h * (w + w2);
            w = w2;
        }
        t.offset.xyz = x;
        t.velocity.xyz = w;
    }
    t.before = host ? vec4(vel, 0.0) : t.last;
    t.last = vec4(p, min(seen + 1.0, 2.0));
    tips[v] = t;
}
