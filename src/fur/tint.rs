//! Per-hair colour variation: every hair gets a seeded value factor and hue rotation, and every
//! voxel the coverage-weighted mean of the hairs that cover it. Tile data, like the density:
//! no map is needed, and the tile repeats with it.
//!
//! The shaders apply `(value, angle)` to the fur's albedo as `value · R(angle) albedo`, `R` the
//! rotation about the grey axis (1, 1, 1)/√3 ([`apply`], twin of `tint` in
//! `shaders/include/tint.glsl`): luminance-neutral for small angles, and exactly the albedo at
//! `(1, 0)`, which empty voxels and scenes without variation get.

use rayon::prelude::*;

use super::coverage;
use super::hairs;
use super::DensityVolume;
use crate::rng::Rng;
use crate::scene::Scene;

/// `(value, hue angle in radians)` per voxel, in the density volume's order.
#[derive(Clone, Debug, PartialEq)]
pub struct TintVolume {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    pub data: Vec<[f32; 2]>,
}

/// The hair streams' offset from the generator's (which uses `1 + layer`).
const TINT_STREAM: u64 = 1 << 32;

impl TintVolume {
    /// The tints of `scene`'s hairs over `vol` (built from the same scene), or `None` when the
    /// scene asks for no variation (`render.value_jitter` and `render.hue_jitter_deg` 0).
    pub fn from_scene(scene: &Scene, vol: &DensityVolume) -> Option<TintVolume> {
        let (vj, hj) = (
            scene.render.value_jitter,
            scene.render.hue_jitter_deg.to_radians(),
        );
        if vj == 0.0 && hj == 0.0 {
            return None;
        }
        let mut hairs = vec![];
        let mut tints = vec![];
        for (i, layer) in scene.layers.iter().enumerate() {
            let layer_hairs = hairs::generate_layer(scene, i, layer);
            let mut rng = Rng::new(scene.seed, TINT_STREAM + i as u64);
            for _ in &layer_hairs {
                let value = 1.0 + vj * (2.0 * rng.unit() - 1.0);
                let angle = hj * (2.0 * rng.unit() - 1.0);
                tints.push([value, angle]);
            }
            hairs.extend(layer_hairs);
        }
        let (w, h) = (vol.width, vol.height);
        let (texel, spacing) = (scene.volume.texel_size, scene.volume.shell_spacing);
        let mode = scene.volume.coverage;
        let mut data = vec![[1.0f32, 0.0]; w * h * vol.shells];
        data.par_chunks_mut(w * h)
            .enumerate()
            .for_each(|(s, shell)| {
                let z = (s as f64 + 0.5) * spacing;
                // Σ a, Σ a·value, Σ a·angle per texel.
                let mut sums = vec![[0.0f64; 3]; w * h];
                for (hair, t) in hairs.iter().zip(&tints) {
                    if let Some((cx, cy, r)) = hair.section(z, texel) {
                        coverage::splat(mode, cx, cy, r, |ix, iy, a| {
                            let x = ix.rem_euclid(w as i64) as usize;
                            let y = iy.rem_euclid(h as i64) as usize;
                            let sum = &mut sums[y * w + x];
                            sum[0] += a;
                            sum[1] += a * t[0];
                            sum[2] += a * t[1];
                        });
                    }
                }
                for (out, [a, v, g]) in shell.iter_mut().zip(sums) {
                    if a > 0.0 {
                        *out = [(v / a) as f32, (g / a) as f32];
                    }
                }
            });
        Some(TintVolume {
            width: w,
            height: h,
            shells: vol.shells,
            data,
        })
    }
}

/// `value · R(angle) albedo`, `R` the rotation by `angle` about the grey axis (Rodrigues).
pub fn apply([value, angle]: [f32; 2], albedo: [f32; 3]) -> [f32; 3] {
    let k = 1.0 / 3f32.sqrt();
    let [r, g, b] = albedo;
    let (s, c) = angle.sin_cos();
    let dot = k * (r + g + b);
    // k × v with k = (1, 1, 1)/√3.
    let cross = [k * (b - g), k * (r - b), k * (g - r)];
    let rot = |i: usize, v: f32| v * c + cross[i] * s + k * dot * (1.0 - c);
    [value * rot(0, r), value * rot(1, g), value * rot(2, b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tint_rotates_about_grey_keeps_its_sum_and_is_the_identity_at_rest() {
        let a = [0.85, 0.6, 0.36];
        assert_eq!(apply([1.0, 0.0], a), a);
        let t = apply([1.0, 0.4], a);
        let sum = |v: [f32; 3]| v.iter().sum::<f32>();
        assert!((sum(t) - sum(a)).abs() < 1e-5, "the grey component stays");
        // A third of a turn permutes the channels (r → g → b).
        let p = apply([1.0, std::f32::consts::TAU / 3.0], a);
        for (x, y) in p.iter().zip([a[2], a[0], a[1]]) {
            assert!((x - y).abs() < 1e-5, "{p:?}");
        }
        assert_eq!(apply([2.0, 0.0], a), a.map(|v| 2.0 * v));
    }

    #[test]
    fn tints_are_seeded_weighted_means_and_absent_without_variation() {
        let mut scene = crate::fur::small_test_scene();
        let vol = DensityVolume::from_scene(&scene);
        assert!(TintVolume::from_scene(&scene, &vol).is_none());
        scene.render.value_jitter = 0.3;
        scene.render.hue_jitter_deg = 20.0;
        let a = TintVolume::from_scene(&scene, &vol).unwrap();
        assert_eq!(a, TintVolume::from_scene(&scene, &vol).unwrap(), "seeded");
        assert_eq!(a.data.len(), vol.voxels());
        let max_angle = 20f32.to_radians();
        for (t, d) in a.data.iter().zip(&vol.data) {
            if *d == 0.0 {
                assert_eq!(*t, [1.0, 0.0], "an empty voxel is untinted");
            } else {
                // A weighted mean of the hairs' values stays within their range.
                assert!((0.7 - 1e-6..=1.3 + 1e-6).contains(&t[0]), "{t:?}");
                assert!(t[1].abs() <= max_angle + 1e-6, "{t:?}");
            }
        }
        assert!(
            a.data.iter().any(|t| (t[0] - 1.0).abs() > 0.05),
            "the values vary"
        );
    }
}
