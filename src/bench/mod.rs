//! What `furprt bench` measures, as library calls: a timed GPU bake with its peak resident
//! memory, the scaled scenes of `--scaling` and their log-log slope, the bake's own data
//! size, and the frames of fur on a mesh (`--mesh`) in every mode and at 2 and 8 bands. The
//! CLI only formats. Figures: `docs/performance.md`, `docs/meshes.md`.

use std::time::Instant;

mod character;
mod dynamics;
pub mod filter;
mod order;
mod posed;

pub use character::{character_frames, CharacterBench};
pub use dynamics::{dynamics_frames, DynamicsBench};
pub use filter::{filter_frames, mesh_filter_frames, FilterView, MeshFilterView};
pub use order::{order_frames, OrderBench};

use crate::accuracy::median;
use crate::bake::{gpu::bake_gpu, BakeDesc};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::{MeshSurface, MeshView, Mode, Offscreen, Surface};
use crate::scene::{Scene, Storage};
use crate::transfer::{Transfer, TransferLayout};

/// One GPU bake: its transfer, wall milliseconds, and peak resident memory above the resident
/// size before it, in MiB (Linux only; `None` elsewhere).
pub struct TimedBake {
    pub transfer: Transfer,
    pub ms: f64,
    pub peak_rss_mib: Option<f64>,
}

/// Runs the standalone GPU bake once, timing it and measuring its peak resident memory.
pub fn timed_gpu_bake(
    ctx: &Context,
    vol: &DensityVolume,
    desc: &BakeDesc,
    storage: Storage,
) -> Result<TimedBake> {
    let before = rss_kib("VmRSS");
    reset_peak_rss();
    let t0 = Instant::now();
    let transfer = bake_gpu(ctx, vol, desc, storage, &|_| {})?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let peak_rss_mib = rss_kib("VmHWM")
        .zip(before)
        .map(|(p, b)| p.saturating_sub(b) as f64 / 1024.0);
    Ok(TimedBake {
        transfer,
        ms,
        peak_rss_mib,
    })
}

/// A `/proc/self/status` field in KiB (Linux), e.g. `VmRSS` or `VmHWM`.
pub fn rss_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Resets the peak-RSS counter (`VmHWM`) where Linux allows it.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The bake's own data in MiB: the f32 density, the texture array, and the f64 transfer
/// handed back (on lavapipe device memory is host memory, so all of it is resident).
pub fn bake_data_mib(vol: &DensityVolume, bands: usize, storage: Storage) -> f64 {
    let layout = TransferLayout::new([vol.width, vol.height, vol.shells], bands, storage);
    let (voxels, k) = (vol.voxels() as u64, layout.coeffs as u64);
    (voxels * (4 + k * 8) + layout.image_bytes()) as f64 / (1024.0 * 1024.0)
}

/// `scene` scaled by `f` in every dimension with the same fur height (shell spacing / f) and
/// hair counts scaled with the area, validated like a scene file.
pub fn scaled_scene(scene: &Scene, f: f64) -> Result<Scene> {
    let mut s = scene.clone();
    s.volume.width = ((scene.volume.width as f64 * f).round() as u32).max(1);
    s.volume.height = ((scene.volume.height as f64 * f).round() as u32).max(1);
    s.volume.shells = ((scene.volume.shells as f64 * f).round() as u32).max(1);
    s.volume.shell_spacing = scene.volume.shell_spacing / f;
    for l in &mut s.layers {
        l.count = ((l.count as f64) * f * f).round() as u32;
    }
    s.validate("bench --scaling")?;
    Ok(s)
}

/// The least-squares slope of `ln y` against `ln x` (`None` for fewer than two points or
/// equal `x`).
pub fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let pts: Vec<(f64, f64)> = points.iter().map(|(x, y)| (x.ln(), y.ln())).collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// `t` with `bands` bands: its coefficients cut off or padded with zeros. Frame times depend
/// on the band count, not on the values, so this times any band count on one bake.
pub fn with_bands(t: &Transfer, bands: usize) -> Transfer {
    let (k_in, k_out) = (t.num_coeffs(), bands * bands);
    let voxels = t.width * t.height * t.shells;
    let mut data = vec![0.0; voxels * k_out];
    for v in 0..voxels {
        let n = k_in.min(k_out);
        data[v * k_out..v * k_out + n].copy_from_slice(&t.data[v * k_in..v * k_in + n]);
    }
    Transfer {
        bands,
        data,
        ..t.clone()
    }
}

