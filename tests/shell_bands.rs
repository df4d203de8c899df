//! Per-shell band counts (`transfer::ShellBands`) on the machine's Vulkan device (lavapipe in
//! CI), validation on: the patch drawn from the per-shell layout against the same renderer
//! drawing the CPU's truncation of the transfer in the plain layout, and the layers saved.

mod common;

use furprt::bake::{bake_cpu, BakeDesc};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::render::{lod, FrameDesc, Mode, Offscreen, OffscreenOptions, SceneView, Surface};
use furprt::scene::Storage;
use furprt::sh::Basis;
use furprt::transfer::ShellBands;

/// Shells at 4, 3, 2 and 1 bands (each count twice, so every layer count and offset occurs):
/// in fragment and texture mode, f32 and f16 storage, levels 0 and 2, with the patch's fins at
/// a grazing view, every pixel of the per-shell frame equals the truncated transfer's frame to
/// the target's f16 (f32 storage: the same numbers in another place, so the same light; f16: the
/// same rounding of the same values). The per-shell array holds 2 (4 + 3 + 1 + 1) = 18 layers
/// where the plain one holds 32.
#[test]
fn the_per_shell_layout_draws_the_truncated_transfer() {
    let mut scene = common::small_fur(16, 16, 8, 8);
    scene.bake.bands = 4;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let bands = ShellBands {
        bands: 4,
        per_shell: vec![4, 4, 3, 3, 2, 2, 1, 1],
    };
    assert_eq!(bands.total_layers(), 18);
    assert_eq!(
        furprt::transfer::TransferLayout::of(&t, Storage::F32).layers(),
        32
    );
    let truncated = bands.truncate(&t);
    let env = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::from_rotation_x(0.4),
    };
    let e = env.project(&Basis::new(4), &desc.directions);
    let mut sv = SceneView::from_scene(&scene);
    sv.fur_colour = [1.0; 3];
    // Low over the patch: the shells at a grazing angle, and the fins showing.
    sv.camera.position = glam::Vec3::new(0.0, -40.0, 9.0);
    sv.camera.target = glam::Vec3::new(0.0, 0.0, 2.0);
    let size = [40, 32];
    let shoot = |per_shell: Option<&ShellBands>, storage, level, mode| {
        let options = OffscreenOptions {
            lod_levels: lod::MAX_LEVELS,
            shell_bands: per_shell,
            fin_slices: Some(4),
            ..Default::default()
        };
        let transfer = if per_shell.is_some() { &t } else { &truncated };
        let f = FrameDesc {
            lod: level,
            fins: Some(0.3),
            ..sv.frame(&e, mode, size[0], size[1])
        };
        common::shoot_patch((&vol, transfer, storage), size, options, &f)
    };
    for (mode, storage, level) in [Mode::Fragment, Mode::Texture]
        .into_iter()
        .flat_map(|m| [Storage::F32, Storage::F16].map(|s| (m, s)))
        .flat_map(|(m, s)| [0, 2].map(|l| (m, s, l)))
    {
        let a = shoot(Some(&bands), storage, level, mode);
        let b = shoot(None, storage, level, mode);
        let lit = b.chunks_exact(4).filter(|p| p[0] > 0.0).count();
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / y.abs().max(1e-2))
            .fold(0.0f32, f32::max);
        println!("{mode:?}, {storage:?}, level {level}: per-shell against truncated, worst relative {worst:.1e} over {lit} lit pixels");
        assert!(lit > 200, "{lit}");
        assert!(
            worst <= 2.0 * 2f32.powi(-10),
            "{mode:?} {storage:?} level {level}: {worst}"
        );
    }
    // The plain transfer draws something else: the check can fail.
    let a = shoot(Some(&bands), Storage::F32, 0, Mode::Fragment);
    let options = OffscreenOptions {
        fin_slices: Some(4),
        ..Default::default()
    };
    let f = FrameDesc {
        fins: Some(0.3),
        ..sv.frame(&e, Mode::Fragment, size[0], size[1])
    };
    let plain = common::shoot_patch((&vol, &t, Storage::F32), size, options, &f);
    assert!(a != plain);
}

/// Counts that do not fit the transfer are refused by name, with nothing left allocated.
#[test]
fn counts_that_do_not_fit_are_refused() {
    let mut scene = common::small_fur(8, 8, 4, 8);
    scene.bake.bands = 2;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    for bad in [
        ShellBands {
            bands: 2,
            per_shell: vec![2, 2, 3, 1],
        },
        ShellBands {
            bands: 2,
            per_shell: vec![2, 2],
        },
    ] {
        common::with_gpu(|ctx| {
            let options = OffscreenOptions {
                shell_bands: Some(&bad),
                ..Default::default()
            };
            let modes = [Mode::Texture];
            let r = Offscreen::new_surface(
                ctx,
                &vol,
                &t,
                Storage::F16,
                [8, 8],
                &modes,
                Surface::Patch,
                options,
            );
            let err = r.err().expect("refused").to_string();
            assert!(err.contains("ShellBands"), "{err}");
        });
    }
}

/// `ShellBands::choose` on the default fur's tile under Green's light, 5 bands: within its
/// tolerance of the full bands' light, and fewer layers than 5 bands everywhere.
#[test]
fn the_choice_saves_layers_on_fur() {
    let mut scene = common::small_fur(16, 16, 16, 8);
    scene.bake.bands = 5;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let env = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::IDENTITY,
    };
    let e = env.project(&Basis::new(5), &desc.directions);
    let full = t.light(&e);
    for tol in [0.01, 0.05] {
        let b = ShellBands::choose(&t, &e, tol);
        let l = b.truncate(&t).light(&e);
        let rel = furprt::accuracy::rel_rmse(&l, &full);
        println!(
            "tolerance {tol}: {:.1} values per voxel instead of 28, {:?}, light within {rel:.4}",
            b.values_per_voxel(),
            b.per_shell
        );
        assert!(rel <= tol);
        assert!(b.total_layers() < 16 * 7);
    }
}
