//! Shell level of detail on the machine's Vulkan device (lavapipe in CI), validation on: the
//! transmittance through the fur at every level against the CPU's exact product of (1 − α)
//! along the column, the full count unchanged bit for bit, and the refusals.

mod common;

use common::with_gpu;
use furprt::fur::DensityVolume;
use furprt::render::{lod, FrameDesc, Mode, Offscreen, SceneView, Surface};
use furprt::scene::{Scene, Storage};
use furprt::transfer::Transfer;

/// A scene over `vol`'s tile, `repeat` tiles across, seen from straight above by a camera
/// `distance` away whose view is `view` world units high at the skin, with black fur over
/// white skin: a pixel is then the transmittance Π (1 − α) along its ray, times 1.
fn top_down(vol: &DensityVolume, repeat: f64, distance: f64, view: f64) -> Scene {
    let mut s = Scene::default();
    s.volume.width = vol.width as u32;
    s.volume.height = vol.height as u32;
    s.volume.shells = vol.shells as u32;
    s.volume.texel_size = vol.texel_size;
    s.volume.shell_spacing = vol.shell_spacing;
    s.render.repeat = repeat;
    s.render.fur_colour = [0.0; 3];
    s.render.skin_colour = [1.0; 3];
    s.camera.position = [0.0, -1e-6 * distance, distance];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.fov_deg = 2.0 * (0.5 * view / distance).atan().to_degrees();
    s
}

/// The frames of `vol` (lit by a 1-band transfer of `light`) at every level 0..=3, in `mode`,
/// from a renderer built with all levels; and the level-0 frame of a renderer built with none.
fn frames_by_level(
    scene: &Scene,
    vol: &DensityVolume,
    light: Vec<f64>,
    mode: Mode,
    [w, h]: [u32; 2],
) -> (Vec<Vec<f32>>, Vec<f32>) {
    let t = Transfer::from_light(vol, light);
    let sv = SceneView::from_scene(scene);
    let e = [1.0];
    with_gpu(|ctx| {
        let size = [w, h];
        let modes = [mode];
        let mut all = Offscreen::new_surface(
            ctx,
            vol,
            &t,
            Storage::F32,
            size,
            &modes,
            Surface::Patch,
            furprt::render::OffscreenOptions {
                lod_levels: lod::MAX_LEVELS,
                tint: None,
                tangents: None,
                compressed: None,
                ..Default::default()
            },
        )
        .unwrap();
        let levels = (0..=lod::MAX_LEVELS)
            .map(|l| {
                let f = FrameDesc {
                    lod: l,
                    ..sv.frame(&e, mode, w, h)
                };
                all.render(ctx, &f, true).unwrap().1.unwrap().rgba
            })
            .collect();
        // A frame at a level the renderer was not built with is refused, by name.
        let f = FrameDesc {
            lod: lod::MAX_LEVELS + 1,
            ..sv.frame(&e, mode, w, h)
        };
        let err = all.render(ctx, &f, false).unwrap_err().to_string();
        assert!(
            err.contains("FrameDesc::lod") && err.contains("0 ..= 3"),
            "{err}"
        );
        all.destroy(ctx).unwrap();
        let mut none = Offscreen::new(ctx, vol, &t, Storage::F32, w, h, &modes).unwrap();
        let plain = none
            .render(ctx, &sv.frame(&e, mode, w, h), true)
            .unwrap()
            .1
            .unwrap()
            .rgba;
        none.destroy(ctx).unwrap();
        (levels, plain)
    })
}

/// The red channel of every pixel.
fn red(rgba: &[f32]) -> Vec<f32> {
    rgba.iter().step_by(4).copied().collect()
}

/// The most a pixel may lose to the RGBA16F target after `blends` blends over `t`: llvmpipe
/// rounds f16 stores toward zero, one ulp (2⁻¹⁰ relative at most) per blend.
fn f16_budget(blends: u32, t: f64) -> f64 {
    (blends + 1) as f64 * 2f64.powi(-10) * t + 1e-4
}

