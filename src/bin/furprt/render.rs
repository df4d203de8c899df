//! `furprt render` and `furprt animate`: frames of a baked scene.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use furprt::bake::BakeDesc;
use furprt::light::Environment;
use furprt::render::{self, Mode, SurfaceView};
use furprt::sh::Basis;

use crate::args::{GpuArgs, ViewArgs};
use crate::common::{
    check_output, compressed, fail_on_validation, load_scene, prepared, scene_dir, shell_bands,
    write_frame,
};

pub fn render(
    scene: Option<PathBuf>,
    output: PathBuf,
    view: ViewArgs,
    light_angle: f64,
    (animation, time): (Option<String>, Option<f64>),
    gpu: GpuArgs,
) -> Result<()> {
    let dir = scene_dir(scene.as_deref());
    let mut scene = load_scene(scene.as_deref())?;
    if let Some(a) = animation {
        scene.mesh.animation = a;
    }
    if let Some(t) = time {
        scene.mesh.time = t;
    }
    view.apply(&mut scene)?;
    check_output(&output)?;
    let (w, h) = (
        view.width.unwrap_or(scene.render.width),
        view.height.unwrap_or(scene.render.height),
    );
    let mode = view.mode.map(Mode::from).unwrap_or(scene.render.mode);
    // The mesh is read before the bake, so a bad file fails at once.
    let surface = SurfaceView::from_scene(&scene, dir.as_deref())?;
    let (ctx, vol, t) = prepared(&scene, &gpu, view.no_cache, &view.target())?;
    let env = Environment::from_desc(&scene.environment, dir.as_deref())?
        .rotated(render::light_rotation(light_angle));
    let desc = BakeDesc::from_scene(&scene)?;
    let e = env.project(&Basis::new(desc.bands), &desc.directions);
    let mut off = offscreen(
        &ctx,
        (&scene, &view),
        &surface,
        (&vol, &t, &e),
        mode,
        [w, h],
    )?;
    let result = surface.render(&ctx, &mut off, &e, mode, [w, h], 0.0);
    let prepare_ms = off.last_prepare_ms();
    let destroyed = off.destroy(&ctx);
    let (ms, frame) = result?;
    destroyed?;
    fail_on_validation(&ctx)?;
    let frame = frame.ok_or_else(|| anyhow::anyhow!("no pixels were read back"))?;
    write_frame(&output, &frame, scene.render.exposure as f32)?;
    eprintln!(
        "render: {w}×{h}, {mode:?} mode, {ms:.1} ms on {} ({prepare_ms:.1} ms of it before the \
         rendering: uniforms, relighting, the mesh's rotation pass); wrote {}",
        ctx.device_name,
        output.display()
    );
    Ok(())
}

/// What `furprt animate` turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Turn {
    Light,
    Mesh,
    /// Nothing (an animation plays under a still light).
    None,
}

