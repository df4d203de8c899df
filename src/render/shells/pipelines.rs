//! The shell renderer's graphics pipelines of one filtering setting (`Pipelines`), and which
//! set draws a frame. A renderer with mips builds a second set, without PREFILTER and sampling
//! level 0 alone (through descriptor sets of one-level views), for the frames in which no
//! pixel covers more than a texel: there every sample reads level 0, where the prefiltered and
//! mip-mapped shells are the unfiltered ones, so the cheaper shader draws the same image
//! (docs/filtering.md, "A texel per pixel and below"). [`texels_per_pixel`] bounds that from
//! the frame's matrices.

use ash::vk;
use glam::{Mat4, Vec2, Vec4};

use super::{shaders, Mode, ShellRenderer, ShellRendererDesc};
use crate::error::Result;

/// The skin and shells are 6-vertex lists (two triangles a quad), the fins 4-vertex strips
/// (`shell_fin.vert`).
const LIST: vk::PrimitiveTopology = vk::PrimitiveTopology::TRIANGLE_LIST;
const STRIP: vk::PrimitiveTopology = vk::PrimitiveTopology::TRIANGLE_STRIP;

/// The renderer's pipeline sets: its own filter's, which frames are drawn with by default, and
/// with mips the unfiltered level-zero one.
pub(super) const FILTERED: usize = 0;
pub(super) const LEVEL_ZERO: usize = 1;

/// Below this bound on the texels a pixel covers the level-zero set draws. The sampler reads
/// level 0 alone up to 1; the margin covers the bound's grid and the driver's per-quad
/// derivatives.
pub const LEVEL_ZERO_BOUND: f32 = 0.75;

/// One filtering setting's pipelines per mode; null where not built (a mode not built, no
/// levels of detail, no fins).
#[derive(Default)]
pub(super) struct Pipelines {
    pub shells: [vk::Pipeline; 3],
    /// Texture mode's shells at a level of detail (LOD_ALPHA on: the alpha is the group's
    /// combined opacity from the density array; at level 0 the lit array's g serves, one fetch
    /// fewer); prefiltered, fragment mode's too (the light's scale from the light shell's
    /// pair).
    pub lod: [vk::Pipeline; 3],
    /// With [`ShellRendererDesc::fin_slices`]: the fins' pipeline per mode.
    pub fins: [vk::Pipeline; 3],
    /// With per-shell bands in fragment mode: a pipeline per layer count, for the shells
    /// drawn in runs of equal counts.
    pub runs: Vec<(u32, vk::Pipeline)>,
}

impl Pipelines {
    /// Every handle, leaving the set empty.
    pub fn take(&mut self) -> Vec<vk::Pipeline> {
        let p = std::mem::take(self);
        p.shells
            .into_iter()
            .chain(p.lod)
            .chain(p.fins)
            .chain(p.runs.into_iter().map(|(_, p)| p))
            .collect()
    }
}

