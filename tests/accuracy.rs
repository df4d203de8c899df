//! The accuracy sweep: its Pareto frontier, its CSV, and a tiny sweep on the device.

mod common;

use common::with_gpu;
use furprt::accuracy::{csv, markdown, pareto, sweep, SweepDesc};
use furprt::scene::{BakeMethod, CoverageMode, Scene, Storage};

#[test]
fn pareto_frontier_keeps_only_undominated_points() {
    // (cost, error): 0 and 2 and 4 are undominated; 1 is beaten by 0, 3 by 2.
    let pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.2), (4.0, 0.3), (10.0, 0.01)];
    assert_eq!(pareto(&pts), vec![0, 2, 4]);
    // Ties: equal points are both kept (neither is strictly better).
    assert_eq!(pareto(&[(1.0, 1.0), (1.0, 1.0)]), vec![0, 1]);
}

#[test]
fn tiny_sweep_measures_every_environment_and_more_bands_help() {
    let scene = Scene::from_toml(
        "[volume]\nwidth = 12\nheight = 12\nshells = 6\n[[layers]]\ncount = 150\nbase_width = [0.3, 0.9]\nlength = [0.3, 1.0]\n",
        "tiny",
    )
    .unwrap();
    let desc = SweepDesc {
        bands: vec![1, 4],
        directions: vec![64],
        storages: vec![Storage::F32],
        coverages: vec![CoverageMode::Exact],
        methods: vec![BakeMethod::Sweep, BakeMethod::March],
        sweep_budgets: vec![1.0, 16.0],
        envs: vec![],
        width: 64,
        height: 48,
        frames: 1,
    };
    let rows = with_gpu(|ctx| sweep(ctx, &scene, &desc, &|_| {}).unwrap());
    let envs = furprt::accuracy::environments().unwrap();
    // Per environment: 2 band counts × (the march + the sweep at 2 budgets).
    assert_eq!(rows.len(), envs.len() * 2 * 3);
    assert!(rows
        .iter()
        .any(|r| r.method == BakeMethod::Sweep && r.sweep_budget == 1.0));
    for r in &rows {
        assert!(r.rel_rmse.is_finite() && r.max_abs.is_finite() && r.image_rel_rmse.is_finite());
        assert!(r.bake_ms > 0.0 && r.frame_ms > 0.0 && r.frame_fragment_ms > 0.0);
    }
    for method in [BakeMethod::Sweep, BakeMethod::March] {
        let green = |bands| {
            rows.iter()
                .find(|r| r.env == "green" && r.bands == bands && r.method == method)
                .unwrap()
        };
        assert!(
            green(4).rel_rmse < 0.5 * green(1).rel_rmse,
            "{method:?}: {} vs {}",
            green(4).rel_rmse,
            green(1).rel_rmse
        );
        assert!(green(4).image_rel_rmse < green(1).image_rel_rmse);
    }
    let text = csv(&rows);
    let header = text.lines().next().unwrap();
    for col in [
        "env",
        "bands",
        "directions",
        "storage",
        "coverage",
        "method",
        "sweep_budget",
        "bake_ms",
        "frame_ms",
        "rel_rmse",
        "max_abs",
    ] {
        assert!(header.split(',').any(|c| c == col), "{col} in {header}");
    }
    assert_eq!(text.lines().count(), rows.len() + 1);
    let md = markdown(&rows);
    assert_eq!(
        md.matches("**green**").count(),
        1,
        "one table per environment"
    );
    assert_eq!(furprt::accuracy::env_names(&rows).len(), envs.len());
}