pub fn animate(
    scene: Option<PathBuf>,
    output: PathBuf,
    frames: u32,
    (turn, animation, fps, beside): (Option<Turn>, Option<String>, f64, bool),
    view: ViewArgs,
    gpu: GpuArgs,
) -> Result<()> {
    let dir = scene_dir(scene.as_deref());
    let mut scene = load_scene(scene.as_deref())?;
    let playing = animation.is_some();
    if let Some(a) = animation {
        scene.mesh.animation = a;
        scene.mesh.time = 0.0;
    }
    let turn = turn.unwrap_or(if playing { Turn::None } else { Turn::Light });
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        bail!("--fps = {fps} is out of range; allowed: finite, > 0 and <= 1000");
    }
    view.apply(&mut scene)?;
    let is_gif = output
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
    if is_gif {
        check_output(&output)?;
    } else {
        std::fs::create_dir_all(&output)
            .with_context(|| format!("creating {}", output.display()))?;
    }
    if frames == 0 || frames > 10_000 {
        bail!("--frames = {frames} is out of range; allowed: 1 ..= 10000");
    }
    let (w, h) = (view.width.unwrap_or(480), view.height.unwrap_or(384));
    let mode = view.mode.map(Mode::from).unwrap_or(scene.render.mode);
    let mut surface = SurfaceView::from_scene(&scene, dir.as_deref())?;
    // Fur that moves steps by the frames' spacing (the animation's, else 1/fps of a turn).
    let step = (1.0 / fps) as f32;
    if let Some(m) = surface.motion_mut() {
        (m.dt, m.dt_prev) = (step, step);
    }
    if beside && !surface.motion_mut().is_some_and(|m| m.on) {
        bail!("--beside-straight needs fur that moves: --dynamics on (or mesh.dynamics.enabled) on a mesh");
    }
    let skinned = match &surface {
        SurfaceView::Mesh(m) => m.skin.clone(),
        SurfaceView::Patch(_) => None,
    };
    if playing && skinned.is_none() {
        bail!("--animation needs a rigged glTF file (--mesh FILE with skins or animations)");
    }
    if turn == Turn::Mesh && matches!(surface, SurfaceView::Patch(_)) {
        bail!(
            "--turn mesh needs a mesh (--mesh, or mesh.kind in the scene); the patch does not turn"
        );
    }
    let (ctx, vol, t) = prepared(&scene, &gpu, view.no_cache, &view.target())?;
    let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
    let desc = BakeDesc::from_scene(&scene)?;
    let basis = Basis::new(desc.bands);
    let still = env.project(&basis, &desc.directions);
    let mut off = offscreen(
        &ctx,
        (&scene, &view),
        &surface,
        (&vol, &t, &still),
        mode,
        [w, h],
    )?;
    // Posed on the GPU every frame, into the offscreen's own vertex buffer.
    let mut skin = match &skinned {
        Some(s) => {
            let desc = render::mesh::SkinDesc {
                bind: &s.bind,
                joints: &s.rig.joints,
                weights: &s.rig.weights,
                joint_count: s.rig.palette.len(),
            };
            match render::mesh::GpuSkin::new(&ctx, &desc) {
                Ok(p) => Some(p),
                Err(e) => {
                    let _ = off.destroy(&ctx);
                    return Err(e.into());
                }
            }
        }
        None => None,
    };
    let mut images = vec![];
    let result = (|| -> Result<()> {
        for i in 0..frames {
            if let (Some(m), true) = (surface.motion_mut(), i > 0) {
                m.tick(step);
            }
            if let (Some(pass), Some(s)) = (&mut skin, &skinned) {
                let joints = s.joints((i as f64 / fps) as f32);
                let targets = off.mesh_skin_targets()?;
                ctx.submit_and_wait("furprt animate skinning", |cmd| {
                    // SAFETY: nothing is in flight (every submission is waited for); the
                    // targets are the offscreen's live vertex buffer.
                    unsafe { pass.record(&ctx, cmd, &joints, &targets, 0) }
                })?;
            }
            let (e, turn_deg) = match turn {
                // The light swings from behind the patch over the top to the camera's side.
                Turn::Light => {
                    let angle = -90.0 + 180.0 * i as f64 / (frames.max(2) - 1) as f64;
                    let e = env
                        .rotated(render::light_rotation(angle))
                        .project(&basis, &desc.directions);
                    (e, 0.0)
                }
                // The mesh turns once around, under a still light.
                Turn::Mesh => (still.clone(), 360.0 * i as f32 / frames as f32),
                Turn::None => (still.clone(), 0.0),
            };
            let mut shot = |surface: &SurfaceView| -> Result<image::RgbImage> {
                let (_, frame) = surface.render(&ctx, &mut off, &e, mode, [w, h], turn_deg)?;
                let frame = frame.ok_or_else(|| anyhow::anyhow!("no pixels were read back"))?;
                Ok(render::tonemap(&frame, scene.render.exposure as f32))
            };
            let img = if beside {
                // The same pose: straight (the tips kept as they were), then moving.
                let set = |s: &mut SurfaceView, on| s.motion_mut().map(|m| m.on = on);
                set(&mut surface, false);
                let straight = shot(&surface)?;
                set(&mut surface, true);
                let moving = shot(&surface)?;
                let mut both = image::RgbImage::new(2 * w, h);
                image::imageops::replace(&mut both, &straight, 0, 0);
                image::imageops::replace(&mut both, &moving, i64::from(w), 0);
                both
            } else {
                shot(&surface)?
            };
            if is_gif {
                images.push(img);
            } else {
                let p = output.join(format!("frame{i:04}.png"));
                furprt::output::sheet::write_sheet(&p, &img)?;
            }
        }
        Ok(())
    })();
    let skin_destroyed = skin.as_mut().map_or(Ok(()), |s| s.destroy(&ctx));
    let destroyed = off.destroy(&ctx);
    result?;
    destroyed?;
    skin_destroyed?;
    fail_on_validation(&ctx)?;
    if is_gif {
        furprt::output::write_atomic(&output, |tmp| {
            let file = std::fs::File::create(tmp).map_err(|e| furprt::Error::io(tmp, e))?;
            let mut enc = image::codecs::gif::GifEncoder::new_with_speed(file, 10);
            let _ = enc.set_repeat(image::codecs::gif::Repeat::Infinite);
            for img in images {
                let rgba = image::DynamicImage::ImageRgb8(img).to_rgba8();
                let frame =
                    image::Frame::from_parts(rgba, 0, 0, image::Delay::from_numer_denom_ms(80, 1));
                enc.encode_frame(frame).map_err(|e| furprt::Error::Image {
                    path: output.clone(),
                    message: e.to_string(),
                })?;
            }
            Ok(())
        })?;
    }
    let width = if beside { 2 * w } else { w };
    eprintln!(
        "animate: {frames} frames of {width}×{h}; wrote {}",
        output.display()
    );
    Ok(())
}

/// An offscreen renderer of `surface` for `mode` at `size`, drawing `t` as the scene asks (its
/// tint and tangents, its `[compress]` form or per-shell bands for the light `e`) into the
/// target `--reverse-z` and `--msaa` state.
fn offscreen(
    ctx: &furprt::gpu::Context,
    (scene, view): (&furprt::Scene, &ViewArgs),
    surface: &SurfaceView,
    (vol, t, e): (
        &furprt::fur::DensityVolume,
        &furprt::transfer::Transfer,
        &[f64],
    ),
    mode: Mode,
    size: [u32; 2],
) -> Result<render::Offscreen> {
    let extras = furprt::fur::VoxelExtras::from_scene(scene, vol);
    let compressed = compressed(scene, t)?;
    let shell_bands = shell_bands(scene, t, e);
    let target = view.target();
    let options = render::OffscreenOptions {
        compressed: compressed.as_ref(),
        shell_bands: shell_bands.as_ref(),
        depth: target.depth,
        samples: target.samples,
        ..render::OffscreenOptions::new(0, &extras)
    };
    let storage = scene.bake.storage;
    Ok(surface.offscreen(ctx, (vol, t, storage), size, &[mode], options)?)
}
