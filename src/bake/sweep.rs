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
//! directions keep transmittances. A ray whose first stride is already longer than
//! `max_ray_length` is walked to that length and stops, as the march does.
//!
//! Without the windows such a ray would see fur the march never reaches: up to 0.38 in `T`
//! on the default scene's near-horizontal directions (docs/sweep.md).
//!
//! # Lattice directions (`bake.snap_deg`)
//! A direction `(p·texel, q·texel, m·spacing)` with whole `p, q, m` crosses a whole number of
//! texels every `m` shells, so its stride `m` reads voxel centres and the sweep **is** the
//! march for it, to rounding (windows included). [`snap_directions`] moves each bake direction
//! by at most `snap_deg` onto such a direction, the cheapest walk within the budget, keeping
//! the set's quarter-turn symmetry and equal weights. That changes the quadrature, not the
//! transmittance: the march on the moved set differs from the march on the Fibonacci set by
//! the quadrature's own noise, which under Green's light is of the order of a whole percent
//! (docs/sweep.md has the table for six environments).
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
//! above the march's to below it (docs/sweep.md). 0 turns it off.
//!
//! Directions toward an opaque skin (`ω_z < 0`) are blocked (`T = 0`) and cost nothing.

use glam::DVec3;

use super::transmittance::MarchDesc;
use crate::fur::DensityVolume;
use crate::scene::Skin;
use crate::sh;

/// Pattern pieces (summed over directions) a bake may hold: 2²⁴ × 8 bytes on the GPU.
pub const MAX_PATTERN_PIECES: u64 = 1 << 24;

pub use crate::scene::{
    DEFAULT_SWEEP_BUDGET as DEFAULT_BUDGET, DEFAULT_SWEEP_STEEP as DEFAULT_STEEP,
};

/// The most optical depth one stride adds to a truncation window's ring
/// (`bake_sweep.comp` has the same `DEPTH_CAP`): `e^{−24}` ≈ 4·10⁻¹¹ is no transmittance
/// anywhere in the transfer, and capping each stride keeps the depths to the top, whose
/// difference the window takes, at most 24 per stride, so an f32 difference loses at most
/// that much's rounding, not that of a depth of 10⁶ through a dense layer (measured before
/// the cap: 3.6·10⁻² of max |t| between the GPU and the CPU at absorption 10⁶).
pub const DEPTH_CAP: f64 = 24.0;

/// Most shells one walk spans between reads (a steep direction's walk to the top reads none).
pub const MAX_STRIDE: usize = 16;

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

/// What the sweep does along a set of directions (`furprt bake --explain`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    /// Directions per stride (shells walked between reads), of those that read a shell.
    pub by_stride: std::collections::BTreeMap<usize, usize>,
    /// Directions that walk to the top and read no shell (steep, or a stride spanning the fur).
    pub to_top: usize,
    /// Directions with a pattern (those an opaque skin does not block).
    pub walked: usize,
    /// Directions along which the sweep is the exact march: it reads only voxel centres
    /// (whole-texel offsets, a window's too) or never reads a shell.
    pub exact: usize,
    /// Directions whose rays the march's length cut shortens inside the volume (a window).
    pub windows: usize,
    /// Density reads per voxel and direction, averaged over the walked directions.
    pub reads_per_voxel: f64,
}

impl Summary {
    /// Summarizes the patterns of `dirs` on `lattice` for a volume of `shells` shells.
    pub fn of(lattice: &Lattice, march: &MarchDesc, dirs: &[DVec3], shells: usize) -> Summary {
        let mut s = Summary::default();
        let mut reads = 0.0;
        let whole = |o: [f64; 2]| o.iter().all(|v| v.fract() == 0.0);
        for d in dirs {
            let Some(p) = Pattern::new(lattice, march, *d) else {
                continue;
            };
            if p.spans_fur(shells) {
                s.to_top += 1;
            } else {
                *s.by_stride.entry(p.stride).or_default() += 1;
            }
            reads += p.reads_per_voxel(shells);
            s.walked += 1;
            s.exact += usize::from(
                !p.recurse
                    || p.spans_fur(shells)
                    || (whole(p.offset) && p.window.as_ref().is_none_or(|w| whole(w.offset))),
            );
            s.windows += usize::from(p.window.is_some());
        }
        s.reads_per_voxel = reads / s.walked.max(1) as f64;
        s
    }
}
