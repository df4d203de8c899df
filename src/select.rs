//! Leave out what a scene does not need: pick the cheapest bake that meets a tolerance.
//!
//! With `bake.tolerance > 0`, furprt measures candidate settings on a *pilot*: an 8×8-texel
//! corner of the scene's volume with every shell, lit by the scene's environment. For each
//! direction count in {64, 256, 1024, 4096} it bakes the pilot once at 8 bands (lower band
//! counts are prefixes of the same coefficients), and compares the light `Σ e_i t_i` of every
//! band count against the pilot's ground truth (direct integration over 16384 directions). The
//! cheapest setting whose relative RMSE is within the tolerance wins; cost is taken as
//! `directions × (1 + bands²/16)`, the march plus the projection. Storage is f16 when the
//! tolerance leaves room for its 2⁻¹⁰ relative rounding (tolerance ≥ 0.005), else f32.
//! The predicted error is the pilot's; the full volume's can differ (the pilot loses the tile's
//! periodicity).
//!
//! # Compression
//! With `compress.method = "auto"` the 8-band pilot bakes are also compressed
//! ([`crate::compress`], `compress.clusters` clusters) with `M` = 3, 7, …, 23 weights (`M + 1`
//! values fill whole 4-channel layers), and measured the same way. A frame reads and multiplies
//! a voxel's texture layers, so where a compressed candidate meets the tolerance in fewer layers
//! than the plain choice, the one with the fewest layers (then the fewest directions) wins; the
//! bake then has 8 bands and `[compress]` becomes `cpca` with that `M`. Else the plain choice
//! stands and `[compress]` becomes `none`. A compressed candidate must meet the tolerance by
//! [`COMPRESSED_MARGIN`] on the pilot: its clusters and bases are fitted to the pilot's few
//! voxels, so the pilot flatters them (docs/compression.md, "In the tolerance choice").

use crate::bake::{self, BakeDesc, MarchDesc};
use crate::compress::{compress, CpcaDesc};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::light::Environment;
use crate::scene::{CompressMethod, Scene, Storage};
use crate::sh::{self, Basis};

/// What [`select`] chose.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub bands: u32,
    pub directions: u32,
    pub storage: Storage,
    /// The pilot's relative RMSE at the chosen setting.
    pub predicted_rel_rmse: f64,
    /// False when no candidate met the tolerance (the most accurate one is chosen then).
    pub meets_tolerance: bool,
    /// With `compress.method = "auto"`: `Some((clusters, weights))` when a compressed form
    /// won (module note, "Compression").
    pub compression: Option<(u32, u32)>,
}

/// A compressed candidate's pilot error must be at most this fraction of the tolerance. On the
/// default scene under Green's light the full volume's error was 1.37× the pilot's at 3
/// weights (2.47 % against 1.80 %), which chose a form that missed a 2 % tolerance.
pub const COMPRESSED_MARGIN: f64 = 0.7;

/// The weight counts a compressed candidate is measured at: `M + 1` fills whole layers.
const WEIGHTS: [usize; 6] = [3, 7, 11, 15, 19, 23];

const DIRECTIONS: [usize; 4] = [64, 256, 1024, 4096];
const MAX_BANDS: usize = 8;

fn pilot(vol: &DensityVolume) -> DensityVolume {
    let (w, h) = (vol.width.min(8), vol.height.min(8));
    let mut p = DensityVolume::filled(w, h, vol.shells, vol.texel_size, vol.shell_spacing, 0.0);
    for s in 0..vol.shells {
        for y in 0..h {
            for x in 0..w {
                let i = p.index(x, y, s);
                p.data[i] = vol.get(x, y, s);
            }
        }
    }
    p
}

