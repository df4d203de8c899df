//! The fast bake: a shell sweep (an approximation of eq. 4's march).
//!
//! # Idea
//! The volume is a regular lattice, periodic in x and y, so for one direction `ω` every voxel
//! centre sees the *same* traversal pattern until its ray reaches the height of the centre of
//! the shell `m` shells further on: the same list of (texel offset, shell step, length)
//! pieces, ending at a horizontal offset `m·o`, `o = ω_xy/|ω_z| · spacing/texel` texels. So
//! with `T_s(c)` the transmittance from the centre `c` of a voxel of shell `s`,
//!
//! `T_s(c) = exp(−r·Σ_pattern ℓ·ρ) · T_{s±m}(c + m·o)`,
//!
//! and a sweep over the shells (top down for `ω_z > 0`, bottom up toward a transparent skin)
//! gives every voxel's transmittance from one pattern walk of about
//! `m·(1 + |o_x| + |o_y|)` texels plus one read of a shell already done. The paper's march
//! costs a walk to the top per voxel instead: its cost grows with the fur's height. The pattern
//! is built once per direction here ([`Pattern::new`]) and shared by the CPU twin below and by
//! `bake_sweep.comp`.
//!
//! # The stride `m`
//! `T_{s±m}(c + m·o)` is read with periodic **bilinear interpolation** between voxel centres,
//! which smooths sub-texel structure (hair shadows) by a fraction `f(1 − f)` of a texel² per
//! axis and read, `f` the fractional part of the offset; the reads compound down the fur. The
//! stride trades walk length for fewer, better-placed reads: per direction, among the strides
//! whose walk stays within the budget (`bake.sweep_budget`) texel steps (at most [`MAX_STRIDE`] shells), it
//! takes the one with the least smoothing `Σ_axes f(1 − f) · ⌈S/m⌉` (ties: the shorter walk).
//! Steep directions, whose walks are short, then step over many shells between reads (walking
//! to the top is the exact march), and near-horizontal ones read every shell.
//!
//! # Approximations (measured by `furprt accuracy` and `tests/sweep.rs`)
//! * The bilinear read above: exact when `m·o` is a whole number of texels (straight up, the
//!   45° diagonals of a cubic lattice, or within `m` shells of the exit face). Transmittance,
//!   not the optical path, is interpolated: a read then keeps the mean light of its
//!   neighbourhood, where interpolating paths darkens it (`exp` is convex; interpolating
//!   depths instead measured 0.50 % against the ground truth under a constant light on the
//!   default scene, against 0.20 % for transmittance and 0.13 % for the march).
//!
//! # Ray length (exact)
//! The march stops a ray after `max_ray_length` (module `transmittance`), counted from each
//! voxel, which no product of per-stride factors can reproduce. So where it matters, the
//! sweep works in **optical depth** `τ` (absorption included) instead of transmittance:
//! with `ℓ` the length of one stride and `J = ⌊max_ray_length / ℓ⌋` whole strides,
//!
//! `τ_march(c) = τ_top(c) − τ_top(c + J·m·o) + τ_tail(c)`,
//!
//! `τ_top` the depth to the top (the recursion above, in sums), read `J·m` shells on, and
//! `τ_tail` the pieces from `J` strides on to `max_ray_length` ([`Window`]). A direction has a
//! window when `J·m` is less than the shell count (near-horizontal directions: `ω_z` below
//! about `shells·spacing / max_ray_length`); its ring then keeps `J·m + 1` shells of depths,
//! and a depth read interpolates transmittance like the read above (`read_depth`), relative
//! to the least corner so that deep voxels neither underflow nor lose the difference. Each
//! stride adds at most [`DEPTH_CAP`] to those depths, so their f32 difference on the GPU keeps
//! its precision through a dense layer (`e^{−24}` is no transmittance). Other
//! directions keep transmittances, as before. A ray whose first stride is already longer than
//! `max_ray_length` is walked to that length and stops, as the march does.
//!
//! (Before the windows, the sweep followed such rays to the top: it saw more fur than the
//! march, up to 0.38 in `T` on the default scene's near-horizontal directions, and most of
//! its excess light error on the default scene came from that, not from the reads.)
//!
//! # Lattice directions (`bake.snap_deg`)
//! A direction `(p·texel, q·texel, m·spacing)` with whole `p, q, m` crosses a whole number of
//! texels every `m` shells, so its stride `m` reads voxel centres and the sweep **is** the
//! march for it, to rounding (windows included). [`snap_directions`] moves each bake direction
//! by at most `snap_deg` onto such a direction, the cheapest walk within the budget, keeping
//! the set's quarter-turn symmetry and equal weights. That changes the quadrature, not the
//! transmittance: the march on the moved set differs from the march on the Fibonacci set by
//! the quadrature's own noise, which under Green's light is of the order of a whole percent
//! (README "The sweep" has the table for six environments).
//!
//! # Steep directions (`bake.sweep_steep`)
//! A direction whose ray moves less than `sweep_steep` texels sideways per shell
//! (`|o_x| + |o_y|`, default ½) walks from every voxel to the top (to the transparent bottom
//! going down), exactly the march's walk, and reads no shell. Those are the directions whose
//! reads err most, and one way: a read's four corner rays start at voxel centres, and in fur of
//! near-vertical hair columns the corner in the voxel's own column stays in it
//! `min(f, 1 − f)/(2|o|)` shells longer than the true ray does (`f` the landing fraction), so
//! the reads darken the dense voxels, the ones the image shows. Walking them exactly costs the
//! default scene 13.7 density reads per voxel and direction instead of 12.7 (each walk ends at
//! the exit face, in the shader too) and takes the sweep's image error under Green's light from
//! above the march's to below it (README "The sweep"). 0 turns it off.
//!
//! Directions toward an opaque skin (`ω_z < 0`) are blocked (`T = 0`) and cost nothing.