/// Density constant over each shell and rising with height: every ray crosses every shell
/// once, so each pixel is the closed form Π_s (1 − α_s), at 32, 16, 8 and 4 shells alike (to
/// the f16 of the target and the combined opacities).
#[test]
fn every_level_keeps_the_closed_form_transmittance() {
    let mut vol = DensityVolume::filled(8, 8, 32, 1.0, 0.5, 0.0);
    let plane = 64;
    for s in 0..32 {
        let a = 0.02 + 0.04 * s as f32 / 31.0;
        vol.data[s * plane..(s + 1) * plane].fill(a);
    }
    let exact: f64 = (0..32).map(|s| 1.0 - vol.data[s * plane] as f64).product();
    // A patch wider than the view: every pixel sees fur.
    let scene = top_down(&vol, 8.0, 120.0, 40.0);
    let light = vec![1.0; vol.voxels()];
    let (levels, _) = frames_by_level(&scene, &vol, light, Mode::Floor, [48, 48]);
    for (l, f) in levels.iter().enumerate() {
        let n = lod::shells_at(l as u32, 32);
        let worst = red(f)
            .iter()
            .map(|p| (*p as f64 - exact).abs())
            .fold(0.0, f64::max);
        eprintln!("level {l} ({n} shells): exact {exact:.5}, worst difference {worst:.1e}");
        assert!(worst <= f16_budget(n, exact), "level {l}: {worst}");
    }
}

/// The default fur, seen so that every pixel's ray runs down one texel's column (a 32×32
/// image of one 32×32 tile from 10⁶ units away): the pixels' transmittances are the tile's
/// column products Π (1 − α), computed on the CPU from the volume, at 32, 16, 8 and 4 shells
/// alike. Compared as sorted lists, so no pixel-to-texel map is assumed.
#[test]
fn every_level_keeps_every_columns_transmittance() {
    let scene = common::small_fur(32, 32, 32, 4);
    let vol = DensityVolume::from_scene(&scene);
    let plane = vol.width * vol.height;
    let mut exact: Vec<f64> = (0..plane)
        .map(|t| {
            (0..vol.shells)
                .map(|s| 1.0 - vol.data[s * plane + t] as f64)
                .product::<f64>()
        })
        .collect();
    exact.sort_by(f64::total_cmp);
    let view = vol.texel_size * vol.width as f64;
    let scene = top_down(&vol, 1.0, 1e6, view);
    let light = vec![1.0; vol.voxels()];
    let (levels, _) = frames_by_level(&scene, &vol, light, Mode::Floor, [32, 32]);
    for (l, f) in levels.iter().enumerate() {
        let n = lod::shells_at(l as u32, 32);
        let mut px: Vec<f64> = red(f).iter().map(|p| *p as f64).collect();
        px.sort_by(f64::total_cmp);
        let (worst, at) = px
            .iter()
            .zip(&exact)
            .map(|(p, e)| ((p - e).abs() - f16_budget(n, *e), *e))
            .fold((f64::MIN, 0.0), |a, b| if b.0 > a.0 { b } else { a });
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        eprintln!(
            "level {l} ({n} shells): mean transmittance {:.4} vs exact {:.4}; worst excess over the f16 budget {worst:.1e} (at {at:.3})",
            mean(&px),
            mean(&exact)
        );
        assert!(worst <= 0.0, "level {l}: {worst} over the budget at {at}");
    }
}

/// Level 0 of a renderer built with every level draws exactly what a renderer without levels
/// draws, in every mode.
#[test]
fn the_full_count_is_todays_image_bit_for_bit() {
    let scene = common::small_fur(16, 16, 12, 4);
    let vol = DensityVolume::from_scene(&scene);
    let light: Vec<f64> = (0..vol.voxels()).map(|i| 0.5 + (i % 7) as f64).collect();
    for mode in Mode::ALL {
        let scene = top_down(&vol, 4.0, 120.0, 40.0);
        let (levels, plain) = frames_by_level(&scene, &vol, light.clone(), mode, [64, 48]);
        assert!(
            levels[0] == plain,
            "{mode:?}: level 0 differs from no levels"
        );
        assert!(levels[1] != plain, "{mode:?}: level 1 draws the same image");
    }
}

