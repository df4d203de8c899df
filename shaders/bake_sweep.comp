#version 450
// The fast bake (`bake.method = "sweep"`, src/bake/sweep.rs is its CPU twin): one dispatch per
// shell, in sweep order (top down for directions going up, bottom up toward a transparent
// skin). For each direction of the batch, with its stride m, and each voxel of the shell, the
// optical depth to the top (or the transparent bottom)
//   tau = r * sum over the direction's pattern of len * rho      (m shells of walk)
//       + read(tau of the shell m on, texel + m o)               (when that shell exists and
//                                                                 the walk reached it)
// is stored in the direction's ring (written as `paths_out`, read back as `paths`; the shell m
// on is m dispatches back). `read` interpolates bilinearly in transmittance (blend_depth) and
// is exact at a whole-texel offset (the lattice directions of `bake.snap_deg`). Where the march
// stops rays inside the volume (J whole strides of max_ray_length reach a shell that exists),
// the depth it sees is tau - read(tau of the shell J m on, texel + J m o) + r * (the tail's
// len * rho), so the ring then holds J m + 1 planes. T = exp(-that), and t_i += T * w_d * Y_i(d)
// accumulates in registers.
// * The pattern is the same for every voxel of the lattice, so it is built once per direction
//   on the CPU. Density is read from a tiled copy of each shell, 2H rows of ROW floats (each
//   row twice, rounded up to a whole vec4), with one zero shell below and above, so a piece is
//   one signed offset into it (shell step * ROW * 2H + dy * ROW + dx, 0 <= dx < W, 0 <= dy < H)
//   and needs no wrapping. A walk ends at the first piece past the exit face: the pieces are in
//   shell order, and the offsets of shell step n lie in [n P, (n + 1) P), P = ROW * 2H, so going
//   up the first offset at or past (S - shell) P is past the top (going down, the first below
//   -shell P is past the bottom). That one test per piece is what lets a steep direction walk to
//   the top (src/bake/sweep.rs, "Steep directions") at the cost of its shells above, not of the
//   whole volume's height.
// * One invocation owns a quad of TEXELS = 4 texels adjacent in x (x = 4 qx ... 4 qx + 3):
//   every load that is the same for all of them (pattern pieces, direction headers, the SH
//   table) is made once, and a piece's four density values are four consecutive floats whose
//   alignment (the piece offset mod 4) is the same for every quad, so they come in one or two
//   vec4 fetches instead of four.
// * Directions go in pairs: the K terms of two directions are added to the accumulators at
//   once (acc += T_j Y_j + T_j+1 Y_j+1), so each accumulator, more than the registers hold,
//   is loaded and stored once per pair (about 6 % of the sweep's time on llvmpipe).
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
//   texel fetches are gathers without the per-lane branches (docs/sweep.md). Fetching a
//   quad's values as vec4s (density always, rings where W is a multiple of 4) took off about a
//   fifth more.
// OUT_FORMAT is rgba32f or rgba16f (set by tools/furprt-shaders).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "transfer_layout.glsl"

layout(local_size_x = 64) in;

#define TEXELS 4
// The most optical depth one stride adds to a window direction's ring (sweep::DEPTH_CAP).
#define DEPTH_CAP 24.0

// One direction's header, two uvec4s (meta[2 j] and meta[2 j + 1]; two loads instead of 18):
//   x: first piece in `pieces`, counted from the batch's first
//   y: pieces (bits 0-15) | first ring slot of the direction in the rings (bits 16-31)
//   z: floor(m o.x) wrapped into [0, W) (bits 0-11) | floor(m o.y) wrapped into [0, H)
//      (12-23) | stride m (24-30; 0 where it reads no shell) | recurse (31: the walk reached the
//      shell m on)
//   w: packUnorm2x16(fract(m o))
//   second x: the window's tail pieces (bits 0-15, right after the pattern's) | its shells
//      J m (16-31; 0: no window)
//   second y: floor(J m o) wrapped like z (bits 0-23); z: packUnorm2x16(fract(J m o))
// Row j of the SH table is direction j of this order (GpuBake uploads the directions so).

