//! Shell rendering on the machine's Vulkan device (lavapipe in CI), validation on: golden
//! images, agreement of the two reconstruction modes, light direction and energy.

mod common;

use common::with_gpu;
use furprt::bake::{bake_cpu, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::render::{Frame, Mode, Offscreen, SceneView};
use furprt::scene::{Scene, Storage};
use furprt::sh::Basis;

const W: u32 = 160;
const H: u32 = 128;

/// A small scene (32×32×12, 4 bands, 128 directions), changed by `edit`.
fn small_scene(edit: impl FnOnce(&mut Scene)) -> Scene {
    let text = "[volume]\nwidth = 32\nheight = 32\nshells = 12\n[bake]\nbands = 4\ndirections = 128\n\
         [render]\nrepeat = 2.0\n[camera]\nposition = [0.0, -60.0, 45.0]\ntarget = [0.0, -8.0, 0.0]\n\
         [[layers]]\ncount = 1200\nbase_width = [0.3, 0.5]\nlength = [0.2, 0.5]\n\
         [[layers]]\ncount = 500\nbase_width = [0.7, 1.2]\nlength = [0.6, 1.0]\ntip_width = 0.2\n";
    let mut scene = Scene::from_toml(text, "small").unwrap();
    edit(&mut scene);
    scene.validate("small").unwrap();
    scene
}

/// Looks straight down at the patch (image x = world x, image up = world +y).
fn top_view(s: &mut Scene) {
    s.camera.position = [0.0, -0.01, 70.0];
    s.camera.target = [0.0, 0.0, 0.0];
}

fn cpu_transfer(scene: &Scene, vol: &DensityVolume) -> Transfer {
    bake_cpu(vol, &BakeDesc::from_scene(scene).unwrap(), &|_| {}).unwrap()
}

/// The SH coefficients of `env` for `scene`'s bake (its bands and directions).
fn env_coeffs(scene: &Scene, env: &Environment) -> Vec<f64> {
    let desc = BakeDesc::from_scene(scene).unwrap();
    env.project(&Basis::new(desc.bands), &desc.directions)
}

/// [`small_scene`] with its volume, CPU transfer and environment.
fn small_baked(edit: impl FnOnce(&mut Scene)) -> (Scene, DensityVolume, Transfer, Environment) {
    let scene = small_scene(edit);
    let vol = DensityVolume::from_scene(&scene);
    let t = cpu_transfer(&scene, &vol);
    let env = Environment::from_desc(&scene.environment, None).unwrap();
    (scene, vol, t, env)
}

/// Renders `scene` (with `vol`, `t`) in each of `modes` under `env`.
fn render(
    scene: &Scene,
    vol: &DensityVolume,
    t: &Transfer,
    env: &Environment,
    modes: &[Mode],
) -> Vec<Frame> {
    let e = env_coeffs(scene, env);
    let sv = SceneView::from_scene(scene);
    with_gpu(|ctx| {
        let mut off = Offscreen::new(ctx, vol, t, scene.bake.storage, W, H, modes).unwrap();
        let frames = modes
            .iter()
            .map(|m| {
                off.render(ctx, &sv.frame(&e, *m, W, H), true)
                    .unwrap()
                    .1
                    .unwrap()
            })
            .collect();
        off.destroy(ctx).unwrap();
        frames
    })
}

/// Two frames agree in every channel within the f16 noise of the lit array (it stores
/// light/4π with a 10-bit mantissa): 2⁻⁹ of `scale`, the brightest pixel, plus 1e-4.
fn assert_within_f16_noise(a: &Frame, b: &Frame, scale: f32, what: &str) {
    let diff = a
        .rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    eprintln!("{what}: max difference {diff:e} of max {scale}");
    assert!(
        diff <= 2f32.powi(-9) * scale + 1e-4,
        "{what}: {diff} vs {scale}"
    );
}

fn max_rgb(f: &Frame) -> f32 {
    f.rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .fold(0.0, f32::max)
}

/// The paper's per-fragment dot product and texture-space relighting agree within f16 noise:
/// the lit array stores light/4π in f16 (10-bit mantissa), so 2^-9 of the brightest pixel.
#[test]
fn fragment_and_texture_modes_agree() {
    for storage in [Storage::F16, Storage::F32] {
        let (scene, vol, t, env) = small_baked(|s| s.bake.storage = storage);
        let frames = render(&scene, &vol, &t, &env, &[Mode::Fragment, Mode::Texture]);
        let (a, b) = (&frames[0], &frames[1]);
        let scale = max_rgb(a);
        assert!(scale > 0.01, "the image is lit: {scale}");
        assert_within_f16_noise(a, b, scale, &format!("{storage:?}, fragment vs texture"));
    }
}

/// Every coefficient of every band count is summed: the shaders take the layer count
/// `ceil(K/4)` as a specialization constant, and a K-band render in either mode matches the
/// render of a 1-band transfer holding the CPU's light `Σ e_i t_i` (lit with `e = [1]`), for K
/// in 1, 9, 25 and 64 (1, 3, 7 and 16 layers), to the f16 noise of the lit array.
#[test]
fn every_band_count_sums_all_its_coefficients() {
    for bands in [1u32, 3, 5, 8] {
        let (scene, vol, t, env) = small_baked(|s| {
            s.bake.bands = bands;
            s.bake.storage = Storage::F32;
        });
        let frames = render(&scene, &vol, &t, &env, &[Mode::Fragment, Mode::Texture]);
        let light = t.light(&env_coeffs(&scene, &env));
        let one = Transfer::from_light(&vol, light);
        let sv = SceneView::from_scene(&scene);
        let want = with_gpu(|ctx| {
            let mut off =
                Offscreen::new(ctx, &vol, &one, Storage::F32, W, H, &[Mode::Texture]).unwrap();
            let f = off.render(ctx, &sv.frame(&[1.0], Mode::Texture, W, H), true);
            off.destroy(ctx).unwrap();
            f.unwrap().1.unwrap()
        });
        let scale = max_rgb(&want);
        assert!(scale > 0.01, "the image is lit: {scale}");
        for (mode, f) in [Mode::Fragment, Mode::Texture].iter().zip(&frames) {
            assert_within_f16_noise(f, &want, scale, &format!("{bands} bands, {mode:?}"));
        }
    }
}

/// A renderer builds only the modes it is asked for: without texture mode there is no lit
/// array (nor its pipeline), a frame in a mode not built is refused with a typed error that
/// names the modes built, and the modes built draw the same pixels as a renderer of all three
/// (the skin, drawn by the floor shader's skin path, included).
#[test]
fn only_the_modes_asked_for_are_built() {
    let (scene, vol, t, env) = small_baked(|_| {});
    let e = env_coeffs(&scene, &env);
    let sv = SceneView::from_scene(&scene);
    let all = render(&scene, &vol, &t, &env, &Mode::ALL);
    with_gpu(|ctx| {
        let storage = scene.bake.storage;
        let mut off = Offscreen::new(ctx, &vol, &t, storage, W, H, &[Mode::Fragment]).unwrap();
        let names = ctx.live_allocations();
        assert!(
            !names.iter().any(|n| n.contains("lit array")),
            "no lit array without texture mode: {names:?}"
        );
        let frag = off
            .render(ctx, &sv.frame(&e, Mode::Fragment, W, H), true)
            .unwrap()
            .1
            .unwrap();
        assert_eq!(frag, all[0], "fragment mode, alone and with the others");
        for mode in [Mode::Texture, Mode::Floor] {
            let err = off
                .render(ctx, &sv.frame(&e, mode, W, H), true)
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("FrameDesc::mode") && err.contains("fragment"),
                "{mode:?}: {err}"
            );
        }
        off.destroy(ctx).unwrap();
        let mut off = Offscreen::new(ctx, &vol, &t, storage, W, H, &[Mode::Texture]).unwrap();
        assert!(ctx
            .live_allocations()
            .iter()
            .any(|n| n.contains("lit array")));
        let tex = off.render(ctx, &sv.frame(&e, Mode::Texture, W, H), true);
        off.destroy(ctx).unwrap();
        assert_eq!(tex.unwrap().1.unwrap(), all[1], "texture mode");
        let none = Offscreen::new(ctx, &vol, &t, storage, W, H, &[]);
        assert!(none.is_err(), "a renderer of no mode is refused");
    });
}