/// At every level texture mode relights only the shells the level reads (the light shells):
/// its frame equals fragment mode's, which reads the transfer itself, on the patch and on a
/// plane mesh, for a light that differs on every shell (1 + s) under white fur. Each frame is
/// the first of a new renderer, so no earlier frame's light can stand in for a missing one.
#[test]
fn texture_mode_relights_the_shells_a_level_reads() {
    use furprt::mesh::Mesh;
    use furprt::render::{MeshFrameDesc, MeshSurface};
    let vol = DensityVolume::filled(8, 8, 12, 1.0, 1.0, 0.15);
    let plane = vol.width * vol.height;
    let light: Vec<f64> = (0..vol.voxels())
        .map(|i| 1.0 + (i / plane) as f64)
        .collect();
    let t = Transfer::from_light(&vol, light);
    let mut scene = Scene::default();
    scene.render.fur_colour = [1.0; 3];
    scene.render.skin_colour = [0.0; 3];
    let sv = SceneView::from_scene(&scene);
    let quad = Mesh::plane(sv.half_extent, 2).unwrap();
    let size = [48, 40];
    let shoot = |on_mesh: bool, mode: Mode, level: u32| {
        with_gpu(|ctx| {
            let surface = if on_mesh {
                Surface::Mesh(MeshSurface {
                    mesh: &quad,
                    uv_repeat: [scene.render.repeat as f32; 2],
                    fins: false,
                    smooth_extrusion: true,
                    maps: Default::default(),
                    dynamics: None,
                })
            } else {
                Surface::Patch
            };
            let options = furprt::render::OffscreenOptions {
                lod_levels: lod::MAX_LEVELS,
                tint: None,
                tangents: None,
                compressed: None,
                ..Default::default()
            };
            let mut off = Offscreen::new_surface(
                ctx,
                &vol,
                &t,
                Storage::F32,
                size,
                &[mode],
                surface,
                options,
            )
            .unwrap();
            let frame = if on_mesh {
                let f = MeshFrameDesc {
                    model: glam::Mat4::IDENTITY,
                    view: sv.camera.view(),
                    proj: sv.camera.proj(size[0] as f32 / size[1] as f32),
                    viewport: None,
                    mesh: off.mesh_buffers().unwrap(),
                    fur_height: (vol.shells as f64 * vol.shell_spacing) as f32,
                    env: &[1.0],
                    fur_colour: sv.fur_colour,
                    skin_colour: sv.skin_colour,
                    mode,
                    lod: level,
                    fins: None,
                    specular: None,
                    frame_slot: 0,
                    dynamics: None,
                };
                off.render_mesh(ctx, &f, true)
            } else {
                let f = FrameDesc {
                    lod: level,
                    ..sv.frame(&[1.0], mode, size[0], size[1])
                };
                off.render(ctx, &f, true)
            };
            off.destroy(ctx).unwrap();
            frame.unwrap().1.unwrap().rgba
        })
    };
    for on_mesh in [false, true] {
        for level in 1..=lod::MAX_LEVELS {
            let (a, b) = (
                shoot(on_mesh, Mode::Texture, level),
                shoot(on_mesh, Mode::Fragment, level),
            );
            let worst = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs() / y.abs().max(1e-2))
                .fold(0.0f32, f32::max);
            let lit = b.iter().step_by(4).filter(|v| **v > 0.05).count();
            println!(
                "level {level} ({}): texture against fragment, worst relative {worst:.1e}",
                if on_mesh { "plane" } else { "patch" }
            );
            assert!(lit > a.len() / 8, "the fur is lit");
            assert!(worst < 4.0 * 2f32.powi(-10), "level {level}: {worst}");
        }
    }
}
