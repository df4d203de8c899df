//! Fins on the machine's Vulkan device (lavapipe in CI), validation on: what a fin draws
//! against the CPU's light and density of the voxels it shows, and no fin on face-on edges.

mod common;

use common::MeshShot;
use furprt::fur::DensityVolume;
use furprt::mesh::Mesh;
use furprt::render::camera::Camera;
use furprt::render::{Frame, MeshSurface, Mode, Surface};
use furprt::transfer::Transfer;
use glam::Vec3;

const S: usize = 8;
const SIZE: u32 = 60;
/// The fur's height in world units over the 8×8 plane.
const FUR: f32 = 4.0;

/// Shell s: density 0.1 + 0.05 s and light 1 + s everywhere in the tile.
fn shell_density(s: usize) -> f32 {
    0.1 + 0.05 * s as f32
}

fn shell_light(s: usize) -> f64 {
    1.0 + s as f64
}

fn volume() -> (DensityVolume, Transfer) {
    let mut vol = DensityVolume::filled(8, 8, S, 1.0, 0.5, 0.0);
    let plane = 64;
    let mut light = vec![0.0; vol.voxels()];
    for s in 0..S {
        vol.data[s * plane..(s + 1) * plane].fill(shell_density(s));
        light[s * plane..(s + 1) * plane].fill(shell_light(s));
    }
    let t = Transfer::from_light(&vol, light);
    (vol, t)
}

/// A camera 10⁶ units away looking along +y at height FUR/2, its view 5 units high: the plane
/// (z = 0) and every shell are edge-on, and the fins on the near and far edges and the
/// diagonal face it. Pixel rows sit at z = −0.5 + (r + ½)/12, never on a shell's plane.
fn edge_on() -> Camera {
    let d = 1e6f32;
    Camera {
        position: Vec3::new(0.0, -d, 0.5 * FUR),
        target: Vec3::new(0.0, 0.0, 0.5 * FUR),
        fov_deg: 2.0 * (2.5 / d).atan().to_degrees(),
    }
}

fn shoot(camera: &Camera, mode: Mode, fins: Option<f32>, mesh: &Mesh) -> Frame {
    shoot_at(camera, mode, fins, mesh, 0)
}

/// [`shoot`] at level of detail `lod`.
fn shoot_at(camera: &Camera, mode: Mode, fins: Option<f32>, mesh: &Mesh, lod: u32) -> Frame {
    shoot_with(camera, mode, fins, mesh, lod, false)
}

/// [`shoot_at`], with `filtered` the prefiltered shells even where the frame's pixels cover
/// less than a texel (`OffscreenOptions::filter_every_frame`).
fn shoot_with(
    camera: &Camera,
    mode: Mode,
    fins: Option<f32>,
    mesh: &Mesh,
    lod: u32,
    filtered: bool,
) -> Frame {
    let (vol, t) = volume();
    let surface = Surface::Mesh(MeshSurface {
        mesh,
        uv_repeat: [1.0, 1.0],
        fins: true,
        smooth_extrusion: true,
        maps: Default::default(),
        dynamics: None,
    });
    let shot = MeshShot {
        camera: *camera,
        mode,
        fur_height: FUR,
        colours: [[1.0; 3], [0.0; 3]],
        fins,
        lod,
    };
    let options = furprt::render::OffscreenOptions {
        lod_levels: lod,
        filter_every_frame: filtered,
        ..Default::default()
    };
    common::shoot_mesh_with(&vol, &t, surface, SIZE, &shot, options)
}

/// Seen edge-on, every pixel row at height z shows three fins (the near and far edges, the
/// diagonal) at opacity 1 (to 7e-6), each the voxels of shell s = floor(z / FUR · S): colour
/// L_s / 4π (floor: 1) and alpha α_s, so the pixel is c (1 − (1 − α)³), to f16 (three blends
/// and the stored density). Fragment mode, the lit atlas and the floor alike, drawn by the
/// level-zero shells (this view's pixels cover less than a texel) and by the prefiltered ones.
#[test]
fn a_fin_draws_the_light_and_density_of_the_voxels_it_shows() {
    let plane = Mesh::plane(4.0, 1).unwrap();
    for mode in Mode::ALL {
        let f = shoot_with(&edge_on(), mode, Some(0.3), &plane, 0, true);
        let (rows, worst) = edge_on_rows(&f, mode, 3, 0);
        eprintln!("{mode:?}, prefiltered shells: {rows} rows of fins, worst relative difference {worst:.1e}");
        assert_eq!(rows, 48);
        assert!(
            worst < 4.0 * 2f64.powi(-10),
            "{mode:?}, prefiltered: {worst}"
        );
        let f = shoot(&edge_on(), mode, Some(0.3), &plane);
        let (rows, worst) = edge_on_rows(&f, mode, 3, 0);
        eprintln!("{mode:?}: {rows} rows of fins, worst relative difference {worst:.1e}");
        assert_eq!(rows, 48);
        assert!(worst < 4.0 * 2f64.powi(-10), "{mode:?}: {worst}");
        // Without fins nothing shows edge-on: the check can fail.
        let bare = shoot(&edge_on(), mode, None, &plane);
        assert!(bare.rgba.chunks_exact(4).all(|p| p[0] == 0.0));
        // At level 1 each pair of shells shows its light shell, with its own density (in
        // the lit atlas too, which the level relights for those shells only).
        let f = shoot_at(&edge_on(), mode, Some(0.3), &plane, 1);
        let (rows, worst) = edge_on_rows(&f, mode, 3, 1);
        eprintln!("{mode:?}, level 1: {rows} rows of fins, worst relative difference {worst:.1e}");
        assert!(worst < 4.0 * 2f64.powi(-10), "{mode:?} level 1: {worst}");
    }
}

