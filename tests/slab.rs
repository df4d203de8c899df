//! Slab propagation against the exact march: exact where its one approximation (bilinear
//! reads of the plane below) is exact, close elsewhere.

use furprt::bake::slab::transmittance_all;
use furprt::bake::{transmittance, MarchDesc};
use furprt::fur::DensityVolume;
use furprt::rng::Rng;
use furprt::scene::Skin;
use glam::DVec3;

fn random_volume(seed: u64) -> DensityVolume {
    let mut rng = Rng::new(seed, 0);
    let mut v = DensityVolume::filled(9, 7, 6, 1.0, 1.0, 0.0);
    for x in v.data.iter_mut() {
        *x = rng.unit() as f32;
    }
    v
}

fn exact(vol: &DensityVolume, m: &MarchDesc, d: DVec3) -> Vec<f64> {
    let plane = vol.width * vol.height;
    (0..vol.voxels())
        .map(|i| {
            transmittance(
                vol,
                m,
                [i % vol.width, (i % plane) / vol.width, i / plane],
                d,
            )
        })
        .collect()
}

/// With a whole-texel offset per shell (here (1, −2) texels per shell), every bilinear read
/// lands on a texel centre, so the recursion is the exact march, up to rounding.
#[test]
fn whole_texel_offsets_are_exact() {
    let vol = random_volume(1);
    for skin in [Skin::Opaque, Skin::Transparent] {
        let m = MarchDesc {
            absorption: 0.7,
            skin,
            max_ray_length: 1e6,
        };
        for d in [
            DVec3::new(1.0, -2.0, 1.0).normalize(),
            DVec3::Z,
            DVec3::new(0.0, 3.0, -1.0).normalize(),
        ] {
            let mut fast = vec![0.0; vol.voxels()];
            transmittance_all(&vol, &m, d, &mut fast);
            for (a, b) in fast.iter().zip(exact(&vol, &m, d)) {
                assert!((a - b).abs() < 1e-12, "{skin:?} {d:?}: {a} vs {b}");
            }
        }
    }
}

/// Elsewhere the interpolation smooths sub-texel structure. White-noise density is the worst
/// case for it: the RMS error in T stays below 0.06 (measured 0.048) (the largest single error is printed), and
/// truncated (near-horizontal) rays are exact.
#[test]
fn fractional_offsets_are_close_and_truncated_rays_exact() {
    let vol = random_volume(2);
    let m = MarchDesc {
        absorption: 0.3,
        skin: Skin::Opaque,
        max_ray_length: 1e6,
    };
    let d = DVec3::new(0.37, 0.21, 0.6).normalize();
    let mut fast = vec![0.0; vol.voxels()];
    transmittance_all(&vol, &m, d, &mut fast);
    let ex = exact(&vol, &m, d);
    let worst = fast
        .iter()
        .zip(&ex)
        .fold(0.0f64, |w, (a, b)| w.max((a - b).abs()));
    let rms = (fast
        .iter()
        .zip(&ex)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / ex.len() as f64)
        .sqrt();
    eprintln!("white-noise volume: RMS |ΔT| = {rms:.4}, worst {worst:.4}");
    assert!(rms < 0.06, "{rms}");
    let short = MarchDesc {
        max_ray_length: 2.0,
        ..m
    };
    let d = DVec3::new(0.95, 0.1, 0.05).normalize();
    transmittance_all(&vol, &short, d, &mut fast);
    for (a, b) in fast.iter().zip(exact(&vol, &short, d)) {
        assert!((a - b).abs() < 1e-12);
    }
}

/// The slab bake of a small fur scene: close to the exact bake (the light under Green's
/// environment within 3 % relative RMSE), and the same bits on 1 and 2 threads.
#[test]
fn slab_bake_is_close_to_the_exact_bake_and_deterministic() {
    use furprt::bake::{bake_cpu, slab::bake_cpu_slab, BakeDesc};
    let mut scene = furprt::Scene::default();
    scene.volume.width = 16;
    scene.volume.height = 16;
    scene.volume.shells = 12;
    scene.bake.directions = 256;
    for l in &mut scene.layers {
        l.count /= 16;
    }
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| bake_cpu_slab(&vol, &desc, &|_| {}).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert!(a
        .data
        .iter()
        .zip(&b.data)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    let exact = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let env = furprt::light::Environment::from_desc(&scene.environment, None).unwrap();
    let e = env.project(&furprt::sh::Basis::new(desc.bands), &desc.directions);
    let (la, le) = (a.light(&e), exact.light(&e));
    let num: f64 = la.iter().zip(&le).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = le.iter().map(|y| y * y).sum();
    let rel = (num / den).sqrt();
    eprintln!("slab vs exact light: relative RMSE {rel:.4}");
    assert!(rel < 0.03, "{rel}");
}
