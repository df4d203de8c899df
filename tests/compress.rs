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