/// A wall of fur along y through the patch's centre, lit by a lobe from +x and from −x, seen from
/// straight above: the brightness-weighted centroid moves toward the light.
#[test]
fn rotating_the_light_moves_the_brightness_toward_it() {
    let scene = small_scene(|s| {
        top_view(s);
        s.render.repeat = 1.0;
        s.environment.kind = furprt::scene::EnvironmentKind::Lobe;
        s.environment.sharpness = 4.0;
        s.render.skin_colour = [0.0; 3]; // only the fur's brightness counts
    });
    // Texels 29..32 and 0..3 lie at world x ∈ [−3, 3): the wall stands in the patch's middle.
    let mut vol = DensityVolume::filled(32, 32, 12, 1.0, 1.0, 0.0);
    for s in 0..12 {
        for y in 0..32 {
            for x in [29, 30, 31, 0, 1, 2] {
                let i = vol.index(x, y, s);
                vol.data[i] = 0.6;
            }
        }
    }
    let t = cpu_transfer(&scene, &vol);
    let centroid = |deg: f64| {
        let mut desc = scene.environment.clone();
        desc.rotation_deg = [0.0, deg, 0.0]; // R_y turns +z toward +x for positive angles
        let env = Environment::from_desc(&desc, None).unwrap();
        let f = &render(&scene, &vol, &t, &env, &[Mode::Texture])[0];
        let (mut sx, mut sl) = (0.0f64, 0.0f64);
        for y in 0..f.height {
            for x in 0..f.width {
                let i = ((y * f.width + x) * 4) as usize;
                let l = (f.rgba[i] + f.rgba[i + 1] + f.rgba[i + 2]) as f64;
                sx += l * x as f64;
                sl += l;
            }
        }
        sx / sl - f.width as f64 / 2.0
    };
    let (from_plus_x, from_minus_x) = (centroid(60.0), centroid(-60.0));
    eprintln!("centroid offset: light from +x {from_plus_x:.2} px, from −x {from_minus_x:.2} px");
    assert!(
        from_plus_x > from_minus_x + 1.0,
        "{from_plus_x} vs {from_minus_x}"
    );
    assert!(from_plus_x > 0.0 && from_minus_x < 0.0);
}

