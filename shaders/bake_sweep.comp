#version 450
// The fast bake (`bake.method = "sweep"`, src/bake/sweep.rs is its CPU twin): one dispatch per
// shell, in sweep order (top down for directions going up, bottom up toward a transparent
// skin). For each direction of the batch, with its stride m, and each voxel of the shell:
//   T = exp(-r * sum over the direction's pattern of len * rho)   (m shells of walk)
//     * bilinear(T of the shell m on, texel + m o)                (when that shell exists and
//                                                                  the walk reached it)
// T is stored in the direction's ring of m + 1 planes (written as `paths_out`, read back as
// `paths`; the shell m on is m dispatches back), and t_i += T * w_d * Y_i(d) accumulates in
// registers.
// * The pattern is the same for every voxel of the lattice, so it is built once per direction
//   on the CPU. Density is read from a tiled copy of each shell, 2H rows of ROW floats (each
//   row twice, rounded up to a whole vec4), with `pad_shells` zero shells below and above, so a
//   piece is one signed offset into it (shell step * ROW * 2H + dy * ROW + dx, 0 <= dx < W,
//   0 <= dy < H) and needs neither wrapping nor a test at the exit face.
// * One invocation owns a quad of TEXELS = 4 texels adjacent in x (x = 4 qx ... 4 qx + 3):
//   every load that is the same for all of them (pattern pieces, direction headers, the SH
//   table) is made once, and a piece's four density values are four consecutive floats whose
//   alignment (the piece offset mod 4) is the same for every quad, so they come in one or two
//   vec4 fetches instead of four.
// * Batches: where one batch holds every direction the shell's texels are stored directly.
//   Otherwise a batch that is not the first reads the f32 accumulator back and one that is not
//   the last writes it.
// * Where the data lives follows how each value is read. What is the same for every invocation
//   of a dispatch (headers, pieces, SH rows) is in uniform buffers: one window of UBO_VEC4S
//   vec4s per batch (the host binds each batch's window at an aligned offset). What each
//   invocation reads at its own address (density, the finished shells of the rings) is read
//   through uniform texel buffers; the rings are written as a storage buffer (a different
//   plane from every one this dispatch reads). On llvmpipe this halved the sweep's time: its
//   storage-buffer loads are one masked scalar load per lane even where the address is the same
//   for all lanes, while uniform-buffer loads at a uniform address are one scalar load, and
//   texel fetches are gathers without the per-lane branches (README "The sweep"). Fetching a
//   quad's values as vec4s (density always, rings where W is a multiple of 4) took off about a
//   fifth more.
// OUT_FORMAT is rgba32f or rgba16f (set by build.rs).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 64) in;

#define TEXELS 4

// One direction's header, packed into a uvec4 (one load instead of twelve):
//   x: first piece in `pieces`, counted from the batch's first
//   y: pieces (bits 0-15) | first ring slot of the direction in the rings (bits 16-31)
//   z: floor(m o.x) wrapped into [0, W) (bits 0-11) | floor(m o.y) wrapped into [0, H)
//      (12-23) | stride m (24-30) | recurse (31: the walk reached the shell m on)
//   w: packUnorm2x16(fract(m o))
// Row j of the SH table is direction j of this order (GpuBake uploads the directions so).

layout(constant_id = 0) const int NUM_COEFFS = 25;
// vec4s in one uniform-buffer window (the device's maxUniformBufferRange, at most 64 KiB).
layout(constant_id = 1) const uint UBO_VEC4S = 1024;
// W is a multiple of 4: every quad is whole and the rings are read and written a quad at a
// time (an rgba32f view, vec4 stores); otherwise a texel at a time (an r32f view).
layout(constant_id = 2) const bool RING_QUADS = false;

// This batch's headers (header j of the batch is meta[j]) and pieces (two per uvec4: piece e
// is pieces[e / 2].xy or .zw, e counted from the batch's first), each window starting at the
// batch's first; the SH table's window starts up to one alignment before the batch's first
// row (pc.row_base floats).
layout(std140, set = 0, binding = 0) uniform Meta { uvec4 meta[UBO_VEC4S]; };
layout(std140, set = 0, binding = 1) uniform Pieces { uvec4 pieces[UBO_VEC4S]; }; // offset (signed), bits(len)
layout(std140, set = 0, binding = 2) uniform Table { vec4 ytab[UBO_VEC4S]; };
layout(set = 0, binding = 3) uniform samplerBuffer tiled; // rgba32f: 4 floats of the tiled density
layout(std430, set = 0, binding = 4) writeonly buffer RingsOut { vec4 paths_out[]; }; // T, one plane per slot
layout(set = 0, binding = 5, OUT_FORMAT) uniform writeonly image2DArray transfer_out;
layout(std430, set = 0, binding = 6) buffer Accumulator { float acc_buf[]; };
layout(set = 0, binding = 7) uniform samplerBuffer paths; // the same rings, read: rgba32f with RING_QUADS, else r32f
const int LAYERS = (NUM_COEFFS + 3) / 4;