layout(constant_id = 0) const int NUM_COEFFS = 25;
// vec4s in one uniform-buffer window (the device's maxUniformBufferRange, at most 64 KiB).
layout(constant_id = 1) const uint UBO_VEC4S = 1024;
// W is a multiple of 4: every quad is whole and the rings are read and written a quad at a
// time (an rgba32f view, vec4 stores); otherwise a texel at a time (an r32f view).
layout(constant_id = 2) const bool RING_QUADS = false;
// Every direction of the batch has a truncation window (its header's J m is not 0): the ring
// holds optical depths. Otherwise none has, and the ring holds transmittances; the host keeps
// the two kinds in batches of their own, so each pipeline compiles one of the two paths.
layout(constant_id = 3) const bool WINDOWS = false;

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
const int LAYERS = TRANSFER_LAYERS(NUM_COEFFS);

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

// Optical paths (sum of len * rho) of the quad at tiled-density float `own` along pieces
// first ... first + count - 1, up to the first piece past the exit face (`end`, above).
vec4 walk(uint own, uint first, uint count, int end) {
    vec4 q = vec4(0.0);
    bool up = pc.up != 0u;
    for (uint e = first; e < first + count; ++e) {
        uvec4 pair = pieces[e >> 1];
        uvec2 piece = (e & 1u) == 0u ? pair.xy : pair.zw;
        int off = int(piece.x);
        if (up ? off >= end : off < end) {
            break;
        }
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
        q += len * rho;
    }
    return q;
}

// A ring holds transmittance T, or optical depth tau for a direction with a truncation window
// (its two depths are subtracted; T there would underflow in deep fur and lose the difference).
// Reads at texel (x, y) + (ox, oy) + f interpolate bilinearly in transmittance either way; a
// whole-texel offset (f = 0) reads one centre. The corners are (x0, y0), (x1, y0), (x0, y1),
// (x1, y1) per lane; those without weight are not fetched (0). src/bake/sweep.rs `bilinear`
// and `read_depth` are the same in f64.
vec4 blend(vec4 c00, vec4 c10, vec4 c01, vec4 c11, vec2 f) {
    // a + f (b - a): exactly a where a = b, like the CPU twin.
    vec4 a = c00 + f.x * (c10 - c00);
    vec4 b = c01 + f.x * (c11 - c01);
    return a + f.y * (b - a);
}

// Depths: the depth whose transmittance is that interpolation, taken relative to the least
// depth among the corners with weight (no underflow, no lost differences).
vec4 blend_depth(vec4 c00, vec4 c10, vec4 c01, vec4 c11, vec2 f) {
    bool fx = f.x > 0.0, fy = f.y > 0.0;
    vec4 least = c00;
    if (fx) least = min(least, c10);
    if (fy) least = min(least, c01);
    if (fx && fy) least = min(least, c11);
    // a + f (b - a): exactly a where a = b, like the CPU twin (only corners with weight).
    vec4 a = exp(least - c00);
    if (fx) a += f.x * (exp(least - c10) - a);
    if (fy) {
        vec4 b = exp(least - c01);
        if (fx) b += f.x * (exp(least - c11) - b);
        a += f.y * (b - a);
    }
    return least - log(a);
}

// A read's value from its corners: one centre at a whole-texel offset, else the
// interpolation of the ring's kind.
vec4 interpolate(vec4 c00, vec4 c10, vec4 c01, vec4 c11, vec2 f, bool depth) {
    if (f.x == 0.0 && f.y == 0.0) {
        return c00;
    }
    return depth ? blend_depth(c00, c10, c01, c11, f) : blend(c00, c10, c01, c11, f);
}

// RING_QUADS: the quad's texels 4 qx ... + 3 in row y, read at offset (ox, oy) + f from the
// ring plane starting at float `plane` (rows of RW = W + 4 floats, the last 4 an apron that
// repeats the first: a quad's footprint is 5 consecutive floats, in two aligned vec4s).
vec4 read_quads(uint plane, uint qx, uint y, uint ox, uint oy, vec2 f, bool depth) {
    uint w = pc.dims.x, h = pc.dims.y, rw = w + 4u;
    uint x0 = 4u * qx + ox;
    x0 = x0 >= w ? x0 - w : x0;
    uint y0 = y + oy;
    y0 = y0 >= h ? y0 - h : y0;
    uint y1 = y0 + 1u == h ? 0u : y0 + 1u;
    uint shift = ox & 3u; // x0's alignment (W and RW are multiples of 4)
    vec4 rows[2], right[2];
    [[unroll]] for (int r = 0; r < 2; ++r) {
        rows[r] = right[r] = vec4(0.0);
        if (r == 1 && f.y == 0.0) {
            break;
        }
        int at = int((plane + (r == 0 ? y0 : y1) * rw + x0 - shift) >> 2);
        vec4 lo = texelFetch(paths, at);
        vec4 hi = shift != 0u || f.x > 0.0 ? texelFetch(paths, at + 1) : vec4(0.0);
        rows[r] = shift == 0u ? lo
            : shift == 1u ? vec4(lo.yzw, hi.x)
            : shift == 2u ? vec4(lo.zw, hi.xy)
            : vec4(lo.w, hi.xyz);
        right[r] = vec4(rows[r].yzw, hi[shift]);
    }
    return interpolate(rows[0], right[0], rows[1], right[1], f, depth);
}