/// Constant light 1, no absorption: every voxel sees 4π, so an opaque top shell shows the fur
/// albedo exactly (colour = albedo · light/4π), in both modes.
#[test]
fn constant_light_reconstructs_the_white_furnace_value() {
    let scene = small_scene(|s| {
        top_view(s);
        s.environment.kind = furprt::scene::EnvironmentKind::Constant;
        s.bake.absorption = 0.0;
        s.bake.skin = furprt::scene::Skin::Transparent;
        s.bake.storage = Storage::F32;
    });
    let mut vol = DensityVolume::filled(32, 32, 12, 1.0, 1.0, 0.0);
    for v in &mut vol.data[11 * 32 * 32..] {
        *v = 1.0;
    }
    let t = cpu_transfer(&scene, &vol);
    let env = Environment::from_desc(&scene.environment, None).unwrap();
    let frames = render(&scene, &vol, &t, &env, &[Mode::Fragment, Mode::Texture]);
    let albedo = scene.render.fur_colour;
    for f in &frames {
        let i = (((H / 2) * W + W / 2) * 4) as usize;
        for (c, want) in albedo.iter().enumerate() {
            let got = f.rgba[i + c] as f64;
            // SH quadrature (Σ_{i>0} e_i t_i, ~1e-4) and f16 target rounding (2^-11).
            assert!(
                (got - want).abs() < 2e-3,
                "channel {c}: {got} vs albedo {want}"
            );
        }
    }
}

/// Golden image of a small scene in texture mode (tests/common/golden.rs has the metric;
/// blessing is explicit: `tools/bless.sh`).
#[test]
fn golden_small_scene_texture_mode() {
    let (scene, vol, t, env) = small_baked(|_| {});
    let frame = &render(&scene, &vol, &t, &env, &[Mode::Texture])[0];
    common::golden::check(
        "small_texture",
        &furprt::render::tonemap(frame, scene.render.exposure as f32),
    );
}

/// A probe, written by furprt as .hdr and .exr, loads back and lights the fur.
#[test]
fn generated_probe_round_trips_and_lights_the_fur() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = furprt::light::probe::generated_sky(64, 32);
    for ext in ["hdr", "exr"] {
        let p = dir.path().join(format!("sky.{ext}"));
        furprt::light::probe::write_rgb(&p, 64, 32, &rgb).unwrap();
        let probe = furprt::light::Probe::load(&p).unwrap();
        assert_eq!((probe.width, probe.height), (64, 32));
        let want = furprt::light::Probe::from_rgb(64, 32, &rgb, "mem").unwrap();
        for (a, b) in probe.data.iter().zip(&want.data) {
            assert!((a - b).abs() <= 0.01 * b.max(0.01), "{ext}: {a} vs {b}");
        }
    }
    let (scene, vol, t, env) = small_baked(|s| {
        s.environment.kind = furprt::scene::EnvironmentKind::Probe;
        s.environment.probe = dir.path().join("sky.exr").display().to_string();
    });
    let f = &render(&scene, &vol, &t, &env, &[Mode::Texture])[0];
    assert!(max_rgb(f) > 0.05);
}

