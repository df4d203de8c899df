//! Per-hair colour variation on the machine's Vulkan device (lavapipe in CI), validation on:
//! the GLSL tint against its Rust twin (`fur::tint::apply`) on the patch and on a mesh, and a
//! scene's seeded variation changing the image.

mod common;

use common::{shoot_mesh_with, with_gpu, MeshShot};
use furprt::fur::{tint, DensityVolume, TintVolume};
use furprt::mesh::Mesh;
use furprt::render::camera::Camera;
use furprt::render::{Frame, MeshSurface, Mode, Offscreen, OffscreenOptions, SceneView, Surface};
use furprt::scene::{Scene, Storage};
use furprt::transfer::Transfer;
use glam::Vec3;

const SIZE: u32 = 48;
const ALBEDO: [f32; 3] = [0.85, 0.6, 0.36];
/// One tint for every voxel: the image is then the untinted one of the albedo `apply` gives.
const TINT: [f32; 2] = [1.25, 0.6];

fn small() -> (Scene, DensityVolume) {
    let scene = common::small_fur(16, 16, 8, 8);
    let vol = DensityVolume::from_scene(&scene);
    (scene, vol)
}

fn uniform(vol: &DensityVolume) -> TintVolume {
    TintVolume {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        data: vec![TINT; vol.voxels()],
    }
}

fn patch(scene: &Scene, vol: &DensityVolume, tint: Option<&TintVolume>, albedo: [f32; 3]) -> Frame {
    let t = Transfer::from_light(vol, vec![1.0; vol.voxels()]);
    let mut sv = SceneView::from_scene(scene);
    sv.fur_colour = albedo;
    sv.skin_colour = [0.0; 3];
    with_gpu(|ctx| {
        let options = OffscreenOptions {
            lod_levels: 0,
            tint,
            tangents: None,
            compressed: None,
            ..Default::default()
        };
        let mut off = Offscreen::new_surface(
            ctx,
            vol,
            &t,
            Storage::F32,
            [SIZE, SIZE],
            &[Mode::Fragment],
            Surface::Patch,
            options,
        )
        .unwrap();
        let f = off.render(ctx, &sv.frame(&[1.0], Mode::Fragment, SIZE, SIZE), true);
        off.destroy(ctx).unwrap();
        f.unwrap().1.unwrap()
    })
}

fn worst_relative(a: &Frame, b: &Frame) -> f32 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| (x - y).abs() / y.abs().max(1e-2))
        .fold(0.0, f32::max)
}

/// Tinted albedo a on the GPU equals the untinted albedo `apply(t, a)`, to the f16 of the
/// target: the patch and a mesh.
#[test]
fn the_gpu_tint_is_the_rust_tint() {
    let (scene, vol) = small();
    let tv = uniform(&vol);
    let want = tint::apply(TINT, ALBEDO);
    let tinted = patch(&scene, &vol, Some(&tv), ALBEDO);
    let plain = patch(&scene, &vol, None, want);
    let worst = worst_relative(&tinted, &plain);
    eprintln!("patch: tinted {ALBEDO:?} vs plain {want:?}: worst relative {worst:.1e}");
    assert!(worst < 4e-3, "{worst}");
    assert!(worst_relative(&patch(&scene, &vol, None, ALBEDO), &plain) > 0.1);

    let mesh = Mesh::plane(10.0, 2).unwrap();
    let t = Transfer::from_light(&vol, vec![1.0; vol.voxels()]);
    let shoot = |tint: Option<&TintVolume>, albedo: [f32; 3]| {
        let surface = Surface::Mesh(MeshSurface {
            mesh: &mesh,
            uv_repeat: [2.0, 2.0],
            fins: false,
            smooth_extrusion: true,
            maps: Default::default(),
            dynamics: None,
        });
        let shot = MeshShot {
            camera: Camera {
                position: Vec3::new(0.0, -12.0, 18.0),
                target: Vec3::ZERO,
                fov_deg: 40.0,
            },
            mode: Mode::Floor,
            fur_height: 2.0,
            colours: [albedo, [0.0; 3]],
            fins: None,
            lod: 0,
        };
        let options = OffscreenOptions {
            lod_levels: 0,
            tint,
            tangents: None,
            compressed: None,
            ..Default::default()
        };
        shoot_mesh_with(&vol, &t, surface, SIZE, &shot, options)
    };
    let worst = worst_relative(&shoot(Some(&tv), ALBEDO), &shoot(None, want));
    eprintln!("mesh: worst relative {worst:.1e}");
    assert!(worst < 4e-3, "{worst}");
}

/// A scene's seeded variation changes the image, and the same seed gives the same bytes.
#[test]
fn a_scenes_variation_changes_the_image_reproducibly() {
    let (mut scene, vol) = small();
    assert!(TintVolume::from_scene(&scene, &vol).is_none());
    scene.render.value_jitter = 0.4;
    scene.render.hue_jitter_deg = 40.0;
    let tv = TintVolume::from_scene(&scene, &vol).unwrap();
    let a = patch(&scene, &vol, Some(&tv), ALBEDO);
    let b = patch(&scene, &vol, Some(&tv), ALBEDO);
    let plain = patch(&scene, &vol, None, ALBEDO);
    assert!(a == b, "the same tint draws the same image");
    let changed = a
        .rgba
        .iter()
        .zip(&plain.rgba)
        .filter(|(x, y)| x != y)
        .count();
    eprintln!("variation changes {changed} of {} channels", a.rgba.len());
    assert!(changed > 200, "{changed}");
}
