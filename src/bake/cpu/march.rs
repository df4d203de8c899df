//! The CPU bake by the exact march: every voxel marches toward every direction on its own
//! (eq. 4), f64 throughout, shells in parallel.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use crate::bake::check::check_bake;
use crate::bake::desc::BakeDesc;
use crate::bake::transmittance::transmittance;
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::sh::{self, Basis};
use crate::transfer::Transfer;

/// Bakes the transfer of every voxel by the exact march, each voxel on its own. `progress` is
/// called with the number of voxels done so far (from worker threads, in no particular order).
pub fn bake_cpu_march(
    vol: &DensityVolume,
    desc: &BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Transfer> {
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