#define FLAG_FIRST_BATCH 1u
#define FLAG_LAST_BATCH 2u

layout(push_constant) uniform Push {
    uvec3 dims;         // width, height, shells
    uint shell;
    uint up;            // 1: shells top down (directions going up), 0: bottom up
    uint row_base;      // floats from the SH window's start to the batch's first row
    uint dir_count;
    uint pad_shells;    // zero shells below and above the tiled density
    float absorption;   // the paper's r
    uint flags;
} pc;

void main() {
    uint w = pc.dims.x, h = pc.dims.y;
    uint plane = w * h;
    uint quads = (w + 3u) / 4u;
    uint g = gl_GlobalInvocationID.x;
    if (g >= quads * h) {
        return;
    }
    const int k = NUM_COEFFS;
    uint qx = g % quads;
    uint y = g / quads;
    // The quad's texels (x = px[t], y): lanes past the row's end (W not a multiple of 4)
    // repeat its last texel and store nothing.
    uint px[TEXELS];
    bool live[TEXELS];
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        uint x = 4u * qx + uint(t);
        live[t] = x < w;
        px[t] = min(x, w - 1u);
    }
    // Float index of this quad's first texel in its own shell of the tiled density: a
    // multiple of 4, so own + piece offset has the piece offset's alignment.
    uint trow = (2u * w + 3u) & ~3u;
    uint own = (pc.shell + pc.pad_shells) * trow * 2u * h + y * trow + 4u * qx;
    // A ring plane: H rows of RW floats; with RING_QUADS each row carries its first 4 values
    // again after its end, so a quad's bilinear footprint is 5 consecutive floats.
    uint rw = RING_QUADS ? w + 4u : w;
    uint ring_plane = rw * h;

    float acc[TEXELS][LAYERS * 4];
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        [[unroll]] for (int i = 0; i < LAYERS * 4; ++i) {
            acc[t][i] = 0.0;
        }
    }
    if ((pc.flags & FLAG_FIRST_BATCH) == 0u) {
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            uint base = (pc.shell * plane + y * w + px[t]) * uint(k);
            [[unroll]] for (int i = 0; i < k; ++i) {
                acc[t][i] = acc_buf[base + uint(i)];
            }
        }
    }
    for (uint j = 0; j < pc.dir_count; ++j) {
        uvec4 m = meta[j];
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
            uvec4 pair = pieces[e >> 1];
            uvec2 piece = (e & 1u) == 0u ? pair.xy : pair.zw;
            float len = uintBitsToFloat(piece.y);
            // Floats at + 0 ... at + 3 (lanes past the row's end read the row's padding or the
            // next row: they are not stored).
            uint at = own + piece.x;
            uint shift = piece.x & 3u; // the same for every quad
            vec4 lo = texelFetch(tiled, int(at >> 2));
            vec4 rho = lo;
            if (shift != 0u) {
                vec4 hi = texelFetch(tiled, int(at >> 2) + 1);
                rho = shift == 1u ? vec4(lo.yzw, hi.x)
                    : shift == 2u ? vec4(lo.zw, hi.xy)
                    : vec4(lo.w, hi.xyz);
            }
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                q[t] += len * rho[t];
            }
        }
        // The ring: shell s lives in slot s mod (m + 1); the shell m on (s + m going up,
        // s - m going down) is then in slot (s + m) or (s + 1) mod (m + 1), never s's own.
        uint ring = m_stride + 1u;
        uint write_plane = (m_slot0 + pc.shell % ring) * ring_plane;
        bool read = m_recurse
            && (pc.up != 0u ? pc.shell + m_stride < pc.dims.z : pc.shell >= m_stride);
        uint read_plane = (m_slot0 + (pc.up != 0u ? pc.shell + m_stride : pc.shell + 1u) % ring) * ring_plane;
        float tr[TEXELS];
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            tr[t] = q[t] == 0.0 ? 1.0 : exp(-pc.absorption * q[t]);
        }
        if (RING_QUADS) {
            if (read) {
                // Texels x0 = 4 qx + ox ... + 3 (wrapped once: the row's apron holds the
                // wrapped neighbours) and their right neighbours: 5 floats from x0 on, in two
                // aligned vec4s (W and RW are multiples of 4, so x0's alignment is ox's).
                uint x0 = 4u * qx + m_ox;
                x0 = x0 >= w ? x0 - w : x0;
                uint y0 = y + m_oy;
                y0 = y0 >= h ? y0 - h : y0;
                uint y1 = y0 + 1u == h ? 0u : y0 + 1u;
                uint shift = m_ox & 3u;
                vec4 rows[2];
                float next[2];
                [[unroll]] for (int r = 0; r < 2; ++r) {
                    int at = int((read_plane + (r == 0 ? y0 : y1) * rw + x0 - shift) >> 2);
                    vec4 lo = texelFetch(paths, at);
                    vec4 hi = texelFetch(paths, at + 1);
                    rows[r] = shift == 0u ? lo
                        : shift == 1u ? vec4(lo.yzw, hi.x)
                        : shift == 2u ? vec4(lo.zw, hi.xy)
                        : vec4(lo.w, hi.xyz);
                    next[r] = hi[shift];
                }
                vec4 right0 = vec4(rows[0].yzw, next[0]);
                vec4 right1 = vec4(rows[1].yzw, next[1]);
                // a + f (b - a): exactly a where a = b, like the CPU twin.
                vec4 a = rows[0] + m_f.x * (right0 - rows[0]);
                vec4 b = rows[1] + m_f.x * (right1 - rows[1]);
                vec4 v = a + m_f.y * (b - a);
                [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                    tr[t] *= v[t];
                }
            }
            vec4 out_t = vec4(tr[0], tr[1], tr[2], tr[3]);
            uint at = (write_plane + y * rw + 4u * qx) >> 2;
            paths_out[at] = out_t;
            if (qx == 0u) {
                paths_out[at + (w >> 2)] = out_t; // the apron
            }
        } else {
            // A texel at a time: plain W-float rows, wrapped per texel.
            uint y0 = y + m_oy;
            y0 = y0 >= h ? y0 - h : y0;
            uint y1 = y0 + 1u == h ? 0u : y0 + 1u;
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                if (read) {
                    uint x0 = px[t] + m_ox;
                    x0 = x0 >= w ? x0 - w : x0;
                    uint x1 = x0 + 1u == w ? 0u : x0 + 1u;
                    // a + f (b - a): exactly a where a = b, like the CPU twin.
                    float a0 = texelFetch(paths, int(read_plane + y0 * w + x0)).r;
                    float a = a0 + m_f.x * (texelFetch(paths, int(read_plane + y0 * w + x1)).r - a0);
                    float b0 = texelFetch(paths, int(read_plane + y1 * w + x0)).r;
                    float b = b0 + m_f.x * (texelFetch(paths, int(read_plane + y1 * w + x1)).r - b0);
                    tr[t] *= a + m_f.y * (b - a);
                }
                if (live[t]) {
                    uint at = write_plane + y * w + px[t];
                    paths_out[at >> 2][at & 3u] = tr[t];
                }
            }
        }
        uint row = pc.row_base + j * uint(k);
        [[unroll]] for (int i = 0; i < k; ++i) {
            uint at = row + uint(i);
            float wy = ytab[at >> 2][at & 3u]; // w_d Y_i(d)
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                acc[t][i] += tr[t] * wy;
            }
        }
    }
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        if (!live[t]) {
            continue;
        }
        if ((pc.flags & FLAG_LAST_BATCH) == 0u) {
            uint base = (pc.shell * plane + y * w + px[t]) * uint(k);
            [[unroll]] for (int i = 0; i < k; ++i) {
                acc_buf[base + uint(i)] = acc[t][i];
            }
        } else {
            [[unroll]] for (int j = 0; j < LAYERS; ++j) {
                vec4 texel = vec4(acc[t][4 * j], acc[t][4 * j + 1], acc[t][4 * j + 2], acc[t][4 * j + 3]);
                imageStore(transfer_out, ivec3(px[t], y, pc.shell * uint(LAYERS) + uint(j)), texel);
            }
        }
    }
}