impl ShellRenderer {
    /// Builds set `which` of the modes built, PREFILTER on or off. `layers` is fragment mode's
    /// LAYERS; `on`, `spec`, `compressed` and `per_shell` the other constants. A prefiltered
    /// renderer's level-zero texture-mode shells read its unfiltered lit array (`plain_lit`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn create_pipelines(
        &mut self,
        ctx: &crate::gpu::Context,
        desc: &ShellRendererDesc<'_>,
        which: usize,
        prefilter: bool,
        [layers, on, spec, compressed, per_shell]: [u32; 5],
    ) -> Result<()> {
        // LAYERS, TINT, SPECULAR, COMPRESSED, PER_SHELL (fragment mode and lit.comp), then
        // shell.frag's LOD_ALPHA (5), PREFILTER (6, every mode) and LEVEL_ZERO (7).
        let pre = prefilter as u32;
        // Without mips every sample reads level 0 anyway: `textureLod` skips the derivatives'
        // level selection (the fragment-mode frame 0.84x the gradient-sampled one on llvmpipe).
        let zero = (which == LEVEL_ZERO || !self.filter.mips()) as u32;
        let fragment = [layers, on, spec, compressed, per_shell, 0, pre, zero];
        let plain = [0, on, spec, 0, 0, 0, pre, zero];
        let per_mode = [fragment, plain, plain];
        for (i, (spv, fin_spv, name)) in [
            (
                shaders::SHELL_FRAGMENT,
                shaders::SHELL_FIN_FRAGMENT,
                "fragment mode",
            ),
            (
                shaders::SHELL_TEXTURE,
                shaders::SHELL_FIN_TEXTURE,
                "texture mode",
            ),
            (shaders::SHELL_FLOOR, shaders::SHELL_FIN_FLOOR, "floor"),
        ]
        .into_iter()
        .enumerate()
        {
            let texture = i == Mode::index(Mode::Texture);
            if !self.modes[i] {
                continue;
            }
            let set = if which == LEVEL_ZERO { ", level 0" } else { "" };
            let name_of = |what: &str| format!("furprt {what} ({name}{set})");
            let shaders = (LIST, [shaders::SHELL_VERT, spv]);
            let p =
                self.graphics_pipeline(ctx, desc, shaders, &per_mode[i], true, &name_of("shells"))?;
            self.pipelines[which].shells[i] = p;
            // LOD_ALPHA (constant 5; constants 3 and 4 are fragment mode's). Fragment mode
            // needs it only prefiltered, and per-shell runs serve every level.
            let fragment_lod = i == Mode::index(Mode::Fragment) && prefilter && per_shell == 0;
            if desc.lod_levels > 0 && (texture || fragment_lod) {
                let mut spec = per_mode[i];
                spec[5] = 1;
                let name = name_of("shells at a level of detail");
                let p = self.graphics_pipeline(ctx, desc, shaders, &spec, true, &name)?;
                self.pipelines[which].lod[i] = p;
            }
            if self.fin_slices.is_some() {
                let shaders = (STRIP, [shaders::SHELL_FIN_VERT, fin_spv]);
                let p = self.graphics_pipeline(
                    ctx,
                    desc,
                    shaders,
                    &per_mode[i],
                    true,
                    &name_of("fins"),
                )?;
                self.pipelines[which].fins[i] = p;
            }
        }
        if per_shell == 1 && self.modes[Mode::index(Mode::Fragment)] {
            let mut counts: Vec<u32> = self.shell_rows.iter().map(|r| r[1]).collect();
            counts.sort_unstable();
            counts.dedup();
            for l in counts {
                let name = format!("furprt shells (fragment mode, runs of {l} layers)");
                let spv = [shaders::SHELL_VERT, shaders::SHELL_FRAGMENT];
                let spec = [l, on, spec, 0, 1, 0, pre, zero];
                let p = self.graphics_pipeline(ctx, desc, (LIST, spv), &spec, true, &name)?;
                self.pipelines[which].runs.push((l, p));
            }
        }
        Ok(())
    }

    /// The set that draws `frame` in a viewport of `pixels`: the level-zero one where it was
    /// built for the frame's mode, no fin shows (a fin is crossed sideways, where the patch's
    /// bound says nothing) and [`texels_per_pixel`] is at most [`LEVEL_ZERO_BOUND`].
    pub(super) fn frame_set(&self, frame: &super::FrameDesc<'_>, pixels: Vec2) -> usize {
        let mode = Mode::index(frame.mode);
        if !self.filter.mips() || self.pipelines[LEVEL_ZERO].shells[mode] == vk::Pipeline::null() {
            return FILTERED;
        }
        if let Some(fade) = frame.fins {
            // A fin's opacity is 1 − |cos θ| / fade at its middle on the skin (`fin.glsl`), and
            // |cos θ| is least at the patch's farthest corner.
            let eye = glam::Vec3::from_slice(
                &super::super::specular::eye_in(frame.view * frame.model)[..3],
            );
            let h = frame.half_extent;
            let least = [(-h, -h), (h, -h), (-h, h), (h, h)]
                .into_iter()
                .map(|(x, y)| {
                    (eye - glam::Vec3::new(x, y, 0.0))
                        .normalize_or_zero()
                        .z
                        .abs()
                })
                .fold(f32::INFINITY, f32::min);
            if least < fade || least == 0.0 {
                return FILTERED;
            }
        }
        let mvp = self.clip * frame.proj * frame.view * frame.model;
        let texel =
            Vec2::from(self.tile_size) / Vec2::new(self.dims[0] as f32, self.dims[1] as f32);
        let height = self.dims[2] as f32 * self.shell_spacing;
        let bound = texels_per_pixel(mvp, pixels, frame.half_extent, texel, height);
        if bound <= LEVEL_ZERO_BOUND {
            LEVEL_ZERO
        } else {
            FILTERED
        }
    }
}

