//! Tolerance-driven selection: a smooth scene gets fewer bands than a sharp one.

use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::scene::{EnvironmentKind, Scene, Storage};
use furprt::select::{apply, select};

mod common;

fn scene(kind: EnvironmentKind) -> Scene {
    let mut s = common::small_fur(8, 8, 12, 64);
    s.environment.kind = kind;
    s.environment.sharpness = 64.0;
    s.environment.rotation_deg = [30.0, 0.0, 0.0];
    s
}

#[test]
fn smooth_lighting_picks_fewer_bands_than_sharp_lighting() {
    let pick = |kind| {
        let s = scene(kind);
        let vol = DensityVolume::from_scene(&s);
        let env = Environment::from_desc(&s.environment, None).unwrap();
        select(&s, &vol, &env, 0.03).unwrap()
    };
    let (constant, lobe) = (pick(EnvironmentKind::Constant), pick(EnvironmentKind::Lobe));
    eprintln!("constant: {constant:?}\nlobe: {lobe:?}");
    assert_eq!(
        constant.bands, 1,
        "a constant environment needs one function"
    );
    assert!(lobe.bands > constant.bands);
    assert!(constant.meets_tolerance);
    assert!(constant.predicted_rel_rmse <= 0.03);
    assert_eq!(constant.storage, Storage::F16);
}

#[test]
fn tight_tolerances_keep_f32_and_zero_tolerance_changes_nothing() {
    let mut s = scene(EnvironmentKind::Constant);
    let vol = DensityVolume::from_scene(&s);
    let env = Environment::from_desc(&s.environment, None).unwrap();
    assert_eq!(select(&s, &vol, &env, 0.001).unwrap().storage, Storage::F32);
    let before = s.clone();
    assert!(apply(&mut s, &vol, &env).unwrap().is_none());
    assert_eq!(s, before);
    s.bake.tolerance = 0.05;
    let chosen = apply(&mut s, &vol, &env).unwrap().unwrap();
    assert_eq!(
        (s.bake.bands, s.bake.directions),
        (chosen.bands, chosen.directions)
    );
}

/// `compress.method = "auto"`: under a sharp lobe, where plain SH needs many bands to meet a
/// tight tolerance, an 8-band bake compressed to fewer texture layers meets it and is chosen;
/// the scene then compresses with 8 bands and the chosen weights. Under a constant
/// environment one plain band (one layer) already meets it, and no compression is chosen.
#[test]
fn auto_compression_is_chosen_where_it_stores_fewer_layers() {
    use furprt::scene::CompressMethod;
    let layers = |k: u32| k.div_ceil(4);
    for (kind, tolerance) in [
        (EnvironmentKind::Lobe, 0.05),
        (EnvironmentKind::Constant, 0.01),
    ] {
        let mut s = scene(kind);
        s.bake.tolerance = tolerance;
        let vol = DensityVolume::from_scene(&s);
        let env = Environment::from_desc(&s.environment, None).unwrap();
        let plain = select(&s, &vol, &env, tolerance).unwrap();
        s.compress.method = CompressMethod::Auto;
        s.validate("auto").unwrap();
        let auto = select(&s, &vol, &env, tolerance).unwrap();
        eprintln!("{kind:?} at {tolerance}: plain {plain:?}\n  auto {auto:?}");
        assert_eq!(plain.compression, None);
        match kind {
            EnvironmentKind::Lobe => {
                let (clusters, weights) = auto.compression.expect("compression chosen");
                assert_eq!((auto.bands, clusters), (8, s.compress.clusters));
                let margin = furprt::select::COMPRESSED_MARGIN;
                assert!(auto.predicted_rel_rmse <= margin * tolerance);
                assert!(
                    layers(weights + 1) < layers(plain.bands * plain.bands)
                        || !plain.meets_tolerance
                );
                apply(&mut s, &vol, &env).unwrap();
                assert_eq!(
                    (s.compress.method, s.compress.weights, s.bake.bands),
                    (CompressMethod::Cpca, weights, 8)
                );
                s.validate("applied").unwrap();
            }
            _ => {
                assert_eq!(auto, plain);
                apply(&mut s, &vol, &env).unwrap();
                assert_eq!(s.compress.method, CompressMethod::None);
            }
        }
    }
}

/// "auto" is chosen by the tolerance, so without one it is refused by name.
#[test]
fn auto_compression_needs_a_tolerance() {
    let err = furprt::Scene::from_toml("[compress]\nmethod = \"auto\"\n", "t")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("compress.method") && err.contains("bake.tolerance"),
        "{err}"
    );
}
