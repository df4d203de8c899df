//! The fast bake: a shell sweep (an approximation of eq. 4's march, and furprt's default).
//!
//! # Idea
//! The volume is a regular lattice, periodic in x and y, so for one direction `ω` every voxel
//! centre sees the *same* traversal pattern until its ray reaches the height of the next
//! shell's centre: the same list of (texel offset, length) pieces, half in its own shell and
//! half in the next one, ending at a horizontal offset `o = ω_xy/|ω_z| · spacing/texel`
//! texels. So with `Q_s(c)` the optical path from the centre `c` of a voxel of shell `s`,
//!
//! `Q_s(c) = Σ_pattern ℓ·ρ + Q_{s±1}(c + o)`,
//!
//! and a sweep over the shells (top down for `ω_z > 0`, bottom up toward a transparent skin)
//! gives every voxel's path from one pattern walk of about `1 + |o|·(|ω_x|+|ω_y|)/|ω_xy|`
//! texels plus one read of the shell before it. The paper's march costs a walk to the top per
//! voxel instead: its cost grows with the fur's height, the sweep's does not. The pattern is
//! built once per direction here ([`Pattern::new`]) and shared by the CPU twin below and by
//! `bake_sweep.comp`.
//!
//! # Approximations (measured by `furprt accuracy` and `tests/sweep.rs`)
//! * `Q_{s±1}(c + o)` is read with periodic **bilinear interpolation** of the neighbour shell's
//!   paths at its voxel centres: exact when `o` is a whole number of texels (straight up, or
//!   the 45° diagonals of a cubic lattice), a smoothing of sub-texel structure otherwise.
//! * **Ray length:** a ray whose step to the next shell's centre is longer than
//!   `max_ray_length` is walked to that length and stops, exactly as the march does. A ray
//!   whose steps are shorter is followed to the top (or the transparent bottom), where the march
//!   would stop it after `max_ray_length`: the sweep sees more fur there, never less. Such rays
//!   have crossed at least `max_ray_length` world units of fur when the march stops them
//!   (256 by default, `T` ≈ e⁻¹⁰⁰ at the default scene's density), so the difference is far
//!   below the f16 storage step; `tests/sweep.rs` measures it.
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

/// Pattern pieces (summed over directions) a bake may hold: 2²⁴ × 16 bytes on the GPU.
pub const MAX_PATTERN_PIECES: u64 = 1 << 24;

/// One piece of a pattern: the ray's length `len` (world units) inside the texel at
/// `(dx, dy)` relative to the start voxel, in its own shell or the next one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub dx: i64,
    pub dy: i64,
    pub len: f64,
}

/// The traversal every voxel centre shares for one direction (see the module note).
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    /// Sweep order: `true` for `ω_z ≥ 0` (shells top down), `false` toward a transparent skin.
    pub up: bool,
    /// The pieces in the voxel's own shell, then those in the next shell (up or down).
    pub pieces: Vec<Piece>,
    /// How many of `pieces` lie in the voxel's own shell.
    pub own: usize,
    /// Whether the walk reached the next shell's centre within `max_ray_length` (then the
    /// next shell's path is added; otherwise the ray stops where the walk does).
    pub recurse: bool,
    /// Horizontal offset `o` (texels) from a voxel centre to where its ray meets the next
    /// shell's centre height.
    pub offset: [f64; 2],
}

/// Upper bound on the pieces of one direction's pattern (the walk's voxel steps + 3), before
/// building it.
pub fn pieces_bound(texel: f64, spacing: f64, march: &MarchDesc, dir: DVec3) -> u64 {
    let end = walk_end(spacing, march, dir);
    let steps = end * (dir.x.abs() / texel + dir.y.abs() / texel + dir.z.abs() / spacing);
    steps.min(u32::MAX as f64) as u64 + 3
}

fn walk_end(spacing: f64, march: &MarchDesc, dir: DVec3) -> f64 {
    if dir.z == 0.0 {
        march.max_ray_length
    } else {
        (spacing / dir.z.abs()).min(march.max_ray_length)
    }
}

