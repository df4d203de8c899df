//! A minimal "host engine" that embeds furprt: it owns its Vulkan instance (with the
//! validation layer and synchronization validation), device, queue, gpu-allocator
//! `Allocator`, command buffers, fence and render target (`examples/common/host.rs`), and
//! draws a ground plane of its own. furprt adopts those objects (`Context::from_host`),
//! records its bake into the host's command buffer (`GpuBake::record_bake`), and draws a
//! furry patch into the host's dynamic rendering (`ShellRenderer::record_shells`) with the
//! host's view, projection, model transform and viewport. Two frames use two frames-in-flight
//! slots. Retired furprt objects go through `Deferred`, collected once the host's fence shows
//! the GPU is done. `examples/embed_mesh.rs` does the same with fur on the host's own mesh.
//!
//! `cargo run --release --example embed -- [OUT.png] [--reverse-z] [--msaa N]` writes the
//! frame (default `embed.png`), drawn with the host's reverse-Z and N samples when asked,
//! and exits 0 only if the validation layer reported nothing of warning level or above, furprt
//! left no allocation behind, and the host's own allocations were untouched.

#[path = "common/host.rs"]
mod host;

use anyhow::{bail, Context as _, Result};
use ash::vk;
use furprt::bake::gpu::GpuBake;
use furprt::bake::BakeDesc;
use furprt::fur::DensityVolume;
use furprt::gpu::barrier::Access;
use furprt::gpu::Deferred;
use furprt::light::Environment;
use furprt::render::shells::{FrameDesc, Mode, ShellRenderer, ShellRendererDesc};
use furprt::sh::Basis;
use glam::{Mat4, Vec3};
use host::{draw_plane, plane_pipeline, record_frame, Host, Target};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;

fn main() -> Result<()> {
    host::run_example("embed", "embed.png", run)
}

fn run(host: &Host, out: &str, conventions: host::Conventions) -> Result<()> {
    let device = &host.device;
    let target = Target::new(host, WIDTH, HEIGHT, conventions)?;
    let plane = plane_pipeline(device, conventions)?;
    // ---- furprt adopts the host's objects. ----
    // SAFETY: `ctx` is dropped below, before the host finishes.
    let ctx = unsafe { host.adopt() }?;
    let scene = host::small_fur_scene();
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene)?;
    let mut bake = GpuBake::new(&ctx, &vol, &desc, scene.bake.storage)?;
    let image = bake.image().context("bake image")?;
    let mut shells = ShellRenderer::new(
        &ctx,
        &ShellRendererDesc {
            volume: &vol,
            transfer_view: image.view,
            bands: desc.bands,
            // The host's attachments: its depth convention and sample count.
            target: conventions.target(),
            // The host draws texture mode only, so nothing is built for the others.
            modes: &[Mode::Texture],
            // Every shell in every frame: no levels of detail to build.
            lod_levels: 0,
            tint: None,
            tangents: None,
            compressed: None,
            // No fins: the host sees the patch from above.
            fin_slices: None,
            shell_bands: None,
            // Footprint-true filtering at any distance (docs/filtering.md).
            filter: furprt::render::Filter::Prefiltered,
            filter_every_frame: false,
            transfer_format: image.format,
        },
    )?;
    let env = Environment::from_desc(&scene.environment, None)?;
    let basis = Basis::new(desc.bands);
    let mut deferred = Deferred::new();

    // Frame 0 bakes in the host's command buffer, then both frames draw.
    let camera = furprt::render::camera::Camera {
        position: Vec3::new(0.0, -90.0, 70.0),
        target: Vec3::new(0.0, 0.0, 0.0),
        fov_deg: 45.0,
    };
    // The host places the patch: turned 30° about z and lifted onto the plane.
    let model = Mat4::from_translation(Vec3::new(5.0, 0.0, 0.5)) * Mat4::from_rotation_z(0.5);
    let half_extent = 0.5 * 32.0;
    for frame_index in 0..2u64 {
        let e = env
            .rotated(furprt::render::light_rotation(20.0 * frame_index as f64))
            .project(&basis, &desc.directions);
        let frame = FrameDesc {
            model,
            view: camera.view(),
            proj: conventions.proj(camera.proj(WIDTH as f32 / HEIGHT as f32)),
            viewport: Some(vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: WIDTH as f32,
                height: HEIGHT as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            }),
            half_extent,
            env: &e,
            // The host's exposure: furprt writes linear radiance (light / 4π × albedo).
            fur_colour: scene
                .render
                .fur_colour
                .map(|c| (c * scene.render.exposure) as f32),
            skin_colour: scene.render.skin_colour.map(|c| c as f32),
            mode: Mode::Texture,
            lod: 0,
            specular: None,
            fins: None,
            frame_slot: frame_index as usize % furprt::render::shells::FRAMES_IN_FLIGHT,
        };
        target.submit(host, &mut |cmd| {
            // SAFETY: `cmd` is the host's, recording, on the adopted queue's family.
            unsafe {
                if frame_index == 0 {
                    bake.record_bake(&ctx, cmd, Access::ShaderSampled)?;
                    shells.record_upload(&ctx, cmd)?;
                }
                let extent = vk::Extent2D {
                    width: WIDTH,
                    height: HEIGHT,
                };
                shells.record_prepare(&ctx, cmd, &frame, extent)?;
                record_frame(device, cmd, &target, |cmd| {
                    let view_proj = frame.proj * frame.view;
                    draw_plane(device, cmd, plane, view_proj, [WIDTH, HEIGHT], 200.0);
                    shells
                        .record_shells(&ctx, cmd, extent, &frame)
                        .map_err(anyhow::Error::from)
                })?;
            }
            Ok(())
        })?;
        // The fence waited: every submission up to this frame is complete.
        deferred.collect(&ctx, frame_index)?;
        if frame_index == 0 {
            // The bake has run: only its image is needed from now on.
            bake.release_working(&ctx)?;
        }
    }
    target.save(out)?;

    // furprt's objects retire through the deferred queue, after the last frame that used them.
    deferred.retire(1, bake);
    deferred.retire(1, shells);
    if deferred.collect(&ctx, 0).is_ok() && deferred.pending() != 2 {
        bail!("deferred destruction ran early");
    }
    deferred.collect(&ctx, 1)?;
    host::release(ctx)?;
    host::destroy_plane(device, plane)?;
    target.destroy(host)
}