use glam::DVec3;
use rayon::prelude::*;

use super::cpu::{check_bake, BakeDesc, Transfer};
use super::transmittance::MarchDesc;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::scene::Skin;
use crate::sh::{self, Basis};

/// Pattern pieces (summed over directions) a bake may hold: 2²⁴ × 8 bytes on the GPU.
pub const MAX_PATTERN_PIECES: u64 = 1 << 24;

/// The default of `bake.sweep_budget`: the most texel steps the sweep walks per direction
/// before it reads a finished shell (it takes the stride with the least smoothing among those
/// within the budget; see the module note). Measured on the default scene (CPU, light under
/// Green's environment against the march, `cargo run --release --example sweep_vs_march`):
/// budget 1 (read every shell) 1.80 % relative RMSE, 8: 0.49 %, 16: 0.22 %, 24: 0.14 %, for
/// 10.5, 13.0, 18.7 and 24.7 density reads per voxel and direction (truncation tails included).
pub const DEFAULT_BUDGET: f64 = 8.0;

/// The most optical depth one stride adds to a truncation window's ring
/// (`bake_sweep.comp` has the same `DEPTH_CAP`): `e^{−24}` ≈ 4·10⁻¹¹ is no transmittance
/// anywhere in the transfer, and capping each stride keeps the depths to the top, whose
/// difference the window takes, at most 24 per stride, so an f32 difference loses at most
/// that much's rounding, not that of a depth of 10⁶ through a dense layer (measured before
/// the cap: 3.6·10⁻² of max |t| between the GPU and the CPU at absorption 10⁶).
pub const DEPTH_CAP: f64 = 24.0;

/// Most shells one walk spans between reads (a steep direction's walk to the top reads none).
pub const MAX_STRIDE: usize = 16;

/// The default of `bake.sweep_steep` (texels per shell): directions whose ray moves less than
/// this sideways per shell walk to the top exactly (module note, "Steep directions").
pub const DEFAULT_STEEP: f64 = 0.5;

/// How the sweep walks: `bake.sweep_budget` and `bake.sweep_steep`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walk {
    /// Texel steps a walk between reads may take ([`stride`]).
    pub budget: f64,
    /// Directions moving less than this many texels sideways per shell walk to the top.
    pub steep: f64,
}

impl Walk {
    /// A walk of `budget` texel steps, steep directions at [`DEFAULT_STEEP`].
    pub const fn budget(budget: f64) -> Walk {
        Walk {
            budget,
            steep: DEFAULT_STEEP,
        }
    }
}

