//! `furprt accuracy`'s ground truth of the default scene's voxel light under each of its six
//! environments (`accuracy::ground_truth_lights`: 16384 directions, no SH, the exact march),
//! shared by the examples that compare bakes against it. It is marched once for all six and
//! kept in
//! `$TMPDIR/furprt-direction-sets-truth.bin` (f64, little-endian, environment-major) for later
//! runs; a file of the wrong size is recomputed.

use anyhow::Result;
use furprt::bake::BakeDesc;
use furprt::fur::DensityVolume;
use furprt::light::Environment;

/// The ground-truth light of every voxel of `vol` (the volume of `scene`) under each of `envs`.
pub fn ground_truths(
    scene: &furprt::Scene,
    vol: &DensityVolume,
    envs: &[(String, Environment)],
) -> Result<Vec<Vec<f64>>> {
    let cache = std::env::temp_dir().join("furprt-direction-sets-truth.bin");
    if let Ok(bytes) = std::fs::read(&cache) {
        if bytes.len() == 8 * envs.len() * vol.voxels() {
            let values: Vec<f64> = bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
                .collect();
            return Ok(values
                .chunks_exact(vol.voxels())
                .map(<[f64]>::to_vec)
                .collect());
        }
    }
    let march = BakeDesc::from_scene(scene)?.march;
    let t = furprt::accuracy::ground_truth_lights(vol, &march, envs);
    let bytes: Vec<u8> = t.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&cache, bytes)?;
    Ok(t)
}
