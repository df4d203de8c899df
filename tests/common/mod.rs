//! The GPU test harness shared by the Vulkan tests: a validated context, failing on any
//! validation message (also those sent while the context is destroyed) and on live
//! allocations at teardown.

#[allow(dead_code)] // not every test binary compares golden images
pub mod golden;
#[allow(dead_code)] // only the mesh tests build these
pub mod meshes;
#[allow(dead_code)] // only the window tests start a display
pub mod xvfb;

use furprt::gpu::{Context, ContextDesc};

#[allow(dead_code)] // not every test binary that shares this module touches the GPU
pub fn with_gpu<T>(f: impl FnOnce(&Context) -> T) -> T {
    with_gpu_cache(None, f)
}

/// [`with_gpu`] with a pipeline cache seeded with `cache` (`ContextDesc::pipeline_cache`).
#[allow(dead_code)]
pub fn with_gpu_cache<T>(cache: Option<Vec<u8>>, f: impl FnOnce(&Context) -> T) -> T {
    let ctx = Context::new(&ContextDesc {
        validation: true,
        device_name: None,
        pipeline_cache: cache,
    })
    .unwrap_or_else(|e| panic!("a Vulkan device with validation (run tools/setup.sh): {e}"));
    let canary = ctx.canary();
    let out = f(&ctx);
    let live = ctx.live_allocations();
    assert!(live.is_empty(), "live allocations at teardown: {live:?}");
    drop(ctx);
    let messages = std::mem::take(&mut *canary.lock().unwrap());
    assert!(
        messages.is_empty(),
        "validation messages:\n{}",
        messages.join("\n")
    );
    out
}

/// The default scene's fur on a smaller tile: `width × height × shells` voxels with every
/// layer's hair count divided by `divisor` (so small tiles keep a fur-like density).
#[allow(dead_code)]
pub fn small_fur(width: u32, height: u32, shells: u32, divisor: u32) -> furprt::Scene {
    let mut scene = furprt::Scene::default();
    scene.volume.width = width;
    scene.volume.height = height;
    scene.volume.shells = shells;
    for l in &mut scene.layers {
        l.count /= divisor;
    }
    scene
}

/// One frame of fur on a mesh, as a host draws it: identity model, `camera` (square image),
/// environment `[1]` (for 1-band transfers), no level of detail.
#[allow(dead_code)]
pub struct MeshShot {
    pub camera: furprt::render::Camera,
    pub mode: furprt::render::Mode,
    pub fur_height: f32,
    /// Fur and skin colour.
    pub colours: [[f32; 3]; 2],
    pub fins: Option<f32>,
    /// The level of detail (needs `options.lod_levels` at least this).
    pub lod: u32,
}

/// Renders `shot` of `surface` over `vol` and `t` (f32 storage) at `size × size`, validation
/// on, and frees everything.
#[allow(dead_code)]
pub fn shoot_mesh(
    vol: &furprt::fur::DensityVolume,
    t: &furprt::transfer::Transfer,
    surface: furprt::render::Surface<'_>,
    size: u32,
    shot: &MeshShot,
) -> furprt::render::Frame {
    shoot_mesh_with(vol, t, surface, size, shot, Default::default())
}

/// [`shoot_mesh`] with Offscreen `options` (a tint, levels of detail).
#[allow(dead_code)]
pub fn shoot_mesh_with(
    vol: &furprt::fur::DensityVolume,
    t: &furprt::transfer::Transfer,
    surface: furprt::render::Surface<'_>,
    size: u32,
    shot: &MeshShot,
    options: furprt::render::OffscreenOptions<'_>,
) -> furprt::render::Frame {
    use furprt::render::{MeshFrameDesc, Offscreen};
    with_gpu(|ctx| {
        let mode = [shot.mode];
        let storage = furprt::scene::Storage::F32;
        let mut off =
            Offscreen::new_surface(ctx, vol, t, storage, [size, size], &mode, surface, options)
                .unwrap();
        let frame = MeshFrameDesc {
            model: glam::Mat4::IDENTITY,
            view: shot.camera.view(),
            proj: shot.camera.proj(1.0),
            viewport: None,
            mesh: off.mesh_buffers().unwrap(),
            fur_height: shot.fur_height,
            env: &[1.0],
            fur_colour: shot.colours[0],
            skin_colour: shot.colours[1],
            mode: shot.mode,
            lod: shot.lod,
            fins: shot.fins,
            specular: None,
            frame_slot: 0,
            dynamics: None,
        };
        let f = off.render_mesh(ctx, &frame, true).unwrap().1.unwrap();
        off.destroy(ctx).unwrap();
        f
    })
}

/// One frame of the patch from an Offscreen of `vol` and `t` (in `storage`) built with
/// `options` for `frame.mode`, validation on, everything freed: its RGBA.
#[allow(dead_code)]
pub fn shoot_patch(
    (vol, t, storage): (
        &furprt::fur::DensityVolume,
        &furprt::transfer::Transfer,
        furprt::scene::Storage,
    ),
    size: [u32; 2],
    options: furprt::render::OffscreenOptions<'_>,
    frame: &furprt::render::FrameDesc<'_>,
) -> Vec<f32> {
    use furprt::render::{Offscreen, Surface};
    with_gpu(|ctx| {
        let modes = [frame.mode];
        let mut off =
            Offscreen::new_surface(ctx, vol, t, storage, size, &modes, Surface::Patch, options)
                .unwrap();
        let f = off.render(ctx, frame, true);
        off.destroy(ctx).unwrap();
        f.unwrap().1.unwrap().rgba
    })
}

/// A small deterministic generator (xorshift) for the tests' frames, coefficients and
/// weights: no dependency, the same numbers everywhere.
#[allow(dead_code)]
pub struct Xs(pub u64);

#[allow(dead_code)]
impl Xs {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// `furprt ARGS` in `dir` with its own bake cache, on the X display `display` (none: no
/// display; never Wayland).
#[allow(dead_code)] // only the command-line tests run furprt
pub fn furprt_command(
    dir: &std::path::Path,
    args: &[&str],
    display: Option<&str>,
) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_furprt"));
    c.args(args)
        .current_dir(dir)
        .env("FURPRT_CACHE", dir.join("cache"))
        .env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => c.env("DISPLAY", d),
        None => c.env_remove("DISPLAY"),
    };
    c
}

/// [`furprt_command`] with `--validate`, which must succeed without a validation message; its
/// standard error.
#[allow(dead_code)] // only the command-line tests run furprt
pub fn furprt_ok(dir: &std::path::Path, args: &[&str], display: Option<&str>) -> String {
    let o = furprt_command(dir, args, display)
        .arg("--validate")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}:\n{err}");
    assert!(!err.contains("validation"), "{args:?}:\n{err}");
    err
}