impl Default for Walk {
    fn default() -> Walk {
        Walk::budget(DEFAULT_BUDGET)
    }
}

/// One piece of a pattern: the ray's length `len` (world units) inside the texel at
/// `(dx, dy)` relative to the start voxel, `ds` shells on in the sweep's direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub dx: i64,
    pub dy: i64,
    pub ds: usize,
    pub len: f64,
}

/// The traversal every voxel centre shares for one direction (see the module note).
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    /// Sweep order: `true` for `ω_z ≥ 0` (shells top down), `false` toward a transparent skin.
    pub up: bool,
    /// Shells the walk spans before it reads a finished shell (`1 ..= MAX_STRIDE`), or the
    /// shell count for a steep direction's walk to the top (`recurse` is then false).
    pub stride: usize,
    /// The pieces in walk order (`ds` never decreasing).
    pub pieces: Vec<Piece>,
    /// Whether the walk reached the centre of the shell `stride` on within `max_ray_length`
    /// (then that shell's transmittance multiplies; otherwise the ray stops where the walk
    /// does).
    pub recurse: bool,
    /// Horizontal offset `stride·o` (texels) from a voxel centre to where its ray meets the
    /// centre height of the shell it reads.
    pub offset: [f64; 2],
    /// Where the march stops rays inside the volume (module note, "Ray length"): `None` when
    /// no voxel's ray is cut short by `max_ray_length` before it leaves the volume.
    pub window: Option<Window>,
}

/// The last whole stride within `max_ray_length`: `J = ⌊max_ray_length / ℓ⌋` strides of
/// length `ℓ` reach the centre height of the shell `shells = J·stride` on, at `offset =
/// J·stride·o`, and `tail` holds the pieces from there to `max_ray_length` (relative to the
/// start voxel, like [`Pattern::pieces`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub shells: usize,
    pub offset: [f64; 2],
    pub tail: Vec<Piece>,
}

/// The stride of a direction with per-shell offset `o` (texels) in a volume of `shells`, for
/// a walk of at most `budget` texel steps (`bake.sweep_budget`).
pub fn stride(o: [f64; 2], shells: usize, budget: f64) -> usize {
    let per_shell = 1.0 + o[0].abs() + o[1].abs();
    // The 1e-9: a lattice direction's walk (`snap_directions`) fits the budget exactly, and
    // its per-shell cost, computed from the unit vector, may round just above m + p + q over m.
    let most =
        ((budget / per_shell + 1e-9).floor() as usize).clamp(1, MAX_STRIDE.min(shells.max(1)));
    let smoothing = |m: usize| {
        let g = |v: f64| {
            let f = v - v.floor();
            f * (1.0 - f)
        };
        (g(m as f64 * o[0]) + g(m as f64 * o[1])) * shells.div_ceil(m) as f64
    };
    let mut best = (f64::INFINITY, 1);
    for m in 1..=most {
        let e = smoothing(m);
        if e < best.0 - 1e-12 {
            best = (e, m);
        }
    }
    best.1
}

/// Per-shell offset `o` (texels) of `dir`.
fn shell_offset(texel: f64, spacing: f64, dir: DVec3) -> [f64; 2] {
    if dir.z == 0.0 {
        [0.0, 0.0]
    } else {
        [
            dir.x / dir.z.abs() * spacing / texel,
            dir.y / dir.z.abs() * spacing / texel,
        ]
    }
}

/// What a pattern depends on besides the march and the direction: the lattice of
/// `texel × texel × spacing` voxels, `shells` tall, and the walk budget (`bake.sweep_budget`)
/// and steep limit (`bake.sweep_steep`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub texel: f64,
    pub spacing: f64,
    pub shells: usize,
    pub budget: f64,
    pub steep: f64,
}

impl Lattice {
    /// The lattice of `vol`, walked as `walk` says.
    pub fn of(vol: &DensityVolume, walk: Walk) -> Lattice {
        Lattice {
            texel: vol.texel_size,
            spacing: vol.shell_spacing,
            shells: vol.shells,
            budget: walk.budget,
            steep: walk.steep,
        }
    }

