// Eq. 4's march: exact voxel traversal from a voxel centre, the twin of
// src/bake/transmittance.rs (same crossing rule (n + 1/2) * size / |w|, same tie order:
// z, then x, then y; x and y periodic; top unoccluded; skin opaque or transparent).
#ifndef FURPRT_MARCH_GLSL
#define FURPRT_MARCH_GLSL

#define SKIN_OPAQUE 0u
#define SKIN_TRANSPARENT 1u

// Returns sum(rho * length) along `dir`, or -1.0 when the opaque skin blocks the ray.
// Requires a texel buffer `density` (r32f) indexed (s * H + y) * W + x in scope.
float march_optical_path(uvec3 voxel, vec3 dir, uvec3 dims, vec3 size, float max_len, uint skin) {
    if (skin == SKIN_OPAQUE && dir.z < 0.0) {
        return -1.0;
    }
    const float inf = uintBitsToFloat(0x7f800000u);
    vec3 delta = vec3(inf);
    if (dir.x != 0.0) delta.x = size.x / abs(dir.x);
    if (dir.y != 0.0) delta.y = size.y / abs(dir.y);
    if (dir.z != 0.0) delta.z = size.z / abs(dir.z);
    uint x = voxel.x, y = voxel.y, z = voxel.z;
    vec3 n = vec3(0.0);
    vec3 tn = 0.5 * delta;
    uint plane = dims.x * dims.y;
    float t = 0.0;
    float sum = 0.0;
    for (;;) {
        float t_exit = min(min(tn.x, tn.y), min(tn.z, max_len));
        sum += texelFetch(density, int(z * plane + y * dims.x + x)).r * (t_exit - t);
        t = t_exit;
        if (t >= max_len) {
            return sum;
        }
        if (tn.z <= tn.x && tn.z <= tn.y) {
            n.z += 1.0;
            tn.z = (n.z + 0.5) * delta.z;
            if (dir.z > 0.0) {
                z += 1u;
                if (z >= dims.z) return sum;
            } else {
                if (z == 0u) return skin == SKIN_OPAQUE ? -1.0 : sum;
                z -= 1u;
            }
        } else if (tn.x <= tn.y) {
            n.x += 1.0;
            tn.x = (n.x + 0.5) * delta.x;
            if (dir.x > 0.0) {
                x = (x + 1u == dims.x) ? 0u : x + 1u;
            } else {
                x = (x == 0u) ? dims.x - 1u : x - 1u;
            }
        } else {
            n.y += 1.0;
            tn.y = (n.y + 0.5) * delta.y;
            if (dir.y > 0.0) {
                y = (y + 1u == dims.y) ? 0u : y + 1u;
            } else {
                y = (y == 0u) ? dims.y - 1u : y - 1u;
            }
        }
    }
}

#endif