/// The patch's frame in fragment, texture and floor mode (`Mode::ALL`'s order): median GPU ms
/// over `frames` frames (after the warm-up) on `off`, the modes alternating frame by frame, so
/// this machine's drift reaches all three alike and their ratios (texture over floor:
/// docs/performance.md) hold within one run.
pub fn mode_frames(
    ctx: &Context,
    off: &mut Offscreen,
    view: &crate::render::SceneView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<[f64; 3]> {
    let t = alternate(frames, Mode::ALL.len(), |m| {
        Ok(off
            .render(ctx, &view.frame(env, Mode::ALL[m], size[0], size[1]), false)?
            .0)
    })?;
    Ok([t[0], t[1], t[2]])
}

/// The patch's frame at every level of detail ([`crate::render::lod`]): `(level, shells drawn,
/// median GPU ms)` over `frames` frames (after 2 untimed) in `mode`, the levels alternating
/// frame by frame.
#[allow(clippy::too_many_arguments)]
pub fn lod_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::SceneView,
    env: &[f64],
    mode: Mode,
    size: [u32; 2],
    frames: u32,
) -> Result<Vec<(u32, u32, f64)>> {
    use crate::render::{lod, FrameDesc};
    let levels = lod::MAX_LEVELS;
    let mut off = Offscreen::new_surface(
        ctx,
        vol,
        transfer,
        storage,
        size,
        &[mode],
        Surface::Patch,
        crate::render::OffscreenOptions {
            lod_levels: levels,
            tint: None,
            tangents: None,
            compressed: None,
            ..Default::default()
        },
    )?;
    let timed = alternate(frames, levels as usize + 1, |l| {
        let f = FrameDesc {
            lod: l as u32,
            specular: None,
            ..view.frame(env, mode, size[0], size[1])
        };
        Ok(off.render(ctx, &f, false)?.0)
    });
    let destroyed = off.destroy(ctx);
    let times = timed?;
    destroyed?;
    let shells = vol.shells as u32;
    Ok(times
        .into_iter()
        .enumerate()
        .map(|(l, ms)| (l as u32, lod::shells_at(l as u32, shells), ms))
        .collect())
}

/// The patch's frame without and with its fins ([`crate::render::fins`]), per mode
/// (fragment, texture, floor): `(off, on)` median GPU ms over `frames` frames (after 2
/// untimed), from one renderer built with `view.fin_slices` fins per tile, the two frames
/// alternating. The fins use the view's fade, else 0.3.
#[allow(clippy::too_many_arguments)]
pub fn patch_fins_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::SceneView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<[(f64, f64); 3]> {
    use crate::render::FrameDesc;
    let mut off = Offscreen::new_surface(
        ctx,
        vol,
        transfer,
        storage,
        size,
        &Mode::ALL,
        Surface::Patch,
        crate::render::OffscreenOptions {
            fin_slices: Some(view.fin_slices),
            ..Default::default()
        },
    )?;
    let fade = view.fins.unwrap_or(0.3);
    // Case 2m + k: mode m (Mode::ALL) without (k = 0) or with (1) fins.
    let timed = alternate(frames, 6, |c| {
        let (mode, k) = (Mode::ALL[c / 2], c % 2);
        let f = FrameDesc {
            lod: 0,
            specular: None,
            fins: (k == 1).then_some(fade),
            ..view.frame(env, mode, size[0], size[1])
        };
        Ok(off.render(ctx, &f, false)?.0)
    });
    let destroyed = off.destroy(ctx);
    let t = timed?;
    destroyed?;
    Ok([0, 1, 2].map(|m| (t[2 * m], t[2 * m + 1])))
}

