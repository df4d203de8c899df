//! The CPU bake: white furnace, isolated voxel, 90° symmetry (the paper's one-sided bias),
//! SH reconstruction against direct integration, and determinism.

use std::f64::consts::PI;

mod common;

use furprt::bake::{self, bake_cpu, light_ground_truth, BakeDesc, MarchDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::rng::Rng;
use furprt::scene::{BakeMethod, Scene, Skin};
use furprt::sh::{self, Basis};
use glam::DMat3;

fn desc(bands: usize, n: usize, skin: Skin, r: f64) -> BakeDesc {
    BakeDesc {
        bands,
        directions: sh::directions::fibonacci_quad_symmetric(n).unwrap(),
        march: MarchDesc {
            absorption: r,
            skin,
            max_ray_length: 256.0,
        },
        method: BakeMethod::March,
        sweep_budget: furprt::bake::sweep::DEFAULT_BUDGET,
        sweep_steep: furprt::bake::sweep::DEFAULT_STEEP,
    }
}

fn bake(vol: &DensityVolume, d: &BakeDesc) -> Transfer {
    bake_cpu(vol, d, &|_| {}).unwrap()
}

/// Constant environment 1 over an empty volume: 4π with a transparent skin, 2π with an opaque
/// one, at every voxel, to the direction set's quadrature accuracy; by march and by sweep.
#[test]
fn white_furnace() {
    let vol = DensityVolume::filled(4, 3, 5, 1.0, 0.5, 0.0);
    for (skin, want, method) in [
        (Skin::Transparent, 4.0 * PI, BakeMethod::March),
        (Skin::Opaque, 2.0 * PI, BakeMethod::March),
        (Skin::Transparent, 4.0 * PI, BakeMethod::Sweep),
        (Skin::Opaque, 2.0 * PI, BakeMethod::Sweep),
    ] {
        let d = BakeDesc {
            method,
            ..desc(5, 1024, skin, 1.0)
        };
        let t = bake(&vol, &d);
        let e = Environment::Constant(1.0).project(&Basis::new(5), &d.directions);
        // e_0 = ∫ Y_0 = √(4π) exactly (equal weights summing to 4π).
        assert!((e[0] - (4.0 * PI).sqrt()).abs() < 1e-12);
        // The quadrature error: the cross terms Σ_{i≥1} e_i t_i that an exact rule would zero.
        for (v, light) in t.light(&e).iter().enumerate() {
            let tv = t.voxel(v);
            let bound: f64 = (1..25).map(|i| (e[i] * tv[i]).abs()).sum::<f64>() + 1e-12;
            assert!(
                (light - want).abs() <= bound,
                "{skin:?} voxel {v}: {light} vs {want}"
            );
            assert!(bound < 1e-3 * want, "quadrature error {bound}");
        }
        // Direct integration has no SH truncation: exact to rounding.
        let gt = light_ground_truth(&vol, &d.march, &|_| 1.0, &rule(&d));
        for g in gt {
            assert!(
                (g - want).abs() < 1e-11,
                "{skin:?}: ground truth {g} vs {want}"
            );
        }
    }
}

fn rule(d: &BakeDesc) -> Vec<(glam::DVec3, f64)> {
    let w = sh::directions::weight(d.directions.len());
    d.directions.iter().map(|x| (*x, w)).collect()
}

/// A voxel with nothing around it and a transparent skin: t_0 = √(4π), every other t_i is the
/// direction set's quadrature error for ∫Y_i (≤ 3e-4 at 1024 directions), not bias.
#[test]
fn isolated_voxel_has_only_the_constant_term() {
    let vol = DensityVolume::filled(3, 3, 3, 1.0, 1.0, 0.0);
    let d = desc(5, 1024, Skin::Transparent, 1.0);
    let t = bake(&vol, &d);
    for v in 0..vol.voxels() {
        let tv = t.voxel(v);
        assert!((tv[0] - (4.0 * PI).sqrt()).abs() < 1e-12);
        for (i, x) in tv.iter().enumerate().skip(1) {
            assert!(x.abs() < 3e-4, "t_{:?} = {x}", sh::lm(i));
        }
    }
}

/// Rotation by 90° about the tile centre: (x, y) → (W−1−y, x).
fn rot(w: usize, x: usize, y: usize) -> (usize, usize) {
    (w - 1 - y, x)
}

/// A random volume made exactly symmetric under the quarter turn (max over each orbit).
fn symmetric_volume(w: usize, shells: usize, seed: u64) -> DensityVolume {
    let mut rng = Rng::new(seed, 0);
    let mut a = DensityVolume::filled(w, w, shells, 1.0, 1.0, 0.0);
    for v in a.data.iter_mut() {
        *v = (rng.unit() * 0.9) as f32;
    }
    let mut out = a.clone();
    for s in 0..shells {
        for y in 0..w {
            for x in 0..w {
                let mut m = 0.0f32;
                let (mut px, mut py) = (x, y);
                for _ in 0..4 {
                    m = m.max(a.get(px, py, s));
                    (px, py) = rot(w, px, py);
                }
                let i = out.index(x, y, s);
                out.data[i] = m;
            }
        }
    }
    out
}

/// The paper: "the light appear[s] slightly brighter from one side". furprt: a 90°-symmetric
/// volume lit by a light turned by 90° gives the turned result, to rounding, both through SH
/// and by direct integration; with either bake method.
#[test]
fn quarter_turn_symmetry_has_no_one_sided_bias() {
    let w = 8;
    let vol = symmetric_volume(w, 6, 42);
    for (skin, method) in [
        (Skin::Opaque, BakeMethod::March),
        (Skin::Transparent, BakeMethod::March),
        (Skin::Opaque, BakeMethod::Sweep),
        (Skin::Transparent, BakeMethod::Sweep),
    ] {
        let d = BakeDesc {
            method,
            ..desc(5, 256, skin, 0.9)
        };
        let t = bake(&vol, &d);
        let basis = Basis::new(5);
        let env = Environment::from_desc(
            &furprt::scene::EnvironmentDesc {
                kind: furprt::scene::EnvironmentKind::Green,
                rotation_deg: [35.0, -20.0, 10.0],
                ..Default::default()
            },
            None,
        )
        .unwrap();
        let env_r = env.rotated(DMat3::from_rotation_z(PI / 2.0));
        let (l, lr) = (
            t.light(&env.project(&basis, &d.directions)),
            t.light(&env_r.project(&basis, &d.directions)),
        );
        let gt = light_ground_truth(&vol, &d.march, &|x| env.radiance(x), &rule(&d));
        let gtr = light_ground_truth(&vol, &d.march, &|x| env_r.radiance(x), &rule(&d));
        let scale = l.iter().cloned().fold(0.0, f64::max);
        assert!(scale > 0.1);
        let mut asym = 0.0f64;
        for s in 0..vol.shells {
            for y in 0..w {
                for x in 0..w {
                    let (rx, ry) = rot(w, x, y);
                    let (a, b) = (vol.index(x, y, s), vol.index(rx, ry, s));
                    assert!(
                        (l[a] - lr[b]).abs() < 1e-9 * scale,
                        "{skin:?} SH: {} vs {}",
                        l[a],
                        lr[b]
                    );
                    assert!(
                        (gt[a] - gtr[b]).abs() < 1e-9 * scale,
                        "{skin:?} direct: {} vs {}",
                        gt[a],
                        gtr[b]
                    );
                    asym = asym.max((l[a] - l[b]).abs());
                }
            }
        }
        // The test has teeth: without turning the light, the lit volume is not symmetric.
        assert!(asym > 1e-2 * scale, "{asym}");
    }
}

/// The SH reconstruction Σ e_i t_i approaches the direct integral ∫ env·T as bands grow,
/// on a real fur volume under Green's light.
#[test]
fn sh_reconstruction_converges_to_direct_integration() {
    let scene = common::small_fur(12, 12, 8, 28);
    let vol = DensityVolume::from_scene(&scene);
    let env = Environment::from_desc(&scene.environment, None).unwrap();
    let mut errors = vec![];
    for bands in [2usize, 4, 8] {
        let d = desc(bands, 1024, Skin::Opaque, 0.5);
        let t = bake(&vol, &d);
        let light = t.light(&env.project(&Basis::new(bands), &d.directions));
        let gt = light_ground_truth(&vol, &d.march, &|x| env.radiance(x), &rule(&d));
        let num: f64 = light.iter().zip(&gt).map(|(a, b)| (a - b).powi(2)).sum();
        let den: f64 = gt.iter().map(|b| b * b).sum();
        errors.push((num / den).sqrt());
    }
    eprintln!("relative RMSE for 2, 4, 8 bands: {errors:?}");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    assert!(errors[2] < 0.05, "{errors:?}");
}

/// The baked EXR, and a probe written as EXR, are the same bytes every time they are written.
/// The exr crate compresses tiles in parallel; with an unspecified line order it wrote them in
/// the order they finished, so two writes of one bake differed (seen as different files from
/// `furprt bake` of one scene). The layers alternate between constant (quick to compress) and
/// noisy (slow) so that the tiles finish out of order.
#[test]
fn exr_files_are_the_same_bytes_every_time() {
    let (w, h, shells, bands) = (64, 64, 32, 5);
    let k = bands * bands;
    let mut rng = Rng::new(11, 0);
    let plane = w * h;
    let noisy = |s: usize| s % 2 == 1;
    let mut density = vec![0.0f32; plane * shells];
    let mut data = vec![0.0f64; plane * shells * k];
    for s in 0..shells {
        for p in 0..plane {
            density[s * plane + p] = if noisy(s) { rng.unit() as f32 } else { 0.5 };
            for i in 0..k {
                data[(s * plane + p) * k + i] = if noisy(s) { rng.range(-1.0, 1.0) } else { 0.25 };
            }
        }
    }
    let vol = DensityVolume {
        width: w,
        height: h,
        shells,
        texel_size: 1.0,
        shell_spacing: 1.0,
        data: density,
    };
    let t = Transfer {
        width: w,
        height: h,
        shells,
        bands,
        data,
    };
    let dir = tempfile::tempdir().unwrap();
    let bytes: Vec<Vec<u8>> = (0..6)
        .map(|i| {
            let path = dir.path().join(format!("{i}.exr"));
            furprt::output::exr::write_bake(&path, &vol, &t).unwrap();
            std::fs::read(&path).unwrap()
        })
        .collect();
    for (i, b) in bytes.iter().enumerate().skip(1) {
        assert!(*b == bytes[0], "write {i} differs from write 0");
    }
    // Probes and frames written as .exr (`furprt probe`, `furprt render -o *.exr`) likewise: a
    // lat-long image whose left half is constant and right half noisy.
    let (pw, ph) = (512, 128);
    let rgb: Vec<f32> = (0..pw * ph * 3)
        .map(|i| {
            if (i / 3) % pw < pw / 2 {
                1.0
            } else {
                rng.unit() as f32
            }
        })
        .collect();
    let probes: Vec<Vec<u8>> = (0..6)
        .map(|i| {
            let path = dir.path().join(format!("probe{i}.exr"));
            furprt::light::probe::write_rgb(&path, pw, ph, &rgb).unwrap();
            std::fs::read(&path).unwrap()
        })
        .collect();
    for (i, b) in probes.iter().enumerate().skip(1) {
        assert!(*b == probes[0], "probe write {i} differs from write 0");
    }
    // And the bake reads back as written (f32 in the file).
    let back = furprt::output::exr::read_bake(&dir.path().join("0.exr")).unwrap();
    assert_eq!(back.shells.len(), shells);
    for (s, (_, rho, coeffs)) in back.shells.iter().enumerate() {
        assert_eq!(rho[..], vol.data[s * plane..(s + 1) * plane]);
        for (i, c) in coeffs.iter().enumerate() {
            assert!(c
                .iter()
                .enumerate()
                .all(|(p, v)| *v == t.data[(s * plane + p) * k + i] as f32));
        }
    }
}

/// Same scene → same bytes; 1 thread and 2 threads give identical transfers.
#[test]
fn bake_is_deterministic_across_runs_and_thread_counts() {
    let mut scene = common::small_fur(10, 7, 5, 40);
    scene.bake.directions = 64;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let vol = DensityVolume::from_scene(&scene);
            let d = BakeDesc::from_scene(&scene).unwrap();
            (vol.clone(), bake(&vol, &d))
        })
    };
    let (v1, t1) = run(1);
    let (v2, t2) = run(2);
    let (v3, t3) = run(2);
    assert_eq!(v1, v2);
    assert_eq!(v2, v3);
    assert!(t1
        .data
        .iter()
        .zip(&t2.data)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(t2
        .data
        .iter()
        .zip(&t3.data)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(v1.data.iter().any(|x| *x > 0.0));
}

#[test]
fn oversized_bakes_are_refused_before_allocating() {
    let vol = DensityVolume {
        width: 1,
        height: 1,
        shells: 1 << 26,
        texel_size: 1.0,
        shell_spacing: 1.0,
        data: vec![],
    };
    let d = desc(16, 4, Skin::Opaque, 1.0);
    match bake::bake_cpu(&vol, &d, &|_| {}) {
        Err(furprt::Error::TooLarge { limit, needed, .. }) => assert!(needed > limit),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

/// Shells above the tallest hair are dropped, and dropping them changes no bit of the
/// remaining shells' transfer by march (rays through empty voxels add exactly 0), and little
/// by sweep.
#[test]
fn empty_top_shells_are_dropped_without_changing_the_bake() {
    let mut scene = Scene::default();
    scene.volume.width = 12;
    scene.volume.height = 12;
    scene.volume.shells = 16;
    scene.bake.directions = 64;
    for l in &mut scene.layers {
        l.count /= 28;
        l.length = [0.1, 0.4]; // no hair above 40 % of the height
    }
    let hairs = furprt::fur::hairs::generate(&scene);
    let full = DensityVolume::from_hairs(&scene, &hairs);
    let trimmed = DensityVolume::from_scene(&scene);
    assert!(
        trimmed.shells <= 7 && trimmed.shells >= 2,
        "{} shells kept",
        trimmed.shells
    );
    assert_eq!(&full.data[..trimmed.voxels()], trimmed.data.as_slice());
    assert!(full.data[trimmed.voxels()..].iter().all(|v| *v == 0.0));
    for skin in [Skin::Opaque, Skin::Transparent] {
        let mut d = BakeDesc::from_scene(&scene).unwrap();
        d.march.skin = skin;
        d.method = BakeMethod::March;
        let (a, b) = (bake(&full, &d), bake(&trimmed, &d));
        assert!(
            b.data
                .iter()
                .zip(&a.data)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{skin:?}"
        );
        // The sweep picks each direction's stride for the shells it has (`sweep::stride`
        // counts the reads to the top), so the trimmed bake may read at other shells: close,
        // not the same bits.
        d.method = BakeMethod::Sweep;
        let (a, b) = (bake(&full, &d), bake(&trimmed, &d));
        let num: f64 = b
            .data
            .iter()
            .zip(&a.data)
            .map(|(x, y)| (x - y).powi(2))
            .sum();
        let den: f64 = b.data.iter().map(|x| x * x).sum();
        let rel = (num / den).sqrt();
        eprintln!("{skin:?}: sweep, trimmed against full: relative RMS {rel:.2e}");
        assert!(rel < 1e-2, "{skin:?}: {rel}");
    }
    // A volume with no hair at all keeps one shell.
    let mut empty = DensityVolume::filled(4, 4, 5, 1.0, 1.0, 0.0);
    assert_eq!(empty.trim_empty_top(), 4);
    assert_eq!(empty.shells, 1);
}

/// Band energy: a constant environment lives in band 0; Green's light needs many bands, and
/// the kept fraction only grows with the band count.
#[test]
fn band_energy_of_constant_and_green_light() {
    let c = furprt::light::band_energy(&Environment::Constant(2.0), 4, 40);
    assert!(c.iter().all(|f| (f - 1.0).abs() < 1e-12), "{c:?}");
    let g = furprt::light::band_energy(
        &Environment::from_desc(&Default::default(), None).unwrap(),
        8,
        120,
    );
    assert!(g.windows(2).all(|w| w[1] >= w[0] - 1e-12), "{g:?}");
    assert!(g[4] < 0.95 && g[7] > 0.95, "{g:?}");
}

/// The viewer's lower band counts: the first bands of a 5-band bake are a 2- and a 3-band bake
/// of the same volume and directions (an orthonormal projection), and 0 or 6 bands are refused.
#[test]
fn first_bands_of_a_bake_are_the_bake_at_fewer_bands() {
    let vol = symmetric_volume(6, 4, 17);
    let five = bake(&vol, &desc(5, 128, Skin::Opaque, 0.8));
    for b in [2, 3] {
        let fewer = bake(&vol, &desc(b, 128, Skin::Opaque, 0.8));
        let cut = five.first_bands(b).unwrap();
        assert_eq!(cut.bands, b);
        assert_eq!(cut.data.len(), fewer.data.len());
        let worst = cut.max_abs_diff(&fewer);
        assert!(
            worst < 1e-12 * fewer.max_abs().max(1.0),
            "{b} bands: {worst:e}"
        );
    }
    for bad in [0, 6] {
        let e = five.first_bands(bad).unwrap_err().to_string();
        assert!(e.contains("1 ..= 5"), "{e}");
    }
}