/// An estimate from above of the most texels one pixel covers anywhere on the patch
/// `[-half_extent, half_extent]²` between heights 0 and `height`, drawn with `mvp` (patch
/// space → Vulkan clip space) into a viewport of `pixels`, for texels of `texel` world units:
/// the largest singular value of the texel-to-pixel Jacobian's inverse (which bounds the
/// sampler's per-axis footprint), taken over a 9 × 9 grid on both planes. Infinite where a
/// grid point lies on or behind the eye's plane.
pub fn texels_per_pixel(
    mvp: Mat4,
    pixels: Vec2,
    half_extent: f32,
    texel: Vec2,
    height: f32,
) -> f32 {
    const N: usize = 9;
    let (cx, cy) = (mvp.col(0), mvp.col(1));
    let mut most = 0.0f32;
    for z in [0.0, height] {
        for j in 0..N {
            for i in 0..N {
                let g = |k: usize| (2.0 * k as f32 / (N - 1) as f32 - 1.0) * half_extent;
                let p = mvp * Vec4::new(g(i), g(j), z, 1.0);
                // On or behind the eye's plane, or not a number.
                let ahead = p.w > 1e-6 * (p.x.abs() + p.y.abs() + p.w.abs());
                if !ahead {
                    return f32::INFINITY;
                }
                // d(ndc)/d(world x, y) = (c·w − p·c_w) / w², then to pixels and to texels.
                let d = |c: Vec4| {
                    let n = (Vec2::new(c.x, c.y) * p.w - Vec2::new(p.x, p.y) * c.w) / (p.w * p.w);
                    n * pixels * 0.5
                };
                let (a, b) = (d(cx) * texel.x, d(cy) * texel.y);
                // The 2×2 Jacobian [a b] (pixels per texel): its smallest singular value.
                let (p2, q2, pq) = (a.dot(a), b.dot(b), a.dot(b));
                let mean = 0.5 * (p2 + q2);
                let root = (0.25 * (p2 - q2) * (p2 - q2) + pq * pq).sqrt();
                let smallest = (mean - root).max(0.0).sqrt();
                most = most.max(if smallest > 0.0 {
                    1.0 / smallest
                } else {
                    f32::INFINITY
                });
            }
        }
    }
    most
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the texel distance between neighbouring pixels' rays where they meet the
    /// plane z, over every pixel of a small viewport.
    fn brute(mvp: Mat4, w: u32, h: u32, half: f32, texel: f32, z: f32) -> f32 {
        let inv = mvp.inverse();
        let hit = |px: f32, py: f32| -> Option<Vec2> {
            let ndc = Vec2::new(2.0 * px / w as f32 - 1.0, 2.0 * py / h as f32 - 1.0);
            let a = inv * Vec4::new(ndc.x, ndc.y, 0.0, 1.0);
            let b = inv * Vec4::new(ndc.x, ndc.y, 1.0, 1.0);
            let (a, b) = (a.truncate() / a.w, b.truncate() / b.w);
            let t = (z - a.z) / (b.z - a.z);
            let p = a + (b - a) * t;
            (p.x.abs() <= half && p.y.abs() <= half).then(|| Vec2::new(p.x, p.y) / texel)
        };
        let mut most = 0.0f32;
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let (Some(c), Some(r), Some(u)) =
                    (hit(px, py), hit(px + 1.0, py), hit(px, py + 1.0))
                else {
                    continue;
                };
                most = most.max((r - c).length()).max((u - c).length());
            }
        }
        most
    }

    #[test]
    fn the_bound_holds_the_brute_force_footprint_from_above() {
        let proj = crate::render::camera::perspective_vulkan(40f32.to_radians(), 1.25, 1.0, 1000.0);
        for (eye, half, texel) in [
            (glam::Vec3::new(0.0, -120.0, 150.0), 96.0, 1.0),
            (glam::Vec3::new(0.0, -400.0, 60.0), 96.0, 1.0),
            (glam::Vec3::new(30.0, -20.0, 300.0), 50.0, 0.25),
        ] {
            let view = crate::render::camera::look_at(eye, glam::Vec3::ZERO, glam::Vec3::Z);
            let mvp = proj * view;
            let bound =
                texels_per_pixel(mvp, Vec2::new(160.0, 128.0), half, Vec2::splat(texel), 0.0);
            let truth = brute(mvp, 160, 128, half, texel, 0.0);
            assert!(bound.is_finite() && truth > 0.0, "{bound} {truth}");
            // From above, and not far above (the grid holds the extremes of a plane).
            assert!(
                bound >= truth * 0.98 && bound <= truth * 1.5,
                "{bound} against {truth}"
            );
        }
    }

    #[test]
    fn a_plane_through_the_eye_has_no_bound() {
        let proj = crate::render::camera::perspective_vulkan(40f32.to_radians(), 1.0, 1.0, 1000.0);
        let view = crate::render::camera::look_at(
            glam::Vec3::new(0.0, -50.0, 0.0),
            glam::Vec3::ZERO,
            glam::Vec3::Z,
        );
        let b = texels_per_pixel(proj * view, Vec2::splat(128.0), 96.0, Vec2::ONE, 0.0);
        assert!(b.is_infinite());
    }
}