// Otherwise: the quad's texels px[t] of row y, one r32f fetch per corner, from a plane of
// plain W-float rows, wrapped per texel (lanes past the row's end repeat its last texel).
vec4 read_texels(uint plane, uint px[TEXELS], uint y, uint ox, uint oy, vec2 f, bool depth) {
    uint w = pc.dims.x, h = pc.dims.y;
    uint y0 = y + oy;
    y0 = y0 >= h ? y0 - h : y0;
    uint y1 = y0 + 1u == h ? 0u : y0 + 1u;
    vec4 c[4];
    [[unroll]] for (int t = 0; t < TEXELS; ++t) {
        uint x0 = px[t] + ox;
        x0 = x0 >= w ? x0 - w : x0;
        uint x1 = x0 + 1u == w ? 0u : x0 + 1u;
        c[0][t] = texelFetch(paths, int(plane + y0 * w + x0)).r;
        c[1][t] = f.x > 0.0 ? texelFetch(paths, int(plane + y0 * w + x1)).r : 0.0;
        c[2][t] = f.y > 0.0 ? texelFetch(paths, int(plane + y1 * w + x0)).r : 0.0;
        c[3][t] = f.x > 0.0 && f.y > 0.0 ? texelFetch(paths, int(plane + y1 * w + x1)).r : 0.0;
    }
    return interpolate(c[0], c[1], c[2], c[3], f, depth);
}

// a mod b for a < 2^22 and 0 < b, without an integer division: llvmpipe has no vector integer
// division and runs one scalar division per lane even where every lane has the same a and b
// (three of them per direction cost the sweep about 7 % on the default scene). The float
// quotient is within one of the true one there, and the two corrections take it the rest.
uint mod_small(uint a, uint b) {
    int r = int(a) - int(uint(float(a) / float(b))) * int(b);
    r += r < 0 ? int(b) : 0;
    r -= r >= int(b) ? int(b) : 0;
    return uint(r);
}

// a mod b for a < 2 b.
uint wrap_slot(uint a, uint b) {
    return a >= b ? a - b : a;
}

