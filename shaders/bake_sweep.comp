#version 450
// The fast bake (`bake.method = "sweep"`, src/bake/sweep.rs is its CPU twin): one dispatch per
// shell, in sweep order (top down for directions going up, bottom up toward a transparent
// skin). For each direction of the batch, with its stride m, and each voxel of the shell:
//   T = exp(-r * sum over the direction's pattern of len * rho)   (m shells of walk)
//     * bilinear(T of the shell m on, texel + m o)                (when that shell exists and
//                                                                  the walk reached it)
// T is stored in the direction's ring of m + 1 planes (`paths`; the shell m on is m dispatches
// back), and t_i += T * w_d * Y_i(d) accumulates in registers.
// * The pattern is the same for every voxel of the lattice, so it is built once per direction
//   on the CPU. Density is read from a 2W x 2H tiled copy of each shell with `pad_shells` zero
//   shells below and above, so a piece is one signed offset into it (shell step * 4WH +
//   dy * 2W + dx, 0 <= dx < W, 0 <= dy < H) and needs neither wrapping nor a test at the exit
//   face.
// * One invocation owns TEXELS texels (g, g + G, g + 2G, ...): every load that is the same for
//   all texels (pattern pieces, direction headers, the SH table) is made once for all of them.
// * Batches: where one batch holds every direction the shell's texels are stored directly.
//   Otherwise a batch that is not the first reads the f32 accumulator back and one that is not
//   the last writes it.
// OUT_FORMAT is rgba32f or rgba16f (set by build.rs).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 64) in;

#define TEXELS 4

// One direction's header, packed into a uvec4 (one load instead of twelve):
//   x: first piece in `pieces`
//   y: pieces (bits 0-15) | first ring slot of the direction in `paths` (bits 16-31)
//   z: floor(m o.x) wrapped into [0, W) (bits 0-11) | floor(m o.y) wrapped into [0, H)
//      (12-23) | stride m (24-30) | recurse (31: the walk reached the shell m on)
//   w: packUnorm2x16(fract(m o))
// Row j of the SH table is direction j of this order (GpuBake uploads the directions so).

layout(std430, set = 0, binding = 0) readonly buffer Meta { uvec4 meta[]; };
layout(std430, set = 0, binding = 1) readonly buffer Pieces { uvec2 pieces[]; }; // offset (signed), bits(len)
layout(std430, set = 0, binding = 2) readonly buffer Table { float ytab[]; };
layout(std430, set = 0, binding = 3) readonly buffer Density { float tiled[]; }; // 4 W H per shell
layout(std430, set = 0, binding = 4) buffer Rings { float paths[]; }; // T, one plane per slot
layout(set = 0, binding = 5, OUT_FORMAT) uniform writeonly image2DArray transfer_out;
layout(std430, set = 0, binding = 6) buffer Accumulator { float acc_buf[]; };

layout(constant_id = 0) const int NUM_COEFFS = 25;
const int LAYERS = (NUM_COEFFS + 3) / 4;

#define FLAG_FIRST_BATCH 1u
#define FLAG_LAST_BATCH 2u

layout(push_constant) uniform Push {
    uvec3 dims;         // width, height, shells
    uint shell;
    uint up;            // 1: shells top down (directions going up), 0: bottom up
    uint first_meta;
    uint dir_count;
    uint pad_shells;    // zero shells below and above the tiled density
    float absorption;   // the paper's r
    uint flags;
} pc;

