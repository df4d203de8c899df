//! The CPU reference bake: f64 throughout, multithreaded with rayon over shells, and
//! independent of the thread count (each voxel is computed alone, in a fixed order).

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::transmittance::{transmittance, MarchDesc};
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::scene::{BakeMethod, Scene};
use crate::sh::{self, Basis};

/// Largest transfer the CPU bake will allocate (bytes of f64 coefficients).
pub const MAX_TRANSFER_BYTES: u64 = 8 << 30;

/// Creation parameters of a bake.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeDesc {
    pub bands: usize,
    pub directions: Vec<DVec3>,
    pub march: MarchDesc,
    /// Exact march per voxel, or the shell sweep (`bake::sweep`).
    pub method: BakeMethod,
    /// The sweep's walk budget in texel steps (`bake.sweep_budget`; see `bake::sweep::stride`).
    pub sweep_budget: f64,
    /// Directions moving less than this many texels sideways per shell walk to the top
    /// (`bake.sweep_steep`; module `bake::sweep`, "Steep directions").
    pub sweep_steep: f64,
}

impl BakeDesc {
    /// The bake a (validated) scene asks for.
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        let n = scene.bake.directions as usize;
        let mut directions =
            sh::directions::fibonacci_quad_symmetric(n).ok_or_else(|| Error::Argument {
                field: "bake.directions",
                value: n.to_string(),
                allowed: "a positive multiple of 4".into(),
            })?;
        if scene.bake.snap_deg > 0.0 {
            let lattice = super::sweep::Lattice {
                texel: scene.volume.texel_size,
                spacing: scene.volume.shell_spacing,
                shells: scene.volume.shells as usize,
                budget: scene.bake.sweep_budget,
                steep: scene.bake.sweep_steep,
            };
            directions = super::sweep::snap_directions(
                &directions[..n / 4],
                &lattice,
                scene.bake.snap_deg.to_radians(),
            );
        }
        Ok(BakeDesc {
            bands: scene.bake.bands as usize,
            directions,
            march: MarchDesc {
                absorption: scene.bake.absorption,
                skin: scene.bake.skin,
                max_ray_length: scene.bake.max_ray_length,
            },
            method: scene.bake.method,
            sweep_budget: scene.bake.sweep_budget,
            sweep_steep: scene.bake.sweep_steep,
        })
    }

    /// How the sweep walks (`bake.sweep_budget`, `bake.sweep_steep`).
    pub fn walk(&self) -> super::sweep::Walk {
        super::sweep::Walk {
            budget: self.sweep_budget,
            steep: self.sweep_steep,
        }
    }
}

/// SH transfer coefficients, `K = bands²` per voxel, voxel-major:
/// `data[voxel · K + i]` with `voxel` indexed like [`DensityVolume::index`].
#[derive(Clone, Debug, PartialEq)]
pub struct Transfer {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    pub bands: usize,
    pub data: Vec<f64>,
}

impl Transfer {
    pub fn num_coeffs(&self) -> usize {
        self.bands * self.bands
    }

    /// The `K` coefficients of one voxel.
    pub fn voxel(&self, index: usize) -> &[f64] {
        let k = self.num_coeffs();
        &self.data[index * k..(index + 1) * k]
    }

    /// A 1-band transfer whose single coefficient per voxel of `vol` is `light` (so the
    /// environment `e = [1]` renders that light exactly).
    pub fn from_light(vol: &DensityVolume, light: Vec<f64>) -> Transfer {
        Transfer {
            width: vol.width,
            height: vol.height,
            shells: vol.shells,
            bands: 1,
            data: light,
        }
    }

    /// `Σ e_i t_i` for every voxel: the reconstructed light.
    pub fn light(&self, env_coeffs: &[f64]) -> Vec<f64> {
        let k = self.num_coeffs();
        self.data
            .chunks_exact(k)
            .map(|t| sh::dot(env_coeffs, t))
            .collect()
    }
}

