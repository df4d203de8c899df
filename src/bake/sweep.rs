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
//! whose walk stays within [`STRIDE_BUDGET`] texel steps (at most [`MAX_STRIDE`] shells), it
//! takes the one with the least smoothing `Σ_axes f(1 − f) · ⌈S/m⌉` (ties: the shorter walk).
//! Steep directions, whose walks are short, then step over many shells between reads (walking
//! to the top is the exact march), and near-horizontal ones read every shell.
//!
//! # Approximations (measured by `furprt accuracy` and `tests/sweep.rs`)
//! * The bilinear read above: exact when `m·o` is a whole number of texels (straight up, the
//!   45° diagonals of a cubic lattice, or within `m` shells of the exit face). Transmittance,
//!   not the optical path, is interpolated: a read then keeps the mean light of its
//!   neighbourhood, where interpolating paths darkens it (`exp` is convex).
//! * **Ray length:** a ray whose walk is longer than `max_ray_length` is walked to that
//!   length and stops, exactly as the march does. A ray whose walks are shorter is followed to
//!   the top (or the transparent bottom), where the march would stop it after
//!   `max_ray_length`: the sweep sees more fur there, never less. Such rays have crossed at
//!   least `max_ray_length` world units of fur when the march stops them (256 by default,
//!   `T` ≈ e⁻¹⁰⁰ at the default scene's density), so the difference is far below the f16
//!   storage step; `tests/sweep.rs` measures it.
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
/// Green's environment against the march): budget 1 (read every shell) 1.80 % relative RMSE,
/// 8: 0.52 %, 16: 0.27 %, 24: 0.21 %, for 14.5, 17.0, 22.7 and 28.5 density reads per voxel and
/// direction.
pub const DEFAULT_BUDGET: f64 = 8.0;

/// Most shells one walk spans.
pub const MAX_STRIDE: usize = 16;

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
    /// Shells the walk spans before it reads a finished shell (`1 ..= MAX_STRIDE`).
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
}

/// The stride of a direction with per-shell offset `o` (texels) in a volume of `shells`, for
/// a walk of at most `budget` texel steps (`bake.sweep_budget`).
pub fn stride(o: [f64; 2], shells: usize, budget: f64) -> usize {
    let per_shell = 1.0 + o[0].abs() + o[1].abs();
    let most = ((budget / per_shell).floor() as usize).clamp(1, MAX_STRIDE.min(shells.max(1)));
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
/// `texel × texel × spacing` voxels, `shells` tall, and the walk budget (`bake.sweep_budget`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub texel: f64,
    pub spacing: f64,
    pub shells: usize,
    pub budget: f64,
}

impl Lattice {
    /// The lattice of `vol`, walked `budget` texel steps at a time.
    pub fn of(vol: &DensityVolume, budget: f64) -> Lattice {
        Lattice {
            texel: vol.texel_size,
            spacing: vol.shell_spacing,
            shells: vol.shells,
            budget,
        }
    }

    /// The stride of `dir` on this lattice.
    fn stride_of(&self, dir: DVec3) -> usize {
        stride(
            shell_offset(self.texel, self.spacing, dir),
            self.shells,
            self.budget,
        )
    }
}