impl Pattern {
    /// The pattern of `dir` on a lattice of `texel × texel × spacing` voxels, or `None` when
    /// the ray is blocked (`ω_z < 0` toward an opaque skin). Same crossing rule and tie order
    /// as the march (`(n + ½)·size/|ω|`; z, then x, then y; zero-length pieces dropped).
    pub fn new(texel: f64, spacing: f64, march: &MarchDesc, dir: DVec3) -> Option<Pattern> {
        if march.skin == Skin::Opaque && dir.z < 0.0 {
            return None;
        }
        let d = [dir.x, dir.y, dir.z];
        let size = [texel, texel, spacing];
        let mut delta = [f64::INFINITY; 3];
        for a in 0..3 {
            if d[a] != 0.0 {
                delta[a] = size[a] / d[a].abs();
            }
        }
        let end = walk_end(spacing, march, dir);
        let next = |a: usize, n: u64| (n as f64 + 0.5) * delta[a];
        let mut crossings = [0u64; 3];
        let mut t_next = [next(0, 0), next(1, 0), next(2, 0)];
        let (mut x, mut y, mut in_next) = (0i64, 0i64, false);
        let mut pieces = vec![];
        let mut own = 0;
        let mut t = 0.0f64;
        loop {
            let [tx, ty, tz] = t_next;
            let t_exit = tx.min(ty).min(tz).min(end);
            if t_exit > t {
                pieces.push(Piece {
                    dx: x,
                    dy: y,
                    len: t_exit - t,
                });
                if !in_next {
                    own = pieces.len();
                }
            }
            t = t_exit;
            if t >= end {
                break;
            }
            if tz <= tx && tz <= ty {
                // The only z crossing before `end` (the next one is at 1.5·delta_z).
                crossings[2] += 1;
                t_next[2] = next(2, crossings[2]);
                in_next = true;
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
        let recurse = dir.z != 0.0 && spacing / dir.z.abs() <= march.max_ray_length;
        let (ox, oy) = if dir.z == 0.0 {
            (0.0, 0.0)
        } else {
            (
                dir.x / dir.z.abs() * spacing / texel,
                dir.y / dir.z.abs() * spacing / texel,
            )
        };
        Some(Pattern {
            up: dir.z >= 0.0,
            pieces,
            own,
            recurse,
            offset: [ox, oy],
        })
    }

    /// The shells in sweep order for a volume of `shells`.
    pub fn order(&self, shells: usize) -> impl Iterator<Item = usize> {
        let up = self.up;
        (0..shells).map(move |i| if up { shells - 1 - i } else { i })
    }

    /// The neighbour whose paths shell `s` adds (`None` at the exit face).
    pub fn neighbour(&self, s: usize, shells: usize) -> Option<usize> {
        if self.up {
            (s + 1 < shells).then_some(s + 1)
        } else {
            s.checked_sub(1)
        }
    }
}

/// Checks the patterns of a bake fit [`MAX_PATTERN_PIECES`], before building any.
pub fn check_patterns(vol: &DensityVolume, desc: &BakeDesc) -> Result<u64> {
    let total: u64 = desc
        .directions
        .iter()
        .map(|d| pieces_bound(vol.texel_size, vol.shell_spacing, &desc.march, *d))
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
    let a = q[y0 * w + x0] * (1.0 - fu) + q[y0 * w + x1] * fu;
    let b = q[y1 * w + x0] * (1.0 - fu) + q[y1 * w + x1] * fu;
    a * (1.0 - fv) + b * fv
}

/// `Σ ℓ·ρ` over `pieces` from texel `(x, y)` of `plane`.
fn walk(plane: &[f32], w: usize, h: usize, x: usize, y: usize, pieces: &[Piece]) -> f64 {
    pieces
        .iter()
        .map(|p| {
            let xx = (x as i64 + p.dx).rem_euclid(w as i64) as usize;
            let yy = (y as i64 + p.dy).rem_euclid(h as i64) as usize;
            plane[yy * w + xx] as f64 * p.len
        })
        .sum()
}

/// Transmittance of every voxel toward `dir` by the sweep. `out` gets `width · height ·
/// shells` values indexed like the volume.
pub fn transmittance_all(vol: &DensityVolume, march: &MarchDesc, dir: DVec3, out: &mut [f64]) {
    let Some(p) = Pattern::new(vol.texel_size, vol.shell_spacing, march, dir) else {
        out.iter_mut().for_each(|t| *t = 0.0);
        return;
    };
    let (w, h, n) = (vol.width, vol.height, vol.shells);
    let plane = w * h;
    let mut prev = vec![0.0f64; plane];
    let mut cur = vec![0.0f64; plane];
    for s in p.order(n) {
        let own = &vol.data[s * plane..(s + 1) * plane];
        let nb = p.neighbour(s, n);
        cur.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, q) in row.iter_mut().enumerate() {
                let mut path = walk(own, w, h, x, y, &p.pieces[..p.own]);
                if let Some(nb) = nb {
                    let next = &vol.data[nb * plane..(nb + 1) * plane];
                    path += walk(next, w, h, x, y, &p.pieces[p.own..]);
                    if p.recurse {
                        path += bilinear(&prev, w, h, x, y, p.offset);
                    }
                }
                *q = path;
            }
        });
        for (t, q) in out[s * plane..(s + 1) * plane].iter_mut().zip(&cur) {
            *t = if *q == 0.0 {
                1.0
            } else {
                (-march.absorption * q).exp()
            };
        }
        std::mem::swap(&mut prev, &mut cur);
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
        transmittance_all(vol, &desc.march, *d, &mut tr);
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
