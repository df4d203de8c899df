//! The checks every bake makes before it allocates, shared by both methods and devices.

use super::desc::BakeDesc;
use super::sweep::{pieces_bound, Lattice, MAX_PATTERN_PIECES};
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::sh;

/// Largest transfer the CPU bake will allocate (bytes of f64 coefficients).
pub const MAX_TRANSFER_BYTES: u64 = 8 << 30;

/// The checks every CPU bake makes before allocating: volume data, directions, memory.
pub fn check_bake(vol: &DensityVolume, desc: &BakeDesc) -> Result<()> {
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