/// The patch's frame drawing per-shell band counts ([`crate::transfer::ShellBands`], chosen
/// for `env` within `tolerance`) against the plain transfer: the counts, and per mode
/// (fragment, texture) `(plain, per-shell)` median GPU ms over `frames` frames (after 2
/// untimed), alternating frame by frame.
#[allow(clippy::too_many_arguments)]
pub fn shell_bands_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::SceneView,
    env: &[f64],
    tolerance: f64,
    size: [u32; 2],
    frames: u32,
) -> Result<(crate::transfer::ShellBands, [(f64, f64); 2])> {
    use crate::render::FrameDesc;
    let bands = crate::transfer::ShellBands::choose(transfer, env, tolerance);
    let modes = [Mode::Fragment, Mode::Texture];
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for b in [None, Some(&bands)] {
            let options = crate::render::OffscreenOptions {
                shell_bands: b,
                ..Default::default()
            };
            let (t, s) = (transfer, storage);
            offs.push(Offscreen::new_surface(
                ctx,
                vol,
                t,
                s,
                size,
                &modes,
                Surface::Patch,
                options,
            )?);
        }
        Ok(())
    })();
    // Case 2m + k: mode m of `modes`, plain (k = 0) or per-shell (1).
    let timed = built.and_then(|()| {
        alternate(frames, 4, |c| {
            let (mode, k) = (modes[c / 2], c % 2);
            let f = FrameDesc {
                lod: 0,
                specular: None,
                fins: None,
                ..view.frame(env, mode, size[0], size[1])
            };
            Ok(offs[k].render(ctx, &f, false)?.0)
        })
    });
    let destroyed = destroy_all(ctx, offs);
    let t = timed?;
    destroyed?;
    Ok((bands, [(t[0], t[1]), (t[2], t[3])]))
}

/// Untimed rounds before the timed ones of an alternating comparison ([`alternate`]).
const WARM_UP: u32 = 2;

/// `WARM_UP + frames` rounds, each calling `frame(case)` for every case `0..cases` in order
/// (so this machine's drift reaches all cases alike); each case's median GPU ms over the
/// `frames` timed rounds.
fn alternate(
    frames: u32,
    cases: usize,
    mut frame: impl FnMut(usize) -> Result<f64>,
) -> Result<Vec<f64>> {
    let mut times = vec![vec![]; cases];
    for round in 0..WARM_UP + frames {
        for (case, t) in times.iter_mut().enumerate() {
            let ms = frame(case)?;
            if round >= WARM_UP {
                t.push(ms);
            }
        }
    }
    Ok(times.into_iter().map(median).collect())
}

/// Destroys every renderer of a bench, the first error kept.
fn destroy_all(ctx: &Context, offs: Vec<Offscreen>) -> Result<()> {
    let mut r = Ok(());
    for mut o in offs {
        r = r.and(o.destroy(ctx));
    }
    r
}

/// The patch's texture-mode frame drawing a compressed transfer against the plain one it
/// replaces ([`compressed_frames`]): median GPU ms.
#[derive(Clone, Debug)]
pub struct CompressedBench {
    /// The plain transfer's bands and frame (texture mode, then fragment mode).
    pub plain_bands: usize,
    pub plain_ms: f64,
    pub plain_fragment_ms: f64,
    /// The compressed transfer's source bands, clusters, weights and frame.
    pub bands: usize,
    pub clusters: usize,
    pub weights: usize,
    pub cpca_ms: f64,
    pub cpca_fragment_ms: f64,
    /// The GPU bake of the source bands and the CPU compression, wall ms.
    pub bake_ms: f64,
    pub compress_ms: f64,
}