// Direction j of the batch for the quad: its transmittances tr (T along the direction, to the
// top or the transparent bottom, as the march sees it), after writing its ring.
void transmittance(uint j, uint own, int end, uint qx, uint y, uint px[TEXELS], bool live[TEXELS],
                   uint rw, uint ring_plane, out float tr[TEXELS]) {
    uint w = pc.dims.x;
    uvec4 m = meta[2u * j];
    uvec4 m2 = meta[2u * j + 1u];
    uint m_first = m.x;
    uint m_count = m.y & 0xffffu;
    uint m_slot0 = m.y >> 16;
    uint m_ox = m.z & 0xfffu;
    uint m_oy = (m.z >> 12) & 0xfffu;
    uint m_stride = (m.z >> 24) & 0x7fu;
    bool m_recurse = (m.z >> 31) != 0u;
    vec2 m_f = unpackUnorm2x16(m.w);
    uint w_tail = m2.x & 0xffffu;
    uint w_shells = m2.x >> 16;
    uint w_ox = m2.y & 0xfffu;
    uint w_oy = (m2.y >> 12) & 0xfffu;
    vec2 w_f = unpackUnorm2x16(m2.z);
    // The ring: shell s lives in slot s mod R, R = (the window's shells, else m) + 1;
    // the shells m and J m on (s + n going up, s - n going down) are then in other slots.
    // A direction that reads no shell (a steep one's walk to the top) has m = 0 in its
    // header and one slot.
    uint ring = max(m_stride, w_shells) + 1u;
    bool up = pc.up != 0u;
    uint slot = mod_small(pc.shell, ring);
    uint write_plane = (m_slot0 + slot) * ring_plane;
    bool read = m_recurse && (up ? pc.shell + m_stride < pc.dims.z : pc.shell >= m_stride);
    uint read_plane = (m_slot0 + wrap_slot(up ? slot + m_stride : slot + ring - m_stride, ring)) * ring_plane;
    bool wread = w_shells != 0u && (up ? pc.shell + w_shells < pc.dims.z : pc.shell >= w_shells);
    uint win_plane = (m_slot0 + wrap_slot(up ? slot + w_shells : slot + ring - w_shells, ring)) * ring_plane;
    // Optical depth to the top (or the transparent bottom), or its transmittance where the
    // direction has no window: this walk's and the shell m on's.
    const bool depth = WINDOWS;
    vec4 tau = pc.absorption * walk(own, m_first, m_count, end);
    vec4 ring_v;
    if (depth) {
        // Each stride adds at most DEPTH_CAP (src/bake/sweep.rs): the depths whose
        // difference the window takes then stay small enough for f32.
        ring_v = min(tau, vec4(DEPTH_CAP));
        if (read) {
            ring_v += RING_QUADS ? read_quads(read_plane, qx, y, m_ox, m_oy, m_f, true)
                                 : read_texels(read_plane, px, y, m_ox, m_oy, m_f, true);
        }
    } else {
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            ring_v[t] = tau[t] == 0.0 ? 1.0 : exp(-tau[t]);
        }
        if (read) {
            ring_v *= RING_QUADS ? read_quads(read_plane, qx, y, m_ox, m_oy, m_f, false)
                                 : read_texels(read_plane, px, y, m_ox, m_oy, m_f, false);
        }
    }
    if (!m_recurse) {
        // Nothing reads this direction's ring (a steep one's walk to the top; a window
        // needs a walk that reaches the shell m on, so it never comes without recurse).
    } else if (RING_QUADS) {
        uint at = (write_plane + y * rw + 4u * qx) >> 2;
        paths_out[at] = ring_v;
        if (qx == 0u) {
            paths_out[at + (w >> 2)] = ring_v; // the apron
        }
    } else {
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            if (live[t]) {
                uint at = write_plane + y * w + px[t];
                paths_out[at >> 2][at & 3u] = ring_v[t];
            }
        }
    }
    if (depth) {
        // The march stops the ray after J strides and the tail where the shell J m on
        // exists: the J strides' depth (to the top, less the same from J strides on) and
        // the tail past them.
        vec4 seen = ring_v;
        if (wread) {
            vec4 beyond = RING_QUADS ? read_quads(win_plane, qx, y, w_ox, w_oy, w_f, true)
                                     : read_texels(win_plane, px, y, w_ox, w_oy, w_f, true);
            seen = max(seen - beyond, vec4(0.0)) + pc.absorption * walk(own, m_first + m_count, w_tail, end);
        }
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            tr[t] = seen[t] == 0.0 ? 1.0 : exp(-seen[t]);
        }
    } else {
        [[unroll]] for (int t = 0; t < TEXELS; ++t) {
            tr[t] = ring_v[t];
        }
    }
}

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
    // again after its end (read_quads).
    uint rw = RING_QUADS ? w + 4u : w;
    uint ring_plane = rw * h;
    // The first piece offset past the exit face (walk).
    int shell_floats = int(trow * 2u * h);
    int end = pc.up != 0u ? int(pc.dims.z - pc.shell) * shell_floats : -int(pc.shell) * shell_floats;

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
    for (uint j = 0; j < pc.dir_count; j += 2u) {
        float t0[TEXELS], t1[TEXELS];
        transmittance(j, own, end, qx, y, px, live, rw, ring_plane, t0);
        bool two = j + 1u < pc.dir_count;
        if (two) {
            transmittance(j + 1u, own, end, qx, y, px, live, rw, ring_plane, t1);
        } else {
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                t1[t] = 0.0;
            }
        }
        uint row0 = pc.row_base + j * uint(k);
        uint row1 = two ? row0 + uint(k) : row0;
        [[unroll]] for (int i = 0; i < k; ++i) {
            uint a0 = row0 + uint(i), a1 = row1 + uint(i);
            float wy0 = ytab[a0 >> 2][a0 & 3u]; // w_d Y_i(d)
            float wy1 = ytab[a1 >> 2][a1 & 3u];
            [[unroll]] for (int t = 0; t < TEXELS; ++t) {
                acc[t][i] += t0[t] * wy0 + t1[t] * wy1;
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
                imageStore(transfer_out, ivec3(px[t], y, transfer_layer(pc.shell, uint(LAYERS), uint(j))), texel);
            }
        }
    }
}
