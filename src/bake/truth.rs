//! Ground truth: the light reaching every voxel integrated directly over a direction rule,
//! with the exact march and no SH. Every approximation is measured against it.

use glam::DVec3;
use rayon::prelude::*;

use super::transmittance::{transmittance, MarchDesc};
use crate::fur::DensityVolume;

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
