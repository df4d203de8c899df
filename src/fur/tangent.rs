//! Per-voxel hair tangents for the strand highlight (`render::specular`): every voxel stores
//! the coverage-weighted mean of the unit tangents ([`super::hairs::Hair::tangent`]) of the
//! hairs crossing its shell plane, in the tile's frame (`z` the skin normal). Tile data, like
//! the density and the tint; empty voxels get the normal `(0, 0, 1)`.
//!
//! The mean is kept unnormalised: its length (1 where the hairs agree, less where they cross)
//! is stored, and the shaders normalise it. The Kajiya–Kay lobe depends on `T` only up to sign,
//! and the generator's hairs all rise (`t_z > 0`), so the mean does not cancel.

use rayon::prelude::*;

use super::coverage;
use super::hairs;
use super::DensityVolume;
use crate::scene::Scene;

/// `(t_x, t_y, t_z)` per voxel, in the density volume's order.
#[derive(Clone, Debug, PartialEq)]
pub struct TangentVolume {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    pub data: Vec<[f32; 3]>,
}

/// The tangent of an empty voxel: the skin normal.
pub const EMPTY: [f32; 3] = [0.0, 0.0, 1.0];

impl TangentVolume {
    /// The same tangent in every voxel (synthetic volumes: straight hairs).
    pub fn filled(width: usize, height: usize, shells: usize, t: [f32; 3]) -> TangentVolume {
        TangentVolume {
            width,
            height,
            shells,
            data: vec![t; width * height * shells],
        }
    }

    /// The tangents of `scene`'s hairs over `vol` (built from the same scene).
    pub fn from_scene(scene: &Scene, vol: &DensityVolume) -> TangentVolume {
        let hairs = hairs::generate(scene);
        let (w, h) = (vol.width, vol.height);
        let (texel, spacing) = (scene.volume.texel_size, scene.volume.shell_spacing);
        let mode = scene.volume.coverage;
        let mut data = vec![EMPTY; w * h * vol.shells];
        data.par_chunks_mut(w * h)
            .enumerate()
            .for_each(|(s, shell)| {
                let z = (s as f64 + 0.5) * spacing;
                // Σ a and Σ a·t per texel.
                let mut sums = vec![[0.0f64; 4]; w * h];
                for hair in &hairs {
                    if let Some((cx, cy, r)) = hair.section(z, texel) {
                        let t = hair.tangent(z);
                        coverage::splat(mode, cx, cy, r, |ix, iy, a| {
                            let x = ix.rem_euclid(w as i64) as usize;
                            let y = iy.rem_euclid(h as i64) as usize;
                            let sum = &mut sums[y * w + x];
                            sum[0] += a;
                            for k in 0..3 {
                                sum[k + 1] += a * t[k];
                            }
                        });
                    }
                }
                for (out, [a, x, y, z]) in shell.iter_mut().zip(sums) {
                    if a > 0.0 {
                        *out = [(x / a) as f32, (y / a) as f32, (z / a) as f32];
                    }
                }
            });
        TangentVolume {
            width: w,
            height: h,
            shells: vol.shells,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fur::hairs::Hair;

    #[test]
    fn the_tangent_is_the_derivative_of_the_centre() {
        let hair = Hair {
            root: [3.0, 4.0],
            base_width: 1.0,
            length: 20.0,
            tip: 0.5,
            curl_dir: [0.6, 0.8],
            curvature: 0.05,
        };
        let texel = 0.5;
        for z in [0.0, 3.0, 11.0] {
            // A central difference of the centre, turned from texels into world units.
            let dz = 1e-4;
            let (a, b) = (
                hair.section(z + dz, texel).unwrap(),
                hair.section((z - dz).max(0.0), texel).unwrap(),
            );
            let step = z + dz - (z - dz).max(0.0);
            let d = [(a.0 - b.0) * texel, (a.1 - b.1) * texel, step];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let t = hair.tangent(z);
            for k in 0..3 {
                assert!((t[k] - d[k] / n).abs() < 1e-5, "z {z}: {t:?} vs {d:?}");
            }
        }
        assert_eq!(hair.tangent(0.0), [0.0, 0.0, 1.0], "straight at the root");
    }

    #[test]
    fn tangents_are_weighted_means_of_rising_unit_vectors() {
        let scene = crate::fur::small_test_scene();
        let vol = DensityVolume::from_scene(&scene);
        let t = TangentVolume::from_scene(&scene, &vol);
        assert_eq!(t, TangentVolume::from_scene(&scene, &vol), "seeded");
        assert_eq!(t.data.len(), vol.voxels());
        let mut bent = 0;
        for (t, d) in t.data.iter().zip(&vol.data) {
            let len = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            if *d == 0.0 {
                assert_eq!(*t, EMPTY, "an empty voxel holds the normal");
            } else {
                // A mean of unit vectors is no longer than 1, and rising hairs keep it up.
                assert!(len <= 1.0 + 1e-6 && t[2] > 0.0, "{t:?}");
                bent += (t[2] < 0.999) as usize;
            }
        }
        assert!(bent > 0, "curled hairs lean");
    }
}
