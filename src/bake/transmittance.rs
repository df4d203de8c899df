//! Eq. 4: transmittance from a voxel centre toward a light at infinity,
//! `T = exp(−r · Σ ρ_v · ℓ_v)`, with `ℓ_v` the exact length (world units) of the ray inside
//! voxel `v`.
//!
//! # Traversal
//! Exact voxel traversal (Amanatides & Woo 1987) from the voxel centre: the ray visits voxels
//! in order and each contributes its density times the world length between its entry and
//! exit, not fixed steps. The crossing distances are computed as `(n + ½)·size/|ω|` for the
//! `n`-th crossing on an axis, not accumulated, so they carry no drift and are the same
//! numbers for a ray and for its mirror or quarter-turned image (see `sh::directions`).
//! When two crossings tie, the axes step one after the other through a zero-length segment,
//! which adds exactly 0.
//!
//! # Boundaries
//! * x and y are periodic (the tile repeats over the surface).
//! * A ray that leaves through the top (`z ≥ shells·spacing`) is unoccluded beyond it.
//! * Toward the skin: with [`Skin::Opaque`] every ray with `ω_z < 0` is blocked (`T = 0`),
//!   since in an infinite sheet it reaches the skin at a finite distance; with
//!   [`Skin::Transparent`] (the paper's) the ray leaves through the bottom unoccluded.
//! * Length bound: the march stops after `max_ray_length` world units and the ray sees no
//!   fur beyond that. This only matters for near-horizontal rays (`ω_z = 0` exactly would
//!   never leave the periodic volume); for the default scene (32 units tall, bound 256,
//!   i.e. four tile widths) it truncates rays within `asin(32/256) ≈ 7.2°` of the horizon.

use glam::DVec3;

use crate::fur::DensityVolume;
use crate::scene::Skin;

/// Parameters of the march.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchDesc {
    /// The paper's `r` (per world unit).
    pub absorption: f64,
    pub skin: Skin,
    /// World length after which a ray stops.
    pub max_ray_length: f64,
}

/// What happened to a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayEnd {
    /// Left through the top, or the bottom with a transparent skin.
    Escaped,
    /// Reached the opaque skin.
    Blocked,
    /// Stopped at `max_ray_length`.
    Truncated,
}

/// `Σ ρ_v ℓ_v` from the centre of voxel `(x, y, s)` along unit direction `dir`, and how the
/// ray ended. With an opaque skin and `dir.z < 0` the sum is not marched (the ray is blocked).
pub fn optical_path(
    vol: &DensityVolume,
    desc: &MarchDesc,
    voxel: [usize; 3],
    dir: DVec3,
) -> (f64, RayEnd) {
    if desc.skin == Skin::Opaque && dir.z < 0.0 {
        return (0.0, RayEnd::Blocked);
    }
    let (w, h, n_shells) = (vol.width as i64, vol.height as i64, vol.shells as i64);
    let size = [vol.texel_size, vol.texel_size, vol.shell_spacing];
    let d = [dir.x, dir.y, dir.z];
    let mut cell = [voxel[0] as i64, voxel[1] as i64, voxel[2] as i64];
    // Per axis: the step, the world length per voxel, and the crossings taken so far.
    let mut step = [0i64; 3];
    let mut delta = [f64::INFINITY; 3];
    for a in 0..3 {
        if d[a] != 0.0 {
            step[a] = if d[a] > 0.0 { 1 } else { -1 };
            delta[a] = size[a] / d[a].abs();
        }
    }
    let mut crossings = [0u64; 3];
    let next = |a: usize, n: u64| (n as f64 + 0.5) * delta[a];

    let limit = desc.max_ray_length;
    let mut t = 0.0f64;
    let mut sum = 0.0f64;
    loop {
        let tx = next(0, crossings[0]);
        let ty = next(1, crossings[1]);
        let tz = next(2, crossings[2]);
        let t_exit = tx.min(ty).min(tz).min(limit);
        let x = cell[0].rem_euclid(w) as usize;
        let y = cell[1].rem_euclid(h) as usize;
        let rho = vol.get(x, y, cell[2] as usize) as f64;
        sum += rho * (t_exit - t);
        t = t_exit;
        if t >= limit {
            return (sum, RayEnd::Truncated);
        }
        let axis = if tz <= tx && tz <= ty {
            2
        } else if tx <= ty {
            0
        } else {
            1
        };
        cell[axis] += step[axis];
        crossings[axis] += 1;
        if cell[2] >= n_shells {
            return (sum, RayEnd::Escaped);
        }
        if cell[2] < 0 {
            return match desc.skin {
                Skin::Opaque => (sum, RayEnd::Blocked),
                Skin::Transparent => (sum, RayEnd::Escaped),
            };
        }
    }
}

/// `T = exp(−r · Σ ρ ℓ)` (0 when blocked by the skin). Never NaN: `exp` of `−∞` or of a huge
/// negative number underflows to 0.
pub fn transmittance(vol: &DensityVolume, desc: &MarchDesc, voxel: [usize; 3], dir: DVec3) -> f64 {
    match optical_path(vol, desc, voxel, dir) {
        (_, RayEnd::Blocked) => 0.0,
        (sum, _) if sum == 0.0 => 1.0,
        (sum, _) => (-desc.absorption * sum).exp(),
    }
}
