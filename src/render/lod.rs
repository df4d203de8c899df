//! Shell level of detail: at level `l` the renderers draw `ceil(S / 2^l)` shells instead of
//! the volume's `S`, each standing for a group of `k = 2^l` consecutive shells
//! ([docs/fins-lod-shading.md](../../docs/fins-lod-shading.md)).
//!
//! * A drawn shell sits at its group's middle height and takes its light from the group's
//!   middle shell (`start + len / 2`); at `k = 1` both are the shell itself, so level 0 is the
//!   full count exactly.
//! * Its alpha is the group's combined opacity, `1 − Π (1 − α_s)` over the group's shells,
//!   precomputed per texel: the thicker slice is as opaque as the path through the shells it
//!   replaces, so at normal incidence the total opacity of every level is the full count's
//!   (to the f16 storage). The combined layers follow the volume's `S` layers in the density
//!   array, level after level ([`layer_offset`]).
//! * [`LodRule`] picks the level from the fur's projected height in pixels.

use super::camera::Camera;
use crate::fur::DensityVolume;

/// The level `rule` picks for fur `fur_height` high at `camera`'s target, seen by `camera` in
/// an image `image_height` pixels high, for a volume of `shells`.
pub fn level_for(
    rule: &LodRule,
    fur_height: f32,
    camera: &Camera,
    image_height: u32,
    shells: u32,
) -> u32 {
    let distance = (camera.position - camera.target).length();
    rule.level(
        projected_pixels(fur_height, distance, camera.fov_deg, image_height),
        shells,
    )
}

/// The most levels a renderer builds: groups of up to 8 shells.
pub const MAX_LEVELS: u32 = 3;

/// Shells per group at `level`.
pub const fn group(level: u32) -> u32 {
    1 << level
}

/// Shells drawn at `level` for a volume of `shells`.
pub const fn shells_at(level: u32, shells: u32) -> u32 {
    shells.div_ceil(group(level))
}

/// The density array's first layer of `level`'s combined opacities (level ≥ 1; level 0 is the
/// volume's own layers, from 0).
pub fn layer_offset(level: u32, shells: u32) -> u32 {
    shells + (1..level).map(|l| shells_at(l, shells)).sum::<u32>()
}

/// Density-array layers for the volume and `levels` levels.
pub fn layers(levels: u32, shells: u32) -> u32 {
    layer_offset(levels + 1, shells)
}

/// The volume's shells `[start, end)` that drawn shell `j` of `level` stands for.
pub fn group_range(level: u32, j: u32, shells: u32) -> (u32, u32) {
    let start = j * group(level);
    (start, (start + group(level)).min(shells))
}

/// The combined opacity `1 − Π (1 − α_s)` of every drawn shell of `level` (≥ 1), per texel:
/// `shells_at(level)` layers of `width × height`, in the volume's texel order.
pub fn group_opacity(vol: &DensityVolume, level: u32) -> Vec<f32> {
    let s = vol.shells as u32;
    let plane = vol.width * vol.height;
    let mut out = Vec::with_capacity(shells_at(level, s) as usize * plane);
    for j in 0..shells_at(level, s) {
        let (start, end) = group_range(level, j, s);
        for t in 0..plane {
            let clear: f64 = (start..end)
                .map(|sh| 1.0 - vol.data[sh as usize * plane + t] as f64)
                .product();
            out.push((1.0 - clear) as f32);
        }
    }
    out
}

/// How a frame's level is chosen (`render.lod` in a scene).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LodRule {
    /// Always this level (0: every shell).
    Fixed(u32),
    /// The lowest level that still gives every `pixels_per_shell` pixels of the fur's
    /// projected height one shell, but no fewer than `min_shells` shells and no higher than
    /// `max_level`.
    Pixels {
        pixels_per_shell: f32,
        min_shells: u32,
        max_level: u32,
    },
}

/// The fur's height in pixels: `fur_height` world units at `distance` from a camera with
/// vertical field of view `fov_deg` over an image `image_height` pixels high (the pinhole
/// projection, at the image centre).
pub fn projected_pixels(fur_height: f32, distance: f32, fov_deg: f32, image_height: u32) -> f32 {
    let focal = 0.5 * image_height as f32 / (0.5 * fov_deg.to_radians()).tan();
    fur_height * focal / distance.max(1e-6)
}