/// Seen from above, every edge is face-on (|eye · N| ≈ 1 > the fade): the fins collapse and
/// the image is the fins-off image, bit for bit; on the torus's silhouette they show.
#[test]
fn face_on_edges_get_no_fin_and_silhouettes_do() {
    let plane = Mesh::plane(4.0, 4).unwrap();
    let above = Camera {
        position: Vec3::new(0.0, -0.01, 30.0),
        target: Vec3::ZERO,
        fov_deg: 30.0,
    };
    for mode in [Mode::Fragment, Mode::Floor] {
        let on = shoot(&above, mode, Some(0.3), &plane);
        let off = shoot(&above, mode, None, &plane);
        assert!(on == off, "{mode:?}: fins drawn on face-on edges");
    }
    let torus = Mesh::torus(4.0, 1.6, 24, 12).unwrap();
    let side = Camera {
        position: Vec3::new(0.0, -30.0, 12.0),
        target: Vec3::ZERO,
        fov_deg: 40.0,
    };
    let on = shoot(&side, Mode::Floor, Some(0.3), &torus);
    let off = shoot(&side, Mode::Floor, None, &torus);
    let changed = on
        .rgba
        .chunks_exact(4)
        .zip(off.rgba.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count();
    eprintln!("torus: fins change {changed} of {} pixels", SIZE * SIZE);
    assert!(changed > 20, "{changed}");
}

/// The patch's fins on the tile of [`volume`] (8 × 8 texels of size 1, so the patch spans
/// [−4, 4]²), cut `slices` times per tile: drawn as a host draws the patch, validation on.
fn shoot_patch(camera: &Camera, mode: Mode, fins: Option<f32>, slices: u32, lod: u32) -> Frame {
    use furprt::render::{FrameDesc, Offscreen, OffscreenOptions};
    let (vol, t) = volume();
    common::with_gpu(|ctx| {
        let modes = [mode];
        let options = OffscreenOptions {
            fin_slices: Some(slices),
            lod_levels: lod,
            ..Default::default()
        };
        let storage = furprt::scene::Storage::F32;
        let size = [SIZE, SIZE];
        let mut off = Offscreen::new_surface(
            ctx,
            &vol,
            &t,
            storage,
            size,
            &modes,
            Surface::Patch,
            options,
        )
        .unwrap();
        let frame = FrameDesc {
            model: glam::Mat4::IDENTITY,
            view: camera.view(),
            proj: camera.proj(1.0),
            viewport: None,
            half_extent: 4.0,
            env: &[1.0],
            fur_colour: [1.0; 3],
            skin_colour: [0.0; 3],
            mode,
            lod,
            specular: None,
            fins,
            frame_slot: 0,
        };
        let f = off.render(ctx, &frame, true).unwrap().1.unwrap();
        off.destroy(ctx).unwrap();
        f
    })
}

/// The shell a fin shows at height z (world units) at level of detail `lod`: the light shell
/// of the group holding floor(z / FUR · S) (`lod.glsl`).
fn fin_shell(z: f64, lod: u32) -> usize {
    let s = (z / FUR as f64 * S as f64).floor() as usize;
    let k = 1usize << lod;
    let start = s / k * k;
    let end = (start + k).min(S);
    start + (end - start) / 2
}

/// Every pixel row of an edge-on frame against `c (1 − (1 − α)^n)`: `n` fins at opacity 1,
/// each the voxels of `fin_shell(z, lod)`. Returns the rows with fur and the worst relative
/// difference.
fn edge_on_rows(f: &Frame, mode: Mode, n: i32, lod: u32) -> (u32, f64) {
    let mut worst = 0.0f64;
    let mut rows = 0;
    for r in 0..SIZE {
        let z = -0.5 + (r as f64 + 0.5) / 12.0;
        let row = SIZE - 1 - r;
        let px = &f.rgba[(row * SIZE * 4) as usize..((row + 1) * SIZE * 4) as usize];
        let want = if (0.0..FUR as f64).contains(&z) {
            let s = fin_shell(z, lod);
            let c = match mode {
                Mode::Floor => 1.0,
                _ => shell_light(s) / (4.0 * std::f64::consts::PI),
            };
            rows += 1;
            c * (1.0 - (1.0 - shell_density(s) as f64).powi(n))
        } else {
            0.0
        };
        // The view (5 units wide) lies inside the patch ([−4, 4]).
        for p in px.chunks_exact(4) {
            worst = worst.max((p[0] as f64 - want).abs() / want.max(1e-3));
        }
    }
    (rows, worst)
}

/// The patch seen edge-on along +y, its fins cut twice per tile: every pixel row at height z
/// crosses the three fins on the lines y = −4, 0 and 4 (the near edge, the middle, the far
/// edge) at opacity 1, while the fins on x = const, the skin and the shells are edge-on. So
/// the pixel is `c (1 − (1 − α_s)³)` as on a mesh, in every mode; at level 1 the fin shows
/// each pair of shells' light shell, with its own density, in the lit texture too (the level
/// relights only those shells).
#[test]
fn the_patch_fins_draw_the_voxels_they_show() {
    for mode in Mode::ALL {
        for lod in [0, 1] {
            let f = shoot_patch(&edge_on(), mode, Some(0.3), 2, lod);
            let (rows, worst) = edge_on_rows(&f, mode, 3, lod);
            eprintln!("patch, {mode:?}, level {lod}: {rows} rows of fins, worst relative difference {worst:.1e}");
            assert_eq!(rows, 48);
            assert!(
                worst < 4.0 * 2f64.powi(-10),
                "{mode:?} level {lod}: {worst}"
            );
        }
        // One slice per tile: two fins (the edges) per row.
        let f = shoot_patch(&edge_on(), mode, Some(0.3), 1, 0);
        let (_, worst) = edge_on_rows(&f, mode, 2, 0);
        assert!(worst < 4.0 * 2f64.powi(-10), "{mode:?}, one slice: {worst}");
        let bare = shoot_patch(&edge_on(), mode, None, 2, 0);
        assert!(bare.rgba.chunks_exact(4).all(|p| p[0] == 0.0));
    }
}

/// From above every patch fin is face-on and collapses: the image is the fins-off image bit
/// for bit. At a grazing view the fins show.
#[test]
fn patch_fins_show_only_at_grazing_views() {
    let above = Camera {
        position: Vec3::new(0.0, -0.01, 30.0),
        target: Vec3::ZERO,
        fov_deg: 30.0,
    };
    for mode in Mode::ALL {
        let on = shoot_patch(&above, mode, Some(0.3), 8, 0);
        let off = shoot_patch(&above, mode, None, 8, 0);
        assert!(on == off, "{mode:?}: patch fins drawn face-on");
    }
    let grazing = Camera {
        position: Vec3::new(0.0, -40.0, 6.0),
        target: Vec3::new(0.0, 0.0, 1.0),
        fov_deg: 20.0,
    };
    let on = shoot_patch(&grazing, Mode::Texture, Some(0.3), 8, 0);
    let off = shoot_patch(&grazing, Mode::Texture, None, 8, 0);
    let changed = on
        .rgba
        .chunks_exact(4)
        .zip(off.rgba.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count();
    eprintln!(
        "patch at a grazing view: fins change {changed} of {} pixels",
        SIZE * SIZE
    );
    assert!(changed > 100, "{changed}");
}

/// A patch whose fins would pass the most segments a side is refused by name (a host's
/// `half_extent` is not bounded by a scene), and the renderer stays usable.
#[test]
fn a_patch_too_large_for_its_fins_is_refused() {
    use furprt::render::{FrameDesc, Offscreen, OffscreenOptions};
    let (vol, t) = volume();
    common::with_gpu(|ctx| {
        let options = OffscreenOptions {
            fin_slices: Some(8),
            ..Default::default()
        };
        let storage = furprt::scene::Storage::F32;
        let modes = [Mode::Floor];
        let mut off = Offscreen::new_surface(
            ctx,
            &vol,
            &t,
            storage,
            [8, 8],
            &modes,
            Surface::Patch,
            options,
        )
        .unwrap();
        let camera = edge_on();
        let frame = |half_extent: f32| FrameDesc {
            model: glam::Mat4::IDENTITY,
            view: camera.view(),
            proj: camera.proj(1.0),
            viewport: None,
            half_extent,
            env: &[1.0],
            fur_colour: [1.0; 3],
            skin_colour: [0.0; 3],
            mode: Mode::Floor,
            lod: 0,
            specular: None,
            fins: Some(0.3),
            frame_slot: 0,
        };
        // 8 × 8 texels of size 1, 8 slices: one segment per texel, 2 · half_extent a side.
        let err = off
            .render(ctx, &frame(3000.0), false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("FrameDesc::half_extent") && err.contains("4096"),
            "{err}"
        );
        off.render(ctx, &frame(4.0), false).unwrap();
        off.destroy(ctx).unwrap();
    });
}