/// A 10⁹ environment (the scene's largest intensity) saturates at the largest f16 instead of
/// overflowing to Inf in the RG16F lit array or the RGBA16F target: every pixel is finite in
/// every mode, and the brightest fur pixel is at the saturation value.
#[test]
fn extreme_light_saturates_without_inf() {
    let scene = small_scene(top_view);
    let vol = DensityVolume::from_scene(&scene);
    let t = cpu_transfer(&scene, &vol);
    let frames = render(&scene, &vol, &t, &Environment::Constant(1e9), &Mode::ALL);
    for (f, m) in frames.iter().zip(Mode::ALL) {
        assert!(f.rgba.iter().all(|v| v.is_finite()), "{m:?}: Inf or NaN");
        let peak = max_rgb(f);
        if m != Mode::Floor {
            assert!(peak > 1e4 && peak <= 65504.0, "{m:?}: peak {peak}");
        }
    }
}

/// The shell renderer refuses what it cannot record instead of panicking: a uniform slot past
/// `FRAMES_IN_FLIGHT` in `record_shells` (which used to index its descriptor sets with it) and
/// any frame after `destroy` (`record_prepare` used to index its freed uniform buffers).
#[test]
fn shell_renderer_refuses_bad_slots_and_use_after_destroy() {
    use ash::vk;
    use furprt::gpu::memory::ImageDesc;
    use furprt::render::{FrameDesc, ShellRenderer, ShellRendererDesc, FRAMES_IN_FLIGHT};
    let (scene, vol, _, env) = small_baked(|_| {});
    let e = env_coeffs(&scene, &env);
    let bands = scene.bake.bands as usize;
    let sv = SceneView::from_scene(&scene);
    with_gpu(|ctx| {
        let k = bands * bands;
        let transfer = ctx
            .create_image(&ImageDesc {
                name: "test transfer array",
                width: vol.width as u32,
                height: vol.height as u32,
                layers: (vol.shells * furprt::transfer::layers_per_shell(k)) as u32,
                levels: 1,
                format: vk::Format::R16G16B16A16_SFLOAT,
                usage: vk::ImageUsageFlags::SAMPLED,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
            })
            .unwrap();
        let mut shells = ShellRenderer::new(
            ctx,
            &ShellRendererDesc {
                volume: &vol,
                transfer_view: transfer.view,
                bands,
                target: furprt::gpu::graphics::TargetDesc::new(
                    furprt::render::COLOUR_FORMAT,
                    furprt::render::DEPTH_FORMAT,
                ),
                modes: &Mode::ALL,
                lod_levels: 0,
                tint: None,
                tangents: None,
                compressed: None,
                fin_slices: None,
                shell_bands: None,
                filter: furprt::render::Filter::Prefiltered,
                filter_every_frame: false,
                transfer_format: transfer.format,
            },
        )
        .unwrap();
        let extent = vk::Extent2D {
            width: W,
            height: H,
        };
        let bad = FrameDesc {
            frame_slot: FRAMES_IN_FLIGHT,
            ..sv.frame(&e, Mode::Texture, W, H)
        };
        // SAFETY: fresh command buffers; each call refuses before it records anything.
        let err = ctx
            .submit_and_wait("test", |cmd| unsafe {
                shells.record_shells(ctx, cmd, extent, &bad)
            })
            .unwrap_err()
            .to_string();
        assert!(err.contains("frame_slot"), "{err}");
        shells.destroy(ctx).unwrap();
        let good = sv.frame(&e, Mode::Texture, W, H);
        for record in [true, false] {
            let err = ctx
                .submit_and_wait("test", |cmd| unsafe {
                    if record {
                        shells.record_prepare(ctx, cmd, &good, extent)
                    } else {
                        shells.record_shells(ctx, cmd, extent, &good)
                    }
                })
                .unwrap_err()
                .to_string();
            assert!(err.contains("destroyed"), "{err}");
        }
        ctx.destroy_image(transfer).unwrap();
    });
}
