//! The CPU reference bakes: f64 throughout, multithreaded with rayon, and independent of the
//! thread count (each voxel is summed alone, in a fixed order). Every GPU path is tested
//! against them.

mod march;
mod sweep;

pub use march::bake_cpu_march;
pub use sweep::{bake_cpu_sweep, transmittance_all};

use super::desc::BakeDesc;
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::scene::BakeMethod;
use crate::transfer::Transfer;

/// Bakes the transfer of every voxel with `desc.method`. `progress` is called with the number
/// of voxels done so far (from worker threads, in no particular order of calls).
pub fn bake_cpu(
    vol: &DensityVolume,
    desc: &BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Transfer> {
    match desc.method {
        BakeMethod::Sweep => bake_cpu_sweep(vol, desc, progress),
        BakeMethod::March => bake_cpu_march(vol, desc, progress),
    }
}