/// Bakes `scene` at `bands` on the GPU, compresses it by `cpca` on the CPU, and times
/// `frames` frames of the patch (after 2 untimed) of the compressed form against the plain
/// `transfer` in texture and in fragment mode, alternating frame by frame. `env(bands)` gives
/// the light.
#[allow(clippy::too_many_arguments)]
pub fn compressed_frames(
    ctx: &Context,
    scene: &Scene,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    (bands, cpca): (usize, &crate::compress::CpcaDesc),
    view: &crate::render::SceneView,
    env: &dyn Fn(usize) -> Result<Vec<f64>>,
    size: [u32; 2],
    frames: u32,
) -> Result<CompressedBench> {
    let mut s = scene.clone();
    s.bake.bands = bands as u32;
    let desc = BakeDesc::from_scene(&s)?;
    let t0 = Instant::now();
    let source = bake_gpu(ctx, vol, &desc, storage, &|_| {})?;
    let bake_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    let c = crate::compress::compress(&source, cpca)?;
    let compress_ms = t0.elapsed().as_secs_f64() * 1e3;
    let envs = [env(transfer.bands)?, env(bands)?];
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for (t, compressed) in [(transfer, None), (&source, Some(&c))] {
            let options = crate::render::OffscreenOptions {
                lod_levels: 0,
                tint: None,
                tangents: None,
                compressed,
                ..Default::default()
            };
            let (modes, patch) = (&[Mode::Texture, Mode::Fragment], Surface::Patch);
            offs.push(Offscreen::new_surface(
                ctx, vol, t, storage, size, modes, patch, options,
            )?);
        }
        Ok(())
    })();
    // Case 2m + k: mode m (texture, fragment) of form k (plain, compressed).
    let modes = [Mode::Texture, Mode::Fragment];
    let timed = built.and_then(|()| {
        alternate(frames, 4, |c| {
            let (mode, k) = (modes[c / 2], c % 2);
            let f = crate::render::FrameDesc {
                lod: 0,
                specular: None,
                ..view.frame(&envs[k], mode, size[0], size[1])
            };
            Ok(offs[k].render(ctx, &f, false)?.0)
        })
    });
    let destroyed = destroy_all(ctx, offs);
    let times = timed?;
    destroyed?;
    let (plain, cpca_t, plain_f, cpca_f) = (times[0], times[1], times[2], times[3]);
    Ok(CompressedBench {
        plain_bands: transfer.bands,
        plain_ms: plain,
        plain_fragment_ms: plain_f,
        bands,
        clusters: c.clusters,
        weights: c.weights,
        cpca_ms: cpca_t,
        cpca_fragment_ms: cpca_f,
        bake_ms,
        compress_ms,
    })
}

/// Frames without and with the strand highlight ([`crate::render::specular`]) on `view`'s
/// surface, per mode (fragment, texture, floor): `(off, on)` median GPU ms over `frames`
/// frames (after 2 untimed). "Off" is a renderer built without tangents (today's pipelines),
/// "on" one built with `scene`'s hair tangents drawing `scene`'s `[render.specular]` (turned
/// on); the two alternate frame by frame.
#[allow(clippy::too_many_arguments)]
pub fn specular_frames(
    ctx: &Context,
    scene: &crate::Scene,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::SurfaceView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<[(f64, f64); 3]> {
    use crate::fur::{TangentVolume, VoxelExtras};
    use crate::render::{Specular, SurfaceView};
    let mut desc = scene.render.specular.clone();
    desc.enabled = true;
    let spec = Specular::from_desc(&desc);
    let extras = VoxelExtras {
        tint: None,
        tangents: Some(TangentVolume::from_scene(scene, vol)),
    };
    let mut views = [view.clone(), view.clone()];
    for (v, s) in views.iter_mut().zip([None, spec]) {
        match v {
            SurfaceView::Patch(p) => p.specular = s,
            SurfaceView::Mesh(m) => m.specular = s,
        }
    }
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for extras in [VoxelExtras::default(), extras] {
            let modes = &Mode::ALL;
            let options = crate::render::OffscreenOptions::new(0, &extras);
            offs.push(view.offscreen(ctx, (vol, transfer, storage), size, modes, options)?);
        }
        Ok(())
    })();
    // Case 2m + k: mode m (Mode::ALL) without (k = 0) or with (1) the highlight.
    let timed = built.and_then(|()| {
        alternate(frames, 6, |c| {
            let (mode, k) = (Mode::ALL[c / 2], c % 2);
            let off = &mut offs[k];
            let renderer = off.surface().ok_or_else(|| crate::error::Error::Argument {
                field: "Offscreen",
                value: "destroyed".into(),
                allowed: "a live renderer".into(),
            })?;
            let f = views[k].frame(renderer, env, mode, size, 0.0)?.with_lod(0);
            Ok(off.render_surface(ctx, &f, false)?.0)
        })
    });
    let destroyed = destroy_all(ctx, offs);
    let t = timed?;
    destroyed?;
    Ok([0, 1, 2].map(|m| (t[2 * m], t[2 * m + 1])))
}