    /// Whether `dir` is steep here: it walks to the exit face and reads no shell.
    pub fn is_steep(&self, dir: DVec3) -> bool {
        let o = shell_offset(self.texel, self.spacing, dir);
        dir.z != 0.0 && o[0].abs() + o[1].abs() < self.steep
    }

    /// The stride of `dir` on this lattice: the shell count for a steep direction.
    fn stride_of(&self, dir: DVec3) -> usize {
        if self.is_steep(dir) {
            return self.shells.max(1);
        }
        stride(
            shell_offset(self.texel, self.spacing, dir),
            self.shells,
            self.budget,
        )
    }
}

/// Upper bound on the pieces of one direction's pattern (the walk's voxel steps + 3, and as
/// many again for a window's tail, shorter than one stride), before building it.
pub fn pieces_bound(lattice: &Lattice, march: &MarchDesc, dir: DVec3) -> u64 {
    let Lattice { texel, spacing, .. } = *lattice;
    let m = lattice.stride_of(dir);
    let end = walk_end(spacing, m, march, dir);
    let steps = end * (dir.x.abs() / texel + dir.y.abs() / texel + dir.z.abs() / spacing);
    let one = steps.min(u32::MAX as f64) as u64 + 3;
    if window_at(lattice, march, dir, m, end).is_some() {
        2 * one
    } else {
        one
    }
}

/// Whether the walk of stride `m` reaches the centre height of the shell `m` on within
/// `max_ray_length` (then that shell is read).
fn recurses(spacing: f64, m: usize, march: &MarchDesc, dir: DVec3) -> bool {
    dir.z != 0.0 && m as f64 * spacing / dir.z.abs() <= march.max_ray_length
}

/// Where the march cuts rays short inside the volume ([`Window`]): the shells `J·m` of the
/// last whole stride within `max_ray_length` and the ray length `J·end` there, for a walk of
/// stride `m` and length `end` that recurses and whose `J·m` is less than the shell count.
fn window_at(
    lattice: &Lattice,
    march: &MarchDesc,
    dir: DVec3,
    m: usize,
    end: f64,
) -> Option<(usize, f64)> {
    if lattice.is_steep(dir) || !recurses(lattice.spacing, m, march, dir) {
        return None;
    }
    let j = (march.max_ray_length / end).floor();
    let shells = j * m as f64;
    (shells < lattice.shells as f64).then_some((shells as usize, j * end))
}

fn walk_end(spacing: f64, m: usize, march: &MarchDesc, dir: DVec3) -> f64 {
    if dir.z == 0.0 {
        march.max_ray_length
    } else {
        (m as f64 * spacing / dir.z.abs()).min(march.max_ray_length)
    }
}

