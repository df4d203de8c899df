//! Clustered PCA of the transfer on the CPU (`furprt::compress`), measured where it matters:
//! the voxel light under Green's light against the ground truth (the exact march over 16384
//! directions, no SH; `accuracy::ground_truth_lights`), on a small tile of the default fur.
//! Printed with `--nocapture` (docs/compression.md).

mod common;

use furprt::accuracy::{ground_truth_lights, rel_rmse};
use furprt::bake::{bake_cpu, BakeDesc};
use furprt::compress::{compress, CpcaDesc};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::sh::Basis;

/// Eight bands compressed to at most 25 values per voxel (24 weights and a cluster id) light
/// the fur closer to the ground truth than the paper's 5 bands (25 coefficients); more
/// weights, less error; and the 8 bands themselves bound it from below.
#[test]
fn eight_bands_in_25_values_beat_five_bands() {
    let mut scene = common::small_fur(24, 24, 16, 7);
    let vol = DensityVolume::from_scene(&scene);
    let env = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::IDENTITY,
    };
    let march = BakeDesc::from_scene(&scene).unwrap().march;
    let truth = ground_truth_lights(&vol, &march, &[("green".into(), env.clone())]).remove(0);
    let mut plain = vec![];
    let mut eight = None;
    for bands in [5usize, 8] {
        scene.bake.bands = bands as u32;
        let desc = BakeDesc::from_scene(&scene).unwrap();
        let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
        let e = env.project(&Basis::new(bands), &desc.directions);
        let err = rel_rmse(&t.light(&e), &truth);
        println!(
            "{bands} bands, {} values per voxel: light rel. RMSE {:.4}",
            bands * bands,
            err
        );
        plain.push(err);
        if bands == 8 {
            eight = Some((t, e));
        }
    }
    let (t, e) = eight.unwrap();
    let mut last = f64::INFINITY;
    let mut at_25 = f64::NAN;
    for (clusters, weights) in [(16, 4), (16, 8), (16, 16), (16, 24)] {
        let c = compress(
            &t,
            &CpcaDesc {
                clusters,
                weights,
                iterations: 20,
                refine: 0,
                seed: 1,
            },
        )
        .unwrap();
        let err = rel_rmse(&c.light(&e), &truth);
        println!(
            "8 bands, CPCA {clusters} clusters × {weights} weights, {} values per voxel: light rel. RMSE {err:.4}",
            c.values_per_voxel()
        );
        assert!(err <= last * (1.0 + 1e-9), "more weights, less error");
        assert!(err >= plain[1] * (1.0 - 1e-6), "the 8 bands bound it");
        last = err;
        if c.values_per_voxel() <= 25 {
            at_25 = err;
        }
    }
    assert!(at_25 < plain[0], "{at_25} against 5 bands' {}", plain[0]);
}

/// The GPU's reconstruction against the CPU's: a renderer of the compressed form draws what a
/// renderer of the CPU reconstruction draws, in texture mode (per voxel the cluster's
/// projections dotted with the stored id and weights; to the lit array's f16) and in fragment
/// mode (four texels lit and blended per fragment, against the bilinear filter of the
/// reconstructed coefficients); at two levels of detail and in f16 and f32 storage.
#[test]
fn the_gpu_relights_the_compressed_transfer_as_the_cpu_reconstructs_it() {
    use furprt::render::{lod, FrameDesc, Mode, OffscreenOptions, SceneView};
    use furprt::scene::Storage;
    let mut scene = common::small_fur(16, 16, 8, 8);
    scene.bake.bands = 4;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let c = compress(
        &t,
        &CpcaDesc {
            clusters: 5,
            weights: 6,
            iterations: 20,
            refine: 0,
            seed: 3,
        },
    )
    .unwrap();
    let r = c.reconstruct();
    let env = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::from_rotation_x(0.4),
    };
    let e = env.project(&Basis::new(4), &desc.directions);
    let mut sv = SceneView::from_scene(&scene);
    sv.fur_colour = [1.0; 3];
    let size = [40, 32];
    let shoot = |compressed: Option<&furprt::compress::Compressed>, storage, level, mode| {
        // Unfiltered: cluster ids have no mips, so a minified fragment-mode frame of the
        // compressed form is lit from level 0 while the reconstruction's would be prefiltered
        // (docs/filtering.md); this compares the relighting alone.
        let options = OffscreenOptions {
            lod_levels: lod::MAX_LEVELS,
            compressed,
            filter: furprt::render::Filter::None,
            ..Default::default()
        };
        let transfer = if compressed.is_some() { &t } else { &r };
        let f = FrameDesc {
            lod: level,
            ..sv.frame(&e, mode, size[0], size[1])
        };
        common::shoot_patch((&vol, transfer, storage), size, options, &f)
    };
    for (mode, storage, level) in [Mode::Texture, Mode::Fragment]
        .into_iter()
        .flat_map(|m| [Storage::F32, Storage::F16].map(|s| (m, s)))
        .flat_map(|(m, s)| [0, 2].map(|l| (m, s, l)))
    {
        let (a, b) = (
            shoot(Some(&c), storage, level, mode),
            shoot(None, storage, level, mode),
        );
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / y.abs().max(1e-2))
            .fold(0.0f32, f32::max);
        println!("{mode:?}, {storage:?}, level {level}: compressed against reconstructed, worst relative {worst:.1e}");
        let bound = if storage == Storage::F32 { 2e-3 } else { 1e-2 };
        assert!(worst < bound, "{mode:?} {storage:?} level {level}: {worst}");
    }
}

/// On a mesh a compressed transfer is drawn as its reconstruction (`Offscreen` uploads
/// `Compressed::reconstruct`): the frame equals the reconstruction's bit for bit, and differs
/// from the uncompressed transfer's (2 clusters, no weights: each voxel its cluster's mean).
#[test]
fn a_mesh_draws_the_reconstruction_of_a_compressed_transfer() {
    use furprt::render::{Camera, MeshSurface, Mode, OffscreenOptions, Surface};
    let mut scene = common::small_fur(8, 8, 8, 16);
    scene.bake.bands = 1;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let c = compress(
        &t,
        &CpcaDesc {
            clusters: 2,
            weights: 0,
            iterations: 20,
            refine: 0,
            seed: 3,
        },
    )
    .unwrap();
    let r = c.reconstruct();
    let plane = furprt::mesh::Mesh::plane(4.0, 2).unwrap();
    let surface = Surface::Mesh(MeshSurface {
        mesh: &plane,
        uv_repeat: [1.0, 1.0],
        fins: false,
        smooth_extrusion: true,
        maps: Default::default(),
        dynamics: None,
    });
    let shot = common::MeshShot {
        camera: Camera {
            position: glam::Vec3::new(0.0, -6.0, 9.0),
            target: glam::Vec3::ZERO,
            fov_deg: 50.0,
        },
        mode: Mode::Texture,
        fur_height: 2.0,
        colours: [[1.0; 3], [0.0; 3]],
        fins: None,
        lod: 0,
    };
    let options = OffscreenOptions {
        compressed: Some(&c),
        ..Default::default()
    };
    let compressed = common::shoot_mesh_with(&vol, &t, surface, 32, &shot, options);
    let reconstructed = common::shoot_mesh(&vol, &r, surface, 32, &shot);
    let plain = common::shoot_mesh(&vol, &t, surface, 32, &shot);
    assert!(compressed.rgba == reconstructed.rgba);
    assert!(compressed.rgba != plain.rgba);
}