/// Frames of fur on a mesh ([`mesh_frames`]): median GPU milliseconds.
#[derive(Clone, Debug)]
pub struct MeshBench {
    pub vertices: usize,
    pub triangles: usize,
    /// The lit atlas's size in texels.
    pub atlas: [u32; 2],
    /// Per band count (the scene's, 2 and 8): the frame in fragment, texture and floor mode.
    pub frame_ms: Vec<(usize, [f64; 3])>,
    /// The rotation pass alone (the pre-rendering work of a fragment-mode frame), at the
    /// scene's band count.
    pub rotation_ms: f64,
    /// The rotation pass and the lit atlas's relighting (a texture-mode frame's), at the
    /// scene's band count.
    pub rotation_and_atlas_ms: f64,
    /// The frame of each mode with fins (the scene's fade, else 0.3), at the scene's band
    /// count; the frames above have none.
    pub fins_frame_ms: [f64; 3],
    /// Fins drawn (the mesh's edges).
    pub edges: usize,
}

/// Times `frames` frames (after 2 untimed) of `view`'s mesh at `size`, in fragment, texture and
/// floor mode and at the scene's band count, 2 and 8 bands, alternating every configuration
/// frame by frame (this machine's drift reaches all alike). `env(bands)` gives the light's
/// coefficients.
pub fn mesh_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &MeshView,
    size: [u32; 2],
    frames: u32,
    env: &dyn Fn(usize) -> Result<Vec<f64>>,
) -> Result<MeshBench> {
    let mut band_counts = vec![transfer.bands];
    band_counts.extend([2, 8].into_iter().filter(|b| *b != transfer.bands));
    let surface = MeshSurface {
        dynamics: None,
        mesh: &view.mesh,
        uv_repeat: view.uv_repeat,
        fins: true,
        smooth_extrusion: true,
        maps: view.maps.surface(),
    };
    let fade = view.fins.unwrap_or(0.3);
    let mut offs: Vec<(usize, Vec<f64>, Offscreen)> = vec![];
    let built = (|| -> Result<()> {
        for &b in &band_counts {
            let t = with_bands(transfer, b);
            let off = Offscreen::new_surface(
                ctx,
                vol,
                &t,
                storage,
                size,
                &Mode::ALL,
                Surface::Mesh(surface),
                crate::render::OffscreenOptions {
                    lod_levels: view.lod.rule.max_level(),
                    tint: None,
                    tangents: None,
                    compressed: None,
                    ..Default::default()
                },
            )?;
            offs.push((b, env(b)?, off));
        }
        Ok(())
    })();
    let mut times = vec![[vec![], vec![], vec![]]; band_counts.len()];
    let mut with_fins = [vec![], vec![], vec![]];
    let (mut rotation, mut both) = (vec![], vec![]);
    let timed = built.and_then(|()| {
        for round in 0..frames + 2 {
            for (i, (_, e, off)) in offs.iter_mut().enumerate() {
                for (m, mode) in [Mode::Fragment, Mode::Texture, Mode::Floor]
                    .iter()
                    .enumerate()
                {
                    let buffers = off.mesh_buffers()?;
                    let mut f = view.frame(e, *mode, size, buffers, view.model);
                    f.fins = None;
                    let (ms, _) = off.render_mesh(ctx, &f, false)?;
                    if i == 0 {
                        f.fins = Some(fade);
                        let (fin_ms, _) = off.render_mesh(ctx, &f, false)?;
                        if round >= 2 {
                            with_fins[m].push(fin_ms);
                        }
                    }
                    if round >= 2 {
                        times[i][m].push(ms);
                        match (i, mode) {
                            (0, Mode::Fragment) => rotation.push(off.last_prepare_ms()),
                            (0, Mode::Texture) => both.push(off.last_prepare_ms()),
                            _ => {}
                        }
                    }
                }
            }
        }
        Ok(())
    });
    let atlas = offs.first().map_or([0, 0], |o| o.2.atlas_size());
    let fins = offs
        .first()
        .and_then(|o| o.2.surface())
        .and_then(|s| s.mesh())
        .map_or(0, |(r, _)| r.fin_count() as usize);
    let mut destroyed = Ok(());
    for (_, _, mut off) in offs {
        destroyed = destroyed.and(off.destroy(ctx));
    }
    timed?;
    destroyed?;
    Ok(MeshBench {
        vertices: view.mesh.vertex_count(),
        triangles: view.mesh.triangle_count(),
        atlas,
        frame_ms: band_counts
            .iter()
            .zip(times)
            .map(|(b, [f, t, l])| (*b, [median(f), median(t), median(l)]))
            .collect(),
        rotation_ms: median(rotation),
        rotation_and_atlas_ms: median(both),
        fins_frame_ms: with_fins.map(median),
        edges: fins,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = [1.0f64, 8.0, 64.0]
            .iter()
            .map(|x| (*x, 3.0 * x.powf(0.9)))
            .collect();
        assert!((loglog_slope(&pts).unwrap() - 0.9).abs() < 1e-12);
        assert_eq!(loglog_slope(&pts[..1]), None);
        assert_eq!(loglog_slope(&[(2.0, 1.0), (2.0, 5.0)]), None);
    }

    #[test]
    fn with_bands_cuts_and_pads_every_voxel() {
        let t = Transfer {
            width: 1,
            height: 2,
            shells: 1,
            bands: 2,
            data: (0..8).map(f64::from).collect(),
        };
        assert_eq!(with_bands(&t, 1).data, vec![0.0, 4.0]);
        let three = with_bands(&t, 3);
        assert_eq!(&three.data[..5], &[0.0, 1.0, 2.0, 3.0, 0.0]);
        assert_eq!(&three.data[9..13], &[4.0, 5.0, 6.0, 7.0]);
    }

    #[test]
    fn a_scaled_scene_keeps_its_fur_height_and_density() {
        let scene = Scene::from_toml("", "test").unwrap();
        let s = scaled_scene(&scene, 2.0).unwrap();
        let height = |s: &Scene| s.volume.shells as f64 * s.volume.shell_spacing;
        assert_eq!(height(&s), height(&scene));
        assert_eq!(s.volume.width, 2 * scene.volume.width);
        for (a, b) in s.layers.iter().zip(&scene.layers) {
            assert_eq!(a.count, 4 * b.count);
        }
    }
}

/// furprt's start on a fresh context, without and with a warm pipeline cache
/// ([`pipeline_start`]): median milliseconds, and the cache's size.
#[derive(Clone, Debug)]
pub struct PipelineStart {
    pub cold_ms: f64,
    pub warm_ms: f64,
    pub cache_bytes: usize,
    pub rounds: u32,
    /// Validation messages the fresh contexts received (with validation on).
    pub validation: Vec<String>,
}

/// Times `start` (creating furprt's objects for a scene, pipelines most of it; e.g.
/// [`scene_start`]) on a fresh context with an empty pipeline cache (cold), then on another
/// seeded with the cold one's data (warm), `rounds` times alternating; medians. `new_context`
/// makes a context whose cache is seeded with the bytes it is given. A driver's own shader
/// cache (Mesa's disk cache) also warms the cold start; docs/performance.md says how to turn
/// it off.
pub fn pipeline_start(
    new_context: &dyn Fn(Vec<u8>) -> Result<Context>,
    start: &dyn Fn(&Context) -> Result<()>,
    rounds: u32,
) -> Result<PipelineStart> {
    let (mut cold, mut warm, mut bytes, mut validation) = (vec![], vec![], 0, vec![]);
    for _ in 0..rounds.max(1) {
        let data = {
            let ctx = new_context(vec![])?;
            let t0 = Instant::now();
            start(&ctx)?;
            cold.push(t0.elapsed().as_secs_f64() * 1e3);
            validation.extend(ctx.take_validation_messages());
            ctx.pipeline_cache_data()?
        };
        bytes = data.len();
        let ctx = new_context(data)?;
        let t0 = Instant::now();
        start(&ctx)?;
        warm.push(t0.elapsed().as_secs_f64() * 1e3);
        validation.extend(ctx.take_validation_messages());
    }
    Ok(PipelineStart {
        cold_ms: median(cold),
        warm_ms: median(warm),
        cache_bytes: bytes,
        rounds: rounds.max(1),
        validation,
    })
}

/// A scene's start for [`pipeline_start`]: the GPU bake's objects (`GpuBake::new`) and an
/// offscreen patch renderer of every mode over `transfer` (uploads included), then their
/// destruction.
pub fn scene_start(
    ctx: &Context,
    vol: &DensityVolume,
    desc: &BakeDesc,
    (transfer, storage): (&Transfer, Storage),
) -> Result<()> {
    let mut bake = crate::bake::gpu::GpuBake::new(ctx, vol, desc, storage)?;
    bake.destroy(ctx)?;
    let mut off = Offscreen::new(ctx, vol, transfer, storage, 64, 64, &Mode::ALL)?;
    off.destroy(ctx)
}

/// Frames of the patch in texture mode at the host conventions a target can state
/// ([`crate::render::TargetDesc`]): one sample, reverse-Z, 4× MSAA (resolved), and 4× with alpha
/// to coverage; `frames` frames each (after 2 untimed), alternating frame by frame; median GPU
/// ms per convention, in that order, with its label. A count the device lacks is left out.
#[allow(clippy::too_many_arguments)]
pub fn target_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &crate::render::SceneView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<Vec<(&'static str, f64)>> {
    use crate::render::{DepthConvention, OffscreenOptions};
    use ash::vk;
    let l = ctx.limits();
    let has4 = (l.framebuffer_color_sample_counts & l.framebuffer_depth_sample_counts)
        .contains(vk::SampleCountFlags::TYPE_4);
    let four = vk::SampleCountFlags::TYPE_4;
    let mut kinds: Vec<(&'static str, OffscreenOptions<'_>)> = vec![
        ("one_sample", OffscreenOptions::default()),
        (
            "reverse_z",
            OffscreenOptions {
                depth: DepthConvention::Reverse,
                ..Default::default()
            },
        ),
    ];
    if has4 {
        kinds.push((
            "msaa4",
            OffscreenOptions {
                samples: four,
                ..Default::default()
            },
        ));
        kinds.push((
            "msaa4_alpha_to_coverage",
            OffscreenOptions {
                samples: four,
                alpha_to_coverage: true,
                ..Default::default()
            },
        ));
    }
    let mut offs = vec![];
    let built = (|| -> Result<()> {
        for (_, options) in &kinds {
            let (modes, patch) = (&[Mode::Texture], Surface::Patch);
            offs.push(Offscreen::new_surface(
                ctx, vol, transfer, storage, size, modes, patch, *options,
            )?);
        }
        Ok(())
    })();
    let f = crate::render::FrameDesc {
        lod: 0,
        specular: None,
        ..view.frame(env, Mode::Texture, size[0], size[1])
    };
    let timed = built.and_then(|()| {
        alternate(frames, kinds.len(), |k| {
            Ok(offs[k].render(ctx, &f, false)?.0)
        })
    });
    let destroyed = destroy_all(ctx, offs);
    let times = timed?;
    destroyed?;
    Ok(kinds.iter().map(|(name, _)| *name).zip(times).collect())
}
