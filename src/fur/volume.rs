//! The density volume: `shells × height × width` f32 values in `[0, 1]`.
//!
//! # Layout and units
//! Index `(s, y, x)` is at `data[(s·height + y)·width + x]`. Shell 0 lies at the skin and `z`
//! points along the outward normal; voxel `(x, y, s)` spans `[x, x+1)·texel_size` ×
//! `[y, y+1)·texel_size` × `[s, s+1)·shell_spacing` in world units, and each shell samples
//! the hairs on the plane through its voxel centres, `z = (s + ½)·shell_spacing`.
//! The tile is periodic in x and y: coverage that falls off one side enters the other.
//!
//! # Combining hairs
//! A texel covered by pieces `a_1 … a_n` (each a fraction in `[0, 1]`) gets
//! `ρ = 1 − Π (1 − a_i)`: the probability that a point of the texel is inside at least one
//! piece if the pieces fall independently. It is exact for one hair, never exceeds 1, does
//! not depend on the order of hairs, and tends to `1 − exp(−Σ a_i)` for many thin hairs.
//! It under-counts pieces that are known to be disjoint (two hairs side by side in one
//! texel, which the sub-texel geometry would add exactly), a bias bounded by `a_1·a_2`.

use rayon::prelude::*;

use super::coverage;
use super::hairs::{self, Hair};
use crate::scene::{CoverageMode, Scene};

#[derive(Clone, Debug, PartialEq)]
pub struct DensityVolume {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    /// World size of a texel along x and y.
    pub texel_size: f64,
    /// World distance between shells along z.
    pub shell_spacing: f64,
    pub data: Vec<f32>,
}

impl DensityVolume {
    /// A volume filled with one value.
    pub fn filled(
        width: usize,
        height: usize,
        shells: usize,
        texel_size: f64,
        shell_spacing: f64,
        value: f32,
    ) -> Self {
        DensityVolume {
            width,
            height,
            shells,
            texel_size,
            shell_spacing,
            data: vec![value; width * height * shells],
        }
    }

    #[inline]
    pub fn index(&self, x: usize, y: usize, s: usize) -> usize {
        (s * self.height + y) * self.width + x
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize, s: usize) -> f32 {
        self.data[self.index(x, y, s)]
    }

    /// `width · height · shells`.
    pub fn voxels(&self) -> usize {
        self.width * self.height * self.shells
    }

    /// One shell as a `height × width` slice.
    pub fn shell(&self, s: usize) -> &[f32] {
        let n = self.width * self.height;
        &self.data[s * n..(s + 1) * n]
    }

    /// Builds the volume of a (validated) scene: hairs from [`hairs::generate`], coverage by
    /// the scene's mode, combined by the rule in the module note. Shells are independent and
    /// built in parallel; the result does not depend on the thread count. Shells above the
    /// tallest hair are dropped ([`DensityVolume::trim_empty_top`]): they are neither baked,
    /// stored nor drawn.
    pub fn from_scene(scene: &Scene) -> Self {
        let hairs = hairs::generate(scene);
        let mut v = Self::from_hairs(scene, &hairs);
        v.trim_empty_top();
        v
    }

    /// Drops the shells above the last one that holds any hair (keeping at least one), and
    /// returns how many were dropped. Exact for the bake: a ray that leaves the top of the
    /// trimmed volume would only have crossed empty voxels, which add nothing.
    pub fn trim_empty_top(&mut self) -> usize {
        let plane = self.width * self.height;
        let keep = (0..self.shells)
            .rev()
            .find(|&s| self.shell(s).iter().any(|v| *v != 0.0))
            .map_or(1, |s| s + 1);
        let dropped = self.shells - keep;
        self.shells = keep;
        self.data.truncate(keep * plane);
        dropped
    }

    /// Builds the volume from explicit hairs (roots in texels, lengths in world units).
    pub fn from_hairs(scene: &Scene, hairs: &[Hair]) -> Self {
        let v = &scene.volume;
        let (w, h, n_shells) = (v.width as usize, v.height as usize, v.shells as usize);
        let mut data = vec![0.0f32; w * h * n_shells];
        let mode = v.coverage;
        let (texel, spacing) = (v.texel_size, v.shell_spacing);
        data.par_chunks_mut(w * h)
            .enumerate()
            .for_each(|(s, shell)| {
                let z = (s as f64 + 0.5) * spacing;
                let mut clear = vec![1.0f64; w * h]; // Π (1 − a_i)
                for hair in hairs {
                    if let Some((cx, cy, r)) = hair.section(z, texel) {
                        splat_wrapped(mode, cx, cy, r, w, h, &mut clear);
                    }
                }
                for (d, c) in shell.iter_mut().zip(&clear) {
                    *d = (1.0 - c).clamp(0.0, 1.0) as f32;
                }
            });
        DensityVolume {
            width: w,
            height: h,
            shells: n_shells,
            texel_size: texel,
            shell_spacing: spacing,
            data,
        }
    }
}

/// Multiplies `(1 − a)` into `clear` for every piece of the disc, wrapped onto the tile.
fn splat_wrapped(
    mode: CoverageMode,
    cx: f64,
    cy: f64,
    r: f64,
    w: usize,
    h: usize,
    clear: &mut [f64],
) {
    coverage::splat(mode, cx, cy, r, |ix, iy, a| {
        let x = ix.rem_euclid(w as i64) as usize;
        let y = iy.rem_euclid(h as i64) as usize;
        clear[y * w + x] *= (1.0 - a).max(0.0);
    });
}
