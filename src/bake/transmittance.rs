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
/// `x` and `y` wrap (the tile is periodic); a shell index at or above the top is above the
/// fur and sees nothing. Voxels missing from a short `vol.data` count as empty.
pub fn optical_path(
    vol: &DensityVolume,
    desc: &MarchDesc,
    voxel: [usize; 3],
    dir: DVec3,
) -> (f64, RayEnd) {
    if desc.skin == Skin::Opaque && dir.z < 0.0 {
        return (0.0, RayEnd::Blocked);
    }
    let (w, h, n_shells) = (vol.width, vol.height, vol.shells);
    let size = [vol.texel_size, vol.texel_size, vol.shell_spacing];
    let d = [dir.x, dir.y, dir.z];
    // Per axis: the world length per voxel and the crossings taken so far. x and y are kept
    // wrapped into the tile as they step (no division in the loop); z is checked instead.
    let mut delta = [f64::INFINITY; 3];
    for a in 0..3 {
        if d[a] != 0.0 {
            delta[a] = size[a] / d[a].abs();
        }
    }
    if w == 0 || h == 0 || voxel[2] >= n_shells {
        // Nothing to cross: above the fur (or an empty volume) the ray is unoccluded.
        return (0.0, RayEnd::Escaped);
    }
    // The tile is periodic, so any x, y names a voxel.
    let (mut x, mut y, mut z) = (voxel[0] % w, voxel[1] % h, voxel[2]);
    let mut crossings = [0u64; 3];
    let next = |a: usize, n: u64| (n as f64 + 0.5) * delta[a];
    let mut t_next = [next(0, 0), next(1, 0), next(2, 0)];

    let limit = desc.max_ray_length;
    let plane = w * h;
    let mut t = 0.0f64;
    let mut sum = 0.0f64;
    loop {
        let [tx, ty, tz] = t_next;
        let t_exit = tx.min(ty).min(tz).min(limit);
        let rho = vol.data.get(z * plane + y * w + x).copied().unwrap_or(0.0) as f64;
        sum += rho * (t_exit - t);
        t = t_exit;
        if t >= limit {
            return (sum, RayEnd::Truncated);
        }
        if tz <= tx && tz <= ty {
            crossings[2] += 1;
            t_next[2] = next(2, crossings[2]);
            if d[2] > 0.0 {
                z += 1;
                if z >= n_shells {
                    return (sum, RayEnd::Escaped);
                }
            } else {
                if z == 0 {
                    return match desc.skin {
                        Skin::Opaque => (sum, RayEnd::Blocked),
                        Skin::Transparent => (sum, RayEnd::Escaped),
                    };
                }
                z -= 1;
            }
        } else if tx <= ty {
            crossings[0] += 1;
            t_next[0] = next(0, crossings[0]);
            x = if d[0] > 0.0 {
                if x + 1 == w {
                    0
                } else {
                    x + 1
                }
            } else if x == 0 {
                w - 1
            } else {
                x - 1
            };
        } else {
            crossings[1] += 1;
            t_next[1] = next(1, crossings[1]);
            y = if d[1] > 0.0 {
                if y + 1 == h {
                    0
                } else {
                    y + 1
                }
            } else if y == 0 {
                h - 1
            } else {
                y - 1
            };
        }
    }
}

/// `T = exp(−r · Σ ρ ℓ)` (0 when blocked by the skin). Never NaN: `exp` of `−∞` or of a huge
/// negative number underflows to 0.
pub fn transmittance(vol: &DensityVolume, desc: &MarchDesc, voxel: [usize; 3], dir: DVec3) -> f64 {
    match optical_path(vol, desc, voxel, dir) {
        (_, RayEnd::Blocked) => 0.0,
        (0.0, _) => 1.0,
        (sum, _) => (-desc.absorption * sum).exp(),
    }
}