/// The checks every CPU bake makes before allocating: volume data, directions, memory.
pub(crate) fn check_bake(vol: &DensityVolume, desc: &BakeDesc) -> Result<()> {
    let k = sh::num_coeffs(desc.bands);
    let bytes = vol.voxels() as u64 * k as u64 * 8;
    if bytes > MAX_TRANSFER_BYTES {
        return Err(Error::TooLarge {
            what: "the CPU transfer",
            field: "volume size × bake.bands²".into(),
            needed: bytes,
            limit: MAX_TRANSFER_BYTES,
            unit: "bytes",
        });
    }
    if vol.data.len() != vol.voxels() {
        return Err(Error::Argument {
            field: "volume data length",
            value: vol.data.len().to_string(),
            allowed: format!("width · height · shells = {}", vol.voxels()),
        });
    }
    if desc.directions.is_empty() {
        return Err(Error::Argument {
            field: "directions",
            value: "0".into(),
            allowed: "at least 1 direction".into(),
        });
    }
    Ok(())
}

/// Bakes the transfer of every voxel with `desc.method`. `progress` is called with the number
/// of voxels done so far (from worker threads, in no particular order of calls).
pub fn bake_cpu(
    vol: &DensityVolume,
    desc: &BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Transfer> {
    if desc.method == BakeMethod::Sweep {
        return super::sweep::bake_cpu_sweep(vol, desc, progress);
    }
    check_bake(vol, desc)?;
    let k = sh::num_coeffs(desc.bands);
    let basis = Basis::new(desc.bands);
    let w = sh::directions::weight(desc.directions.len());
    // Y table, one row of K per direction, pre-multiplied by the quadrature weight.
    let mut ytab = vec![0.0; desc.directions.len() * k];
    for (d, row) in desc.directions.iter().zip(ytab.chunks_exact_mut(k)) {
        basis.eval(*d, row);
        row.iter_mut().for_each(|v| *v *= w);
    }

    let plane = vol.width * vol.height;
    let mut data = vec![0.0f64; vol.voxels() * k];
    let done = AtomicU64::new(0);
    data.par_chunks_mut(plane * k)
        .enumerate()
        .for_each(|(s, shell)| {
            for (p, t) in shell.chunks_exact_mut(k).enumerate() {
                let voxel = [p % vol.width, p / vol.width, s];
                for (dir, y) in desc.directions.iter().zip(ytab.chunks_exact(k)) {
                    let tr = transmittance(vol, &desc.march, voxel, *dir);
                    if tr != 0.0 {
                        for (ti, yi) in t.iter_mut().zip(y) {
                            *ti += tr * yi;
                        }
                    }
                }
            }
            let n = done.fetch_add(plane as u64, Ordering::Relaxed) + plane as u64;
            progress(n);
        });
    Ok(Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands: desc.bands,
        data,
    })
}

/// Ground truth of the light reaching every voxel, `∫ env(ω) T(x, ω) dω`, integrated
/// directly (no SH) over `rule`: `(direction, weight)` pairs whose weights sum to 4π, e.g.
/// [`crate::sh::quadrature::sphere_product_rule`] or a dense direction set.
pub fn light_ground_truth(
    vol: &DensityVolume,
    march: &MarchDesc,
    env: &(dyn Fn(DVec3) -> f64 + Sync),
    rule: &[(DVec3, f64)],
) -> Vec<f64> {
    light_ground_truths(vol, march, &[env], rule)
        .pop()
        .unwrap_or_default()
}

/// [`light_ground_truth`] for several environments at once: each voxel's transmittance
/// toward each direction is marched once and weighted by every environment (the march is
/// the whole cost, so `n` environments cost about one). One light per environment, in order.
pub fn light_ground_truths<F: Fn(DVec3) -> f64 + Sync>(
    vol: &DensityVolume,
    march: &MarchDesc,
    envs: &[F],
    rule: &[(DVec3, f64)],
) -> Vec<Vec<f64>> {
    let n = envs.len();
    // Per direction: its weighted radiance under every environment.
    let radiance: Vec<Vec<f64>> = rule
        .iter()
        .map(|(d, w)| envs.iter().map(|env| env(*d) * w).collect())
        .collect();
    let plane = vol.width * vol.height;
    let per_voxel: Vec<Vec<f64>> = (0..vol.voxels())
        .into_par_iter()
        .map(|i| {
            let voxel = [i % vol.width, (i % plane) / vol.width, i / plane];
            let mut sum = vec![0.0; n];
            for ((d, _), l) in rule.iter().zip(&radiance) {
                if l.iter().all(|l| *l == 0.0) {
                    continue;
                }
                let t = transmittance(vol, march, voxel, *d);
                for (s, l) in sum.iter_mut().zip(l) {
                    *s += l * t;
                }
            }
            sum
        })
        .collect();
    (0..n)
        .map(|e| per_voxel.iter().map(|v| v[e]).collect())
        .collect()
}
