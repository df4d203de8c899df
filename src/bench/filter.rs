//! The patch's frame under each filter (docs/filtering.md): `none`, `mip` and `prefiltered`
//! renderers of the same volume, the filters and modes alternating frame by frame, at the
//! scene's camera and at a far one, where a pixel covers several texels; and the lit array's
//! mip rebuild alone, from its own timestamps.

use super::{alternate, destroy_all};
use crate::accuracy::median;
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::{Mode, Offscreen, OffscreenOptions, SceneView, Surface};
use crate::scene::{Filter, Storage};
use crate::transfer::Transfer;

/// How far the far view's camera is from its target, in multiples of the scene's distance.
pub const FAR: f64 = 8.0;

/// `camera` [`FAR`] times as far from its target.
fn far_camera(mut camera: crate::render::camera::Camera) -> crate::render::camera::Camera {
    camera.position = camera.target + (camera.position - camera.target) * FAR as f32;
    camera
}

/// Every (filter, mode) case of [`Filter::ALL`] × [`Mode::ALL`] alternating frame by frame
/// (`super::alternate`): `frame(filter index, mode)` renders one, giving its GPU ms and a
/// figure read after it. The median ms per filter and mode, and per filter the median of
/// the figures of its texture-mode frames (warm-up frames included).
fn filters_by_modes(
    frames: u32,
    mut frame: impl FnMut(usize, Mode) -> Result<(f64, f64)>,
) -> Result<([[f64; 3]; 3], [f64; 3])> {
    let mut texture = vec![vec![]; 3];
    // Case 3f + m: filter f, mode m.
    let t = alternate(frames, 9, |c| {
        let (f, mode) = (c / 3, Mode::ALL[c % 3]);
        let (ms, figure) = frame(f, mode)?;
        if mode == Mode::Texture {
            texture[f].push(figure);
        }
        Ok(ms)
    })?;
    Ok((
        [0, 1, 2].map(|f| [t[3 * f], t[3 * f + 1], t[3 * f + 2]]),
        [0, 1, 2].map(|f| median(std::mem::take(&mut texture[f]))),
    ))
}

/// One view's frames under each filter.
#[derive(Clone, Debug)]
pub struct FilterView {
    /// `scene` (the scene's camera) or `far` ([`FAR`] times as far).
    pub name: &'static str,
    /// Median GPU ms, per filter ([`Filter::ALL`]: none, mip, prefiltered) and mode
    /// ([`Mode::ALL`]: fragment, texture, floor).
    pub ms: [[f64; 3]; 3],
    /// Median GPU ms of the lit array's mip rebuild in the texture-mode frames, per filter
    /// (0 for `none`: one level).
    pub lit_mip_ms: [f64; 3],
}

/// The frames of [`FilterView`] at the scene's camera and the far one, `frames` timed rounds
/// each (after the warm-up).
#[allow(clippy::too_many_arguments)]
pub fn filter_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &SceneView,
    options: OffscreenOptions<'_>,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<Vec<FilterView>> {
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for filter in Filter::ALL {
            let o = OffscreenOptions { filter, ..options };
            let (t, s) = (transfer, storage);
            offs.push(Offscreen::new_surface(
                ctx,
                vol,
                t,
                s,
                size,
                &Mode::ALL,
                Surface::Patch,
                o,
            )?);
        }
        Ok(())
    })();
    let mut far = view.clone();
    far.camera = far_camera(far.camera);
    let timed = built.and_then(|()| {
        let mut out = vec![];
        for (name, v) in [("scene", view), ("far", &far)] {
            let (ms, lit_mip_ms) = filters_by_modes(frames, |f, mode| {
                let frame = v.frame(env, mode, size[0], size[1]);
                let ms = offs[f].render(ctx, &frame, false)?.0;
                Ok((ms, offs[f].last_mip_ms()))
            })?;
            out.push(FilterView {
                name,
                ms,
                lit_mip_ms,
            });
        }
        Ok(out)
    });
    let destroyed = destroy_all(ctx, offs);
    let out = timed?;
    destroyed?;
    Ok(out)
}

/// A mesh's frames under each filter at one view.
#[derive(Clone, Debug)]
pub struct MeshFilterView {
    /// `scene` (the scene's camera) or `far` ([`FAR`] times as far).
    pub name: &'static str,
    /// Median GPU ms, per filter ([`Filter::ALL`]) and mode ([`Mode::ALL`]).
    pub ms: [[f64; 3]; 3],
    /// Median GPU ms of a texture-mode frame's work before its rendering (the rotation, the
    /// lit atlas's relight and, with mips, its rebuild), per filter.
    pub prepare_ms: [f64; 3],
    /// The lit atlas's mip levels, per filter.
    pub atlas_levels: [u32; 3],
    /// The prefiltered renderer's level-zero bound at this view (`MeshFootprint`), and
    /// whether it drew its level-zero shells.
    pub texels_per_pixel: f32,
    pub level_zero: bool,
}

/// [`filter_frames`] of `view`'s mesh (fins off, its levels of detail built): `none`, `mip`
/// and `prefiltered` renderers, the filters and modes alternating frame by frame, at the
/// scene's camera and [`FAR`] times as far.
pub fn mesh_filter_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::MeshView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<Vec<MeshFilterView>> {
    let surface = crate::render::MeshSurface {
        dynamics: None,
        mesh: &view.mesh,
        uv_repeat: view.uv_repeat,
        fins: false,
        smooth_extrusion: true,
        maps: view.maps.surface(),
    };
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for filter in Filter::ALL {
            let o = OffscreenOptions {
                filter,
                lod_levels: view.lod.rule.max_level(),
                ..Default::default()
            };
            let s = Surface::Mesh(surface);
            offs.push(Offscreen::new_surface(
                ctx,
                vol,
                transfer,
                storage,
                size,
                &Mode::ALL,
                s,
                o,
            )?);
        }
        Ok(())
    })();
    let mut far = view.clone();
    far.camera = far_camera(far.camera);
    fn mesh(o: &Offscreen) -> Option<&crate::render::mesh::MeshRenderer> {
        o.surface().and_then(|s| s.mesh()).map(|(r, _)| r)
    }
    let levels = |o: &Offscreen| mesh(o).map_or(0, |r| r.atlas_levels());
    let timed = built.and_then(|()| {
        let atlas_levels = [0, 1, 2].map(|f| levels(&offs[f]));
        let mut out = vec![];
        for (name, v) in [("scene", view), ("far", &far)] {
            let (ms, prepare_ms) = filters_by_modes(frames, |f, mode| {
                let buffers = offs[f].mesh_buffers()?;
                let mut frame = v.frame(env, mode, size, buffers, v.model);
                frame.fins = None;
                let ms = offs[f].render_mesh(ctx, &frame, false)?.0;
                Ok((ms, offs[f].last_prepare_ms()))
            })?;
            out.push(MeshFilterView {
                name,
                ms,
                prepare_ms,
                atlas_levels,
                texels_per_pixel: mesh(&offs[2]).map_or(f32::NAN, |r| r.texels_per_pixel(0)),
                level_zero: mesh(&offs[2]).is_some_and(|r| r.level_zero(0)),
            });
        }
        Ok(out)
    });
    let destroyed = destroy_all(ctx, offs);
    let out = timed?;
    destroyed?;
    Ok(out)
}