void main() {
    uint w = pc.dims.x, h = pc.dims.y;
    uint plane = w * h;
    uint groups = (plane + TEXELS - 1) / TEXELS;
    uint g = gl_GlobalInvocationID.x;
    if (g >= groups) {
        return;
    }
    const int k = NUM_COEFFS;
    uint px[TEXELS], py[TEXELS], tile[TEXELS];
    bool live[TEXELS];
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        uint p = g + uint(t) * groups;
        live[t] = p < plane;
        p = min(p, plane - 1u);
        px[t] = p % w;
        py[t] = p / w;
        tile[t] = py[t] * 2u * w + px[t];
    }
    uint own_base = (pc.shell + pc.pad_shells) * 4u * plane;

    float acc[TEXELS][LAYERS * 4];
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        [[unroll]] for (int i = 0; i < LAYERS * 4; ++i) {
            acc[t][i] = 0.0;
        }
    }
    if ((pc.flags & FLAG_FIRST_BATCH) == 0u) {
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            uint base = (pc.shell * plane + py[t] * w + px[t]) * uint(k);
            [[unroll]] for (int i = 0; i < k; ++i) {
                acc[t][i] = acc_buf[base + uint(i)];
            }
        }
    }
    for (uint j = 0; j < pc.dir_count; ++j) {
        uvec4 m = meta[pc.first_meta + j];
        uint m_first = m.x;
        uint m_count = m.y & 0xffffu;
        uint m_slot0 = m.y >> 16;
        uint m_ox = m.z & 0xfffu;
        uint m_oy = (m.z >> 12) & 0xfffu;
        uint m_stride = (m.z >> 24) & 0x7fu;
        bool m_recurse = (m.z >> 31) != 0u;
        vec2 m_f = unpackUnorm2x16(m.w);
        float q[TEXELS];
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            q[t] = 0.0;
        }
        for (uint e = m_first; e < m_first + m_count; ++e) {
            uvec2 piece = pieces[e];
            float len = uintBitsToFloat(piece.y);
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                q[t] += len * tiled[own_base + tile[t] + piece.x];
            }
        }
        // The ring: shell s lives in slot s mod (m + 1); the shell m on (s + m going up,
        // s - m going down) is then in slot (s + m) or (s + 1) mod (m + 1), never s's own.
        uint ring = m_stride + 1u;
        uint write_plane = (m_slot0 + pc.shell % ring) * plane;
        bool read = m_recurse
            && (pc.up != 0u ? pc.shell + m_stride < pc.dims.z : pc.shell >= m_stride);
        uint read_plane = (m_slot0 + (pc.up != 0u ? pc.shell + m_stride : pc.shell + 1u) % ring) * plane;
        float tr[TEXELS];
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            tr[t] = q[t] == 0.0 ? 1.0 : exp(-pc.absorption * q[t]);
            if (read) {
                uint x0 = px[t] + m_ox;
                x0 = x0 >= w ? x0 - w : x0;
                uint x1 = x0 + 1u == w ? 0u : x0 + 1u;
                uint y0 = py[t] + m_oy;
                y0 = y0 >= h ? y0 - h : y0;
                uint y1 = y0 + 1u == h ? 0u : y0 + 1u;
                // a + f (b - a): exactly a where a = b, like the CPU twin.
                float a0 = paths[read_plane + y0 * w + x0];
                float a = a0 + m_f.x * (paths[read_plane + y0 * w + x1] - a0);
                float b0 = paths[read_plane + y1 * w + x0];
                float b = b0 + m_f.x * (paths[read_plane + y1 * w + x1] - b0);
                tr[t] *= a + m_f.y * (b - a);
            }
            if (live[t]) {
                paths[write_plane + py[t] * w + px[t]] = tr[t];
            }
        }
        uint row = (pc.first_meta + j) * uint(k);
        [[unroll]] for (int i = 0; i < k; ++i) {
            float y = ytab[row + uint(i)];
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                acc[t][i] += tr[t] * y;
            }
        }
    }
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        if (!live[t]) {
            continue;
        }
        if ((pc.flags & FLAG_LAST_BATCH) == 0u) {
            uint base = (pc.shell * plane + py[t] * w + px[t]) * uint(k);
            [[unroll]] for (int i = 0; i < k; ++i) {
                acc_buf[base + uint(i)] = acc[t][i];
            }
        } else {
            [[unroll]] for (int j = 0; j < LAYERS; ++j) {
                vec4 texel = vec4(acc[t][4 * j], acc[t][4 * j + 1], acc[t][4 * j + 2], acc[t][4 * j + 3]);
                imageStore(transfer_out, ivec3(px[t], py[t], pc.shell * uint(LAYERS) + uint(j)), texel);
            }
        }
    }
}