impl LodRule {
    /// A scene's rule (`[render.lod]`).
    pub fn from_desc(d: &crate::scene::LodDesc) -> LodRule {
        match d.rule {
            crate::scene::LodKind::Fixed => LodRule::Fixed(d.level),
            crate::scene::LodKind::Pixels => LodRule::Pixels {
                pixels_per_shell: d.pixels_per_shell as f32,
                min_shells: d.min_shells,
                max_level: d.max_level,
            },
        }
    }

    /// The highest level the rule can pick: what a renderer for it builds.
    pub fn max_level(&self) -> u32 {
        match *self {
            LodRule::Fixed(l) => l.min(MAX_LEVELS),
            LodRule::Pixels { max_level, .. } => max_level.min(MAX_LEVELS),
        }
    }

    /// The level for fur `pixels` high on screen, of a volume of `shells`.
    pub fn level(&self, pixels: f32, shells: u32) -> u32 {
        match *self {
            LodRule::Fixed(l) => l.min(MAX_LEVELS),
            LodRule::Pixels {
                pixels_per_shell,
                min_shells,
                max_level,
            } => {
                let wanted = (pixels / pixels_per_shell.max(1e-6)).ceil().max(1.0);
                let mut level = 0;
                while level < max_level.min(MAX_LEVELS) {
                    let next = shells_at(level + 1, shells);
                    if (next as f32) < wanted || next < min_shells.max(1) {
                        break;
                    }
                    level += 1;
                }
                level
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_partition_the_shells_and_stack_in_the_array() {
        for s in [1u32, 5, 8, 31, 32] {
            let mut offset = s;
            for level in 1..=MAX_LEVELS {
                assert_eq!(layer_offset(level, s), offset);
                let n = shells_at(level, s);
                // The groups cover 0..s once, in order.
                let mut next = 0;
                for j in 0..n {
                    let (a, b) = group_range(level, j, s);
                    assert_eq!(a, next);
                    assert!(b > a && b - a <= group(level));
                    next = b;
                }
                assert_eq!(next, s, "{s} shells, level {level}");
                offset += n;
            }
            assert_eq!(layers(MAX_LEVELS, s), offset);
            assert_eq!(layers(0, s), s);
        }
    }

    /// The transmittance along every column, Π (1 − α), is the same at every level (the
    /// product regrouped, against the direct product over the volume's shells).
    #[test]
    fn every_level_keeps_each_columns_transmittance() {
        let mut vol = DensityVolume::filled(5, 3, 13, 1.0, 1.0, 0.0);
        for (i, v) in vol.data.iter_mut().enumerate() {
            *v = ((i as f32 * 0.618).fract() * 0.7).min(0.99);
        }
        let plane = 15;
        let exact: Vec<f64> = (0..plane)
            .map(|t| {
                (0..13)
                    .map(|s| 1.0 - vol.data[s * plane + t] as f64)
                    .product()
            })
            .collect();
        for level in 1..=MAX_LEVELS {
            let a = group_opacity(&vol, level);
            let n = shells_at(level, 13) as usize;
            assert_eq!(a.len(), n * plane);
            for (t, want) in exact.iter().enumerate() {
                let got: f64 = (0..n).map(|j| 1.0 - a[j * plane + t] as f64).product();
                assert!(
                    (got - want).abs() < 1e-6,
                    "level {level}, texel {t}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn the_pixel_rule_keeps_a_shell_per_step_and_a_floor() {
        let rule = LodRule::Pixels {
            pixels_per_shell: 2.0,
            min_shells: 4,
            max_level: 3,
        };
        // 32 shells: 64 px of fur or more keep all; 32 px → 16 shells; 10 px → 8 (5 wanted,
        // but 4 < 5); 1 px → 4 (the floor).
        assert_eq!(rule.level(64.0, 32), 0);
        assert_eq!(rule.level(200.0, 32), 0);
        assert_eq!(rule.level(32.0, 32), 1);
        assert_eq!(rule.level(10.0, 32), 2);
        assert_eq!(rule.level(1.0, 32), 3);
        assert_eq!(LodRule::Fixed(7).level(1.0, 32), MAX_LEVELS);
        // The projection: a 1-unit fur at distance 10 with a 90° field over 200 px is 10 px.
        assert!((projected_pixels(1.0, 10.0, 90.0, 200) - 10.0).abs() < 1e-4);
    }
}
