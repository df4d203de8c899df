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