/// Picks bands, directions and storage for `scene` under `env` at `tolerance`.
pub fn select(
    scene: &Scene,
    vol: &DensityVolume,
    env: &Environment,
    tolerance: f64,
) -> Result<Selection> {
    let pilot = pilot(vol);
    let march = MarchDesc {
        absorption: scene.bake.absorption,
        skin: scene.bake.skin,
        max_ray_length: scene.bake.max_ray_length,
    };
    let gt_dirs = sh::directions::fibonacci_quad_symmetric(16384).unwrap_or_default();
    let w = sh::directions::weight(gt_dirs.len());
    let rule: Vec<_> = gt_dirs.iter().map(|d| (*d, w)).collect();
    let truth = bake::light_ground_truth(&pilot, &march, &|d| env.radiance(d), &rule);
    let den: f64 = truth.iter().map(|t| t * t).sum::<f64>().max(1e-300);
    let basis = Basis::new(MAX_BANDS);
    let mut candidates = vec![]; // (cost, rel_rmse, bands, directions)
    let mut compressed = vec![]; // (layers, directions, rel_rmse, weights)
    let auto = scene.compress.method == CompressMethod::Auto;
    for n in DIRECTIONS {
        let desc = BakeDesc {
            bands: MAX_BANDS,
            directions: sh::directions::fibonacci_quad_symmetric(n).unwrap_or_default(),
            march,
            method: scene.bake.method,
            sweep_budget: scene.bake.sweep_budget,
            sweep_steep: scene.bake.sweep_steep,
        };
        let t = bake::bake_cpu(&pilot, &desc, &|_| {})?;
        let e = env.project(&basis, &desc.directions);
        let k_max = sh::num_coeffs(MAX_BANDS);
        for b in 1..=MAX_BANDS {
            let k = sh::num_coeffs(b);
            let num: f64 = t
                .data
                .chunks_exact(k_max)
                .zip(&truth)
                .map(|(tv, g)| (sh::dot(&e[..k], &tv[..k]) - g).powi(2))
                .sum();
            let cost = n as f64 * (1.0 + k as f64 / 16.0);
            candidates.push((cost, (num / den).sqrt(), b, n));
        }
        for m in WEIGHTS.into_iter().filter(|_| auto) {
            let desc = CpcaDesc {
                clusters: scene.compress.clusters as usize,
                weights: m,
                iterations: 20,
                refine: 0,
                seed: scene.seed,
            };
            let c = compress(&t, &desc)?;
            let num: f64 = c
                .light(&e)
                .iter()
                .zip(&truth)
                .map(|(l, g)| (l - g).powi(2))
                .sum();
            let layers = crate::transfer::layers_per_shell(m + 1);
            compressed.push((layers, n, (num / den).sqrt(), m));
        }
    }
    let storage = if tolerance >= 0.005 {
        Storage::F16
    } else {
        Storage::F32
    };
    let within = candidates
        .iter()
        .filter(|c| c.1 <= tolerance)
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let (chosen, meets) = match within {
        Some(c) => (*c, true),
        None => (
            *candidates
                .iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or(&(0.0, f64::NAN, MAX_BANDS, 4096)),
            false,
        ),
    };
    let plain_layers = crate::transfer::layers_per_shell(chosen.2 * chosen.2);
    let smaller = compressed
        .iter()
        .filter(|c| c.2 <= COMPRESSED_MARGIN * tolerance && (c.0 < plain_layers || !meets))
        .min_by_key(|c| (c.0, c.1));
    if let Some(&(_, n, err, m)) = smaller {
        return Ok(Selection {
            bands: MAX_BANDS as u32,
            directions: n as u32,
            storage,
            predicted_rel_rmse: err,
            meets_tolerance: true,
            compression: Some((scene.compress.clusters, m as u32)),
        });
    }
    Ok(Selection {
        bands: chosen.2 as u32,
        directions: chosen.3 as u32,
        storage,
        predicted_rel_rmse: chosen.1,
        meets_tolerance: meets,
        compression: None,
    })
}

/// Applies a tolerance-driven selection to `scene` (when `bake.tolerance > 0`), returning it;
/// `compress.method = "auto"` becomes `cpca` or `none`.
pub fn apply(
    scene: &mut Scene,
    vol: &DensityVolume,
    env: &Environment,
) -> Result<Option<Selection>> {
    if scene.bake.tolerance <= 0.0 {
        return Ok(None);
    }
    let s = select(scene, vol, env, scene.bake.tolerance)?;
    scene.bake.bands = s.bands;
    scene.bake.directions = s.directions;
    scene.bake.storage = s.storage;
    if scene.compress.method == CompressMethod::Auto {
        scene.compress.method = match s.compression {
            Some((_, weights)) => {
                scene.compress.weights = weights;
                CompressMethod::Cpca
            }
            None => CompressMethod::None,
        };
    }
    Ok(Some(s))
}