/// Upper bound on the pieces of one direction's pattern (the walk's voxel steps + 3), before
/// building it.
pub fn pieces_bound(lattice: &Lattice, march: &MarchDesc, dir: DVec3) -> u64 {
    let Lattice { texel, spacing, .. } = *lattice;
    let end = walk_end(spacing, lattice.stride_of(dir), march, dir);
    let steps = end * (dir.x.abs() / texel + dir.y.abs() / texel + dir.z.abs() / spacing);
    steps.min(u32::MAX as f64) as u64 + 3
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
        let next = |a: usize, n: u64| (n as f64 + 0.5) * delta[a];
        let mut crossings = [0u64; 3];
        let mut t_next = [next(0, 0), next(1, 0), next(2, 0)];
        let (mut x, mut y, mut ds) = (0i64, 0i64, 0usize);
        let mut pieces = vec![];
        let mut t = 0.0f64;
        loop {
            let [tx, ty, tz] = t_next;
            let t_exit = tx.min(ty).min(tz).min(end);
            if t_exit > t {
                pieces.push(Piece {
                    dx: x,
                    dy: y,
                    ds,
                    len: t_exit - t,
                });
            }
            t = t_exit;
            if t >= end {
                break;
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
        let recurse = dir.z != 0.0 && m as f64 * spacing / dir.z.abs() <= march.max_ray_length;
        Some(Pattern {
            up: dir.z >= 0.0,
            stride: m,
            pieces,
            recurse,
            offset: [m as f64 * o[0], m as f64 * o[1]],
        })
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

/// Checks the patterns of a bake fit [`MAX_PATTERN_PIECES`], before building any.
pub fn check_patterns(vol: &DensityVolume, desc: &BakeDesc) -> Result<u64> {
    let lattice = Lattice::of(vol, desc.sweep_budget);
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

/// Periodic bilinear read of a `w × h` plane of voxel-centre values at `(x, y) + o` (texels).
fn bilinear(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> f64 {
    let (u, v) = (x as f64 + o[0], y as f64 + o[1]);
    let (u0, v0) = (u.floor(), v.floor());
    let (fu, fv) = (u - u0, v - v0);
    let wrap = |i: f64, n: usize| (i as i64).rem_euclid(n as i64) as usize;
    let (x0, x1) = (wrap(u0, w), wrap(u0 + 1.0, w));
    let (y0, y1) = (wrap(v0, h), wrap(v0 + 1.0, h));
    // a + f·(b − a): exactly a where a = b (an unshadowed neighbourhood stays exactly 1).
    let lerp = |a: f64, b: f64, f: f64| a + f * (b - a);
    let a = lerp(q[y0 * w + x0], q[y0 * w + x1], fu);
    let b = lerp(q[y1 * w + x0], q[y1 * w + x1], fu);
    lerp(a, b, fv)
}

/// Transmittance of every voxel toward `dir` by the sweep with walks of at most `budget` texel
/// steps. `out` gets `width · height · shells` values indexed like the volume.
pub fn transmittance_all(
    vol: &DensityVolume,
    march: &MarchDesc,
    budget: f64,
    dir: DVec3,
    out: &mut [f64],
) {
    let (w, h, n) = (vol.width, vol.height, vol.shells);
    let Some(p) = Pattern::new(&Lattice::of(vol, budget), march, dir) else {
        out.iter_mut().for_each(|t| *t = 0.0);
        return;
    };
    let plane = w * h;
    for s in p.order(n) {
        // The shell read is done already (it lies `stride` shells back in sweep order).
        let read = p.step(s, p.stride, n).filter(|_| p.recurse);
        let (done, cur) = if p.up {
            let (lo, hi) = out.split_at_mut((s + 1) * plane);
            (
                read.map(|r| &hi[(r - s - 1) * plane..(r - s) * plane]),
                &mut lo[s * plane..],
            )
        } else {
            let (lo, hi) = out.split_at_mut(s * plane);
            (
                read.map(|r| &lo[r * plane..(r + 1) * plane]),
                &mut hi[..plane],
            )
        };
        cur.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, t) in row.iter_mut().enumerate() {
                let mut path = 0.0;
                for q in &p.pieces {
                    // Past the exit face the ray meets no fur.
                    let Some(z) = p.step(s, q.ds, n) else { break };
                    let xx = (x as i64 + q.dx).rem_euclid(w as i64) as usize;
                    let yy = (y as i64 + q.dy).rem_euclid(h as i64) as usize;
                    path += vol.data[z * plane + yy * w + xx] as f64 * q.len;
                }
                let own = if path == 0.0 {
                    1.0
                } else {
                    (-march.absorption * path).exp()
                };
                *t = match done {
                    Some(d) => own * bilinear(d, w, h, x, y, p.offset),
                    None => own,
                };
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
        transmittance_all(vol, &desc.march, desc.sweep_budget, *d, &mut tr);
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
