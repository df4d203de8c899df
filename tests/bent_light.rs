//! The light on bent fur (docs/dynamics.md, "Light on bent fur"), measured on the CPU. The
//! renderer lights bent shells with the straight volume's transfer in the straight frame. The
//! independent answer is the bake of a volume whose every hair is bent by the same law (its
//! parabola's lean `x (z / H)²`, the bend law at p = 2). Each shell's density-weighted mean
//! light (the tile is periodic, so a shell's shift does not change it) is compared for three
//! bends and four lights; so is the alternative the renderer does not use, the frame turned
//! onto the fur's mid-height direction.

mod common;

use furprt::bake::{bake_cpu, BakeDesc};
use furprt::fur::{hairs, DensityVolume};
use furprt::light::Environment;
use furprt::sh::rotation::Rotation;
use furprt::sh::Basis;
use furprt::transfer::Transfer;
use glam::{DMat3, DQuat, DVec3};

/// The fur's direction at mid-height under a tangential tip offset `x` (the bend law's
/// derivative at `h = H / 2`, `n + x p 2^{1−p} / H`; the root-to-tip chord at p = 2).
fn mid_height_direction(n: DVec3, x: DVec3, height: f64, p: f64) -> DVec3 {
    (n + x * (p * 2f64.powf(1.0 - p) / height)).normalize()
}

/// Per shell: the density-weighted mean of `e · t` over the shell's texels, and the density.
fn shell_light(vol: &DensityVolume, t: &Transfer, e: &[f64]) -> Vec<(f64, f64)> {
    let plane = vol.width * vol.height;
    (0..vol.shells)
        .map(|s| {
            let (mut lit, mut mass) = (0.0, 0.0);
            for i in s * plane..(s + 1) * plane {
                let rho = vol.data[i] as f64;
                lit += rho * furprt::sh::dot(e, t.voxel(i));
                mass += rho;
            }
            (lit / mass.max(1e-30), mass)
        })
        .collect()
}

/// The mass-weighted mean relative difference of `a`'s shell lights from `truth`'s.
fn error(a: &[(f64, f64)], truth: &[(f64, f64)]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(truth)
        .map(|(x, y)| y.1 * (x.0 - y.0).abs())
        .sum();
    let den: f64 = truth.iter().map(|y| y.1 * y.0.abs()).sum();
    num / den
}

#[test]
fn the_straight_frame_lights_bent_fur_as_a_bent_bake() {
    let mut scene = common::small_fur(32, 32, 16, 2);
    scene.bake.bands = 4;
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let h = scene.fur_height();
    let straight_hairs = hairs::generate(&scene);
    let straight = DensityVolume::from_hairs(&scene, &straight_hairs);
    let t_straight = bake_cpu(&straight, &desc, &|_| {}).unwrap();
    let basis = Basis::new(desc.bands);
    let lobe = |dir: DVec3| {
        let rot = DMat3::from_quat(DQuat::from_rotation_arc(DVec3::Z, dir.normalize()));
        let env = Environment::Lobe {
            intensity: 3.0,
            sharpness: 4.0,
            rotation: rot,
        };
        let mut e = env.project(&basis, &desc.directions);
        e[0] += Environment::Constant(0.5).project(&basis, &desc.directions)[0];
        e
    };
    let lights = [
        ("above", DVec3::Z),
        ("the lean's side", DVec3::new(1.0, 0.0, 1.0)),
        ("the far side", DVec3::new(-1.0, 0.0, 1.0)),
        ("across", DVec3::new(0.0, 1.0, 1.0)),
    ];
    let (mut worse, mut worst) = (0, 0.0f64);
    let (mut sum_turned, mut sum_straight) = (0.0, 0.0);
    eprintln!("| bend x / H | light from | straight frame (used) | turned frame |");
    eprintln!("|---|---|---|---|");
    for bend in [0.25, 0.5, 1.0] {
        // Every hair's parabola leans by x (z / H)² more: its curl vector κ d plus 2 x / H².
        let x = DVec3::new(bend * h, 0.0, 0.0);
        let bent_hairs: Vec<_> = straight_hairs
            .iter()
            .map(|hair| {
                let c = glam::DVec2::from_array(hair.curl_dir) * hair.curvature
                    + glam::DVec2::new(x.x, x.y) * (2.0 / (h * h));
                let k = c.length();
                hairs::Hair {
                    curvature: k,
                    curl_dir: if k > 0.0 {
                        (c / k).to_array()
                    } else {
                        hair.curl_dir
                    },
                    ..*hair
                }
            })
            .collect();
        let bent = DensityVolume::from_hairs(&scene, &bent_hairs);
        let t_bent = bake_cpu(&bent, &desc, &|_| {}).unwrap();
        // The renderer's turn: the frame from z onto the mid-height direction; the light
        // taken into it (local = Fᵀ world, F = the turn).
        let dir = mid_height_direction(DVec3::Z, x, h, 2.0);
        let turn = DMat3::from_quat(DQuat::from_rotation_arc(DVec3::Z, dir));
        let into = Rotation::new(turn.transpose(), desc.bands);
        for (name, from) in lights {
            let e = lobe(from);
            let truth = shell_light(&bent, &t_bent, &e);
            let turned = shell_light(&straight, &t_straight, &into.apply(&e));
            let plain = shell_light(&straight, &t_straight, &e);
            let (et, es) = (error(&turned, &truth), error(&plain, &truth));
            eprintln!(
                "| {bend} | {name} | {:.2} % | {:.2} % |",
                100.0 * es,
                100.0 * et
            );
            worse += usize::from(es > et);
            worst = worst.max(es);
            sum_turned += et;
            sum_straight += es;
        }
    }
    let n = 12.0;
    eprintln!(
        "mean: straight {:.2} % (worst {:.2} %), turned {:.2} %; the straight frame worse in {worse} of 12",
        100.0 * sum_straight / n,
        100.0 * worst,
        100.0 * sum_turned / n
    );
    // The straight frame is within 1.5 % of the bent bake on the mean and 3 % at worst, and
    // better than the turn in every case.
    assert!(sum_straight / n < 0.015, "{}", sum_straight / n);
    assert!(worst < 0.03, "{worst}");
    assert_eq!(worse, 0);
}