impl Pattern {
    /// The pattern of `dir` on `lattice` (its stride from [`stride`]), or `None` when the ray
    /// is blocked (`ω_z < 0` toward an opaque skin). Same crossing rule and tie order as the
    /// march (`(n + ½)·size/|ω|`; z, then x, then y; zero-length pieces dropped).
    pub fn new(lattice: &Lattice, march: &MarchDesc, dir: DVec3) -> Option<Pattern> {
        if march.skin == Skin::Opaque && dir.z < 0.0 {
            return None;
        }
        let Lattice { texel, spacing, .. } = *lattice;
        let d = [dir.x, dir.y, dir.z];
        let size = [texel, texel, spacing];
        let mut delta = [f64::INFINITY; 3];
        for a in 0..3 {
            if d[a] != 0.0 {
                delta[a] = size[a] / d[a].abs();
            }
        }
        let o = shell_offset(texel, spacing, dir);
        let m = lattice.stride_of(dir);
        let end = walk_end(spacing, m, march, dir);
        // A steep direction's walk reaches the exit face (or `max_ray_length`) and reads none.
        let recurse = !lattice.is_steep(dir) && recurses(spacing, m, march, dir);
        // The march stops a ray inside the volume when J whole strides reach a shell that
        // exists and `max_ray_length` ends before the top: then the tail from J strides on to
        // `max_ray_length` is walked too (same crossings, so the same pieces as the march's).
        let cut = window_at(lattice, march, dir, m, end);
        let walk_to = cut.map_or(end, |_| march.max_ray_length);
        let tail_from = cut.map_or(f64::INFINITY, |(_, at)| at);
        let next = |a: usize, n: u64| (n as f64 + 0.5) * delta[a];
        let mut crossings = [0u64; 3];
        let mut t_next = [next(0, 0), next(1, 0), next(2, 0)];
        let (mut x, mut y, mut ds) = (0i64, 0i64, 0usize);
        let mut pieces = vec![];
        let mut tail = vec![];
        let mut t = 0.0f64;
        loop {
            let [tx, ty, tz] = t_next;
            // Stops at the stride's end, and (with a window) splits at J strides.
            let mut t_exit = tx.min(ty).min(tz).min(walk_to);
            if t < end {
                t_exit = t_exit.min(end);
            }
            if t < tail_from {
                t_exit = t_exit.min(tail_from);
            }
            if t_exit > t {
                let piece = Piece {
                    dx: x,
                    dy: y,
                    ds,
                    len: t_exit - t,
                };
                if t < end {
                    pieces.push(piece);
                } else if t >= tail_from {
                    tail.push(piece);
                }
            }
            t = t_exit;
            if t >= walk_to {
                break;
            }
            if t_exit < tx.min(ty).min(tz) {
                continue; // a split, not a crossing
            }
            if tz <= tx && tz <= ty {
                crossings[2] += 1;
                t_next[2] = next(2, crossings[2]);
                ds += 1;
            } else if tx <= ty {
                crossings[0] += 1;
                t_next[0] = next(0, crossings[0]);
                x += if d[0] > 0.0 { 1 } else { -1 };
            } else {
                crossings[1] += 1;
                t_next[1] = next(1, crossings[1]);
                y += if d[1] > 0.0 { 1 } else { -1 };
            }
        }
        // A lattice direction's offset is a whole number of texels, up to the rounding of its
        // unit vector: make it one, so its read takes one texel with weight exactly 1.
        let whole = |v: f64| {
            let r = v.round();
            if (v - r).abs() <= 1e-9 * r.abs().max(1.0) {
                r
            } else {
                v
            }
        };
        let window = cut.map(|(shells, _)| Window {
            shells,
            offset: [whole(shells as f64 * o[0]), whole(shells as f64 * o[1])],
            tail,
        });
        Some(Pattern {
            up: dir.z >= 0.0,
            stride: m,
            pieces,
            recurse,
            offset: [whole(m as f64 * o[0]), whole(m as f64 * o[1])],
            window,
        })
    }

    /// Whether the walk spans the whole fur of `shells` (a steep direction's, or a stride as
    /// tall as the volume): then it reads no shell.
    pub fn spans_fur(&self, shells: usize) -> bool {
        self.stride >= shells
    }

    /// Density reads per voxel, averaged over a volume of `shells`: each shell's walk up to the
    /// exit face (where the GPU walk ends too), and a window's tail where the shell `J·m` on
    /// exists.
    pub fn reads_per_voxel(&self, shells: usize) -> f64 {
        let mut reads = 0usize;
        for s in 0..shells {
            let inside = |q: &&Piece| self.step(s, q.ds, shells).is_some();
            reads += self.pieces.iter().filter(inside).count();
            if let Some(win) = &self.window {
                if self.step(s, win.shells, shells).is_some() {
                    reads += win.tail.iter().filter(inside).count();
                }
            }
        }
        reads as f64 / shells.max(1) as f64
    }

    /// The shells in sweep order for a volume of `shells`.
    pub fn order(&self, shells: usize) -> impl Iterator<Item = usize> {
        let up = self.up;
        (0..shells).map(move |i| if up { shells - 1 - i } else { i })
    }

    /// The shell `ds` steps on from `s` in sweep direction (`None` past the exit face).
    pub fn step(&self, s: usize, ds: usize, shells: usize) -> Option<usize> {
        if self.up {
            (s + ds < shells).then_some(s + ds)
        } else {
            s.checked_sub(ds)
        }
    }
}

/// The lattice direction set (module note, "Lattice directions"): each direction of `base`,
/// the first azimuth quadrant (`x > 0`, `y ≥ 0`) of a quarter-turn symmetric set, moves to the
/// lattice direction `(p·texel, q·texel, ±m·spacing)` (whole `p, q ≥ 0`, not both 0,
/// `1 ≤ m ≤ MAX_STRIDE` and at most the shell count, `z` keeping its sign) with the cheapest
/// walk `m + p + q` texel steps within the budget (or `m = 1`, which [`stride`] takes whatever
/// the budget), among those within `max_angle` radians of it and not taken by an earlier
/// direction (ties: the nearer). `(0, q, m)` lies on the quadrant's far edge, the quarter turn
/// of `(q, 0, m)`, so the two count as one. A direction with no such
/// neighbour stays as it is (the sweep reads it bilinearly). The result is the snapped quadrant
/// turned by 0°, 90°, 180° and 270° about z, in the order of
/// [`sh::directions::fibonacci_quad_symmetric`], so it keeps that set's exact quarter-turn
/// symmetry and its equal weights.
pub fn snap_directions(base: &[DVec3], lattice: &Lattice, max_angle: f64) -> Vec<DVec3> {
    let mut taken = std::collections::HashSet::new();
    let top = MAX_STRIDE.min(lattice.shells.max(1));
    let snapped: Vec<DVec3> = base
        .iter()
        .map(|&d| {
            if d.z == 0.0 || d.x <= 0.0 || d.y < 0.0 {
                return d;
            }
            let o = shell_offset(lattice.texel, lattice.spacing, d);
            let mut best: Option<(u64, f64, [u64; 3], DVec3)> = None;
            for m in 1..=top as u64 {
                let (mx, my) = (m as f64 * o[0], m as f64 * o[1]);
                for p in [mx.floor(), mx.ceil()] {
                    for q in [my.floor(), my.ceil()] {
                        if p < 0.0 || q < 0.0 || p + q == 0.0 {
                            continue;
                        }
                        let (p, q) = (p as u64, q as u64);
                        let cost = m + p + q;
                        if m > 1 && cost as f64 > lattice.budget {
                            continue;
                        }
                        let v = DVec3::new(
                            p as f64 * lattice.texel,
                            q as f64 * lattice.texel,
                            d.z.signum() * m as f64 * lattice.spacing,
                        )
                        .normalize();
                        let angle = v.dot(d).clamp(-1.0, 1.0).acos();
                        let g = gcd(gcd(p, q), m);
                        let key = if p == 0 {
                            [q / g, 0, m / g]
                        } else {
                            [p / g, q / g, m / g]
                        };
                        if angle > max_angle || taken.contains(&(key, d.z > 0.0)) {
                            continue;
                        }
                        if best.is_none_or(|(c, a, _, _)| (cost, angle) < (c, a)) {
                            best = Some((cost, angle, key, v));
                        }
                    }
                }
            }
            match best {
                Some((_, _, key, v)) => {
                    taken.insert((key, d.z > 0.0));
                    v
                }
                None => d,
            }
        })
        .collect();
    (0..4)
        .flat_map(|quarter| {
            snapped
                .iter()
                .map(move |d| sh::directions::rotate_quarter(*d, quarter))
        })
        .collect()
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Checks the patterns of a bake fit [`MAX_PATTERN_PIECES`], before building any.
pub fn check_patterns(vol: &DensityVolume, desc: &BakeDesc) -> Result<u64> {
    let lattice = Lattice::of(vol, desc.walk());
    let total: u64 = desc
        .directions
        .iter()
        .map(|d| pieces_bound(&lattice, &desc.march, *d))
        .fold(0u64, u64::saturating_add);
    if total > MAX_PATTERN_PIECES {
        return Err(Error::TooLarge {
            what: "the sweep's traversal patterns",
            field: "bake.max_ray_length / volume.texel_size × bake.directions".into(),
            needed: total,
            limit: MAX_PATTERN_PIECES,
            unit: "pieces",
        });
    }
    Ok(total)
}

/// The four voxel centres around `(x, y) + o` (texels) in a periodic `w × h` plane,
/// `(x0, y0), (x1, y0), (x0, y1), (x1, y1)`, and the fractional offsets `(fu, fv)`.
fn corners(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> ([f64; 4], f64, f64) {
    let (u, v) = (x as f64 + o[0], y as f64 + o[1]);
    let (u0, v0) = (u.floor(), v.floor());
    let wrap = |i: f64, n: usize| (i as i64).rem_euclid(n as i64) as usize;
    let (x0, x1) = (wrap(u0, w), wrap(u0 + 1.0, w));
    let (y0, y1) = (wrap(v0, h), wrap(v0 + 1.0, h));
    let c = [
        q[y0 * w + x0],
        q[y0 * w + x1],
        q[y1 * w + x0],
        q[y1 * w + x1],
    ];
    (c, u - u0, v - v0)
}

/// Periodic bilinear read of a `w × h` plane of voxel-centre values at `(x, y) + o` (texels).
fn bilinear(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> f64 {
    let (c, fu, fv) = corners(q, w, h, x, y, o);
    // a + f·(b − a): exactly a where a = b (an unshadowed neighbourhood stays exactly 1).
    let lerp = |a: f64, b: f64, f: f64| a + f * (b - a);
    lerp(lerp(c[0], c[1], fu), lerp(c[2], c[3], fu), fv)
}

/// Optical depth `τ` at `(x, y) + o` (texels) of a periodic `w × h` plane of voxel-centre
/// depths: the depth whose transmittance is the **bilinear interpolation of the
/// transmittances** `e^{−τ}` of the four centres around it (the same read as [`bilinear`] on
/// transmittances), computed relative to the least depth among the centres with weight, so
/// it neither underflows nor loses the small differences of deep voxels. A whole-texel `o`
/// reads one centre exactly.
fn read_depth(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> f64 {
    let (c, fu, fv) = corners(q, w, h, x, y, o);
    if fu == 0.0 && fv == 0.0 {
        return c[0];
    }
    let has = [true, fu > 0.0, fv > 0.0, fu > 0.0 && fv > 0.0];
    let least = c
        .iter()
        .zip(has)
        .filter(|(_, h)| *h)
        .fold(f64::INFINITY, |m, (v, _)| m.min(*v));
    // Only corners with weight are used: one without may lie far below `least`.
    let e = |i: usize| (least - c[i]).exp();
    // a + f·(b − a): exactly a where a = b (an unshadowed neighbourhood stays exactly 0).
    let row = |i: usize| {
        if fu > 0.0 {
            e(i) + fu * (e(i + 1) - e(i))
        } else {
            e(i)
        }
    };
    let mut t = row(0);
    if fv > 0.0 {
        t += fv * (row(2) - t);
    }
    least - t.ln()
}

/// Transmittance of every voxel toward `dir` by the sweep walking as `walk` says. `out` gets
/// `width · height · shells` values indexed like the volume.
pub fn transmittance_all(
    vol: &DensityVolume,
    march: &MarchDesc,
    walk: Walk,
    dir: DVec3,
    out: &mut [f64],
) {
    let (w, h, n) = (vol.width, vol.height, vol.shells);
    let Some(p) = Pattern::new(&Lattice::of(vol, walk), march, dir) else {
        out.iter_mut().for_each(|t| *t = 0.0);
        return;
    };
    let plane = w * h;
    // The ring the GPU keeps, here whole: per voxel centre the transmittance to the top (or
    // the transparent bottom), which is then `out` itself, or, for a direction with a
    // truncation window, the optical depth (absorption included), whose difference the window
    // takes, in a volume of its own.
    let depth = p.window.is_some();
    let mut depths = vec![0.0f64; if depth { vol.voxels() } else { 0 }];
    let path = |pieces: &[Piece], s: usize, x: usize, y: usize| {
        let mut path = 0.0;
        for q in pieces {
            // Past the exit face the ray meets no fur.
            let Some(z) = p.step(s, q.ds, n) else { break };
            let xx = (x as i64 + q.dx).rem_euclid(w as i64) as usize;
            let yy = (y as i64 + q.dy).rem_euclid(h as i64) as usize;
            path += vol.data[z * plane + yy * w + xx] as f64 * q.len;
        }
        path
    };
    let transmittance = |path: f64| {
        if path == 0.0 {
            1.0
        } else {
            (-march.absorption * path).exp()
        }
    };
    for s in p.order(n) {
        // The shells read are done already (they lie `stride` and the window's shells back
        // in sweep order).
        let read = p.step(s, p.stride, n).filter(|_| p.recurse);
        let window = p
            .window
            .as_ref()
            .and_then(|win| p.step(s, win.shells, n).map(|r| (win, r)));
        // Each shell's transmittances: into the ring itself, or beside the depths.
        let (ring, outs) = if depth {
            (&mut depths[..], Some(&mut out[s * plane..(s + 1) * plane]))
        } else {
            (&mut out[..], None)
        };
        let (done, cur) = if p.up {
            let (lo, hi) = ring.split_at_mut((s + 1) * plane);
            (hi as &[f64], &mut lo[s * plane..])
        } else {
            let (lo, hi) = ring.split_at_mut(s * plane);
            (lo as &[f64], &mut hi[..plane])
        };
        // `done` holds the shells past s in sweep order; `at(r)` is shell r's plane in it.
        let at = |r: usize| {
            let i = if p.up { r - s - 1 } else { r };
            &done[i * plane..(i + 1) * plane]
        };
        let out_rows: Vec<Option<&mut [f64]>> = match outs {
            Some(o) => o.chunks_mut(w).map(Some).collect(),
            None => (0..h).map(|_| None).collect(),
        };
        cur.par_chunks_mut(w)
            .zip(out_rows)
            .enumerate()
            .for_each(|(y, (row, mut trow))| {
                for (x, v) in row.iter_mut().enumerate() {
                    let own = path(&p.pieces, s, x, y);
                    if !depth {
                        *v = transmittance(own);
                        if let Some(r) = read {
                            *v *= bilinear(at(r), w, h, x, y, p.offset);
                        }
                        continue;
                    }
                    *v = (march.absorption * own).min(DEPTH_CAP);
                    if let Some(r) = read {
                        *v += read_depth(at(r), w, h, x, y, p.offset);
                    }
                    // Where the march stops the ray inside the volume: the depth of the J
                    // strides (to the top, less the same from J strides on) and the tail.
                    let mut seen = *v;
                    if let Some((win, r)) = window {
                        seen -= read_depth(at(r), w, h, x, y, win.offset);
                        seen = seen.max(0.0) + march.absorption * path(&win.tail, s, x, y);
                    }
                    if let Some(t) = trow.as_deref_mut() {
                        t[x] = if seen == 0.0 { 1.0 } else { (-seen).exp() };
                    }
                }
            });
    }
}

/// The CPU bake by sweep: same output layout as [`super::bake_cpu`]. Each voxel sums its
/// directions in order, so the bits do not depend on the thread count.
pub fn bake_cpu_sweep(
    vol: &DensityVolume,
    desc: &BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Transfer> {
    check_bake(vol, desc)?;
    check_patterns(vol, desc)?;
    let k = sh::num_coeffs(desc.bands);
    let voxels = vol.voxels();
    let basis = Basis::new(desc.bands);
    let w = sh::directions::weight(desc.directions.len());
    let mut data = vec![0.0f64; voxels * k];
    let mut tr = vec![0.0f64; voxels];
    let mut y = vec![0.0f64; k];
    let n = desc.directions.len().max(1) as u64;
    for (i, d) in desc.directions.iter().enumerate() {
        progress((i as u64 + 1) * voxels as u64 / n);
        if desc.march.skin == Skin::Opaque && d.z < 0.0 {
            continue; // blocked: T = 0 adds nothing
        }
        transmittance_all(vol, &desc.march, desc.walk(), *d, &mut tr);
        basis.eval(*d, &mut y);
        y.iter_mut().for_each(|v| *v *= w);
        data.par_chunks_mut(k * 256)
            .zip(tr.par_chunks(256))
            .for_each(|(acc, t)| {
                for (a, t) in acc.chunks_exact_mut(k).zip(t) {
                    if *t != 0.0 {
                        for (ai, yi) in a.iter_mut().zip(&y) {
                            *ai += t * yi;
                        }
                    }
                }
            });
    }
    Ok(Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands: desc.bands,
        data,
    })
}
