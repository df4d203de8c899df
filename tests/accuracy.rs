//! The accuracy sweep: its Pareto frontier, its CSV, and a tiny sweep on the device.

mod common;

use common::with_gpu;
use furprt::accuracy::{csv, markdown, pareto, sweep, SweepDesc};
use furprt::scene::{BakeMethod, CoverageMode, Scene, ShWindow, Storage};

#[test]
fn pareto_frontier_keeps_only_undominated_points() {
    // (cost, error): 0 and 2 and 4 are undominated; 1 is beaten by 0, 3 by 2.
    let pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.2), (4.0, 0.3), (10.0, 0.01)];
    assert_eq!(pareto(&pts), vec![0, 2, 4]);
    // Ties: equal points are both kept (neither is strictly better).
    assert_eq!(pareto(&[(1.0, 1.0), (1.0, 1.0)]), vec![0, 1]);
}

#[test]
fn tiny_sweep_measures_every_environment_and_window_and_more_bands_help() {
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
        windows: vec![ShWindow::None, ShWindow::Hanning],
        width: 64,
        height: 48,
        frames: 1,
        ..Default::default()
    };
    let rows = with_gpu(|ctx| sweep(ctx, &scene, &desc, &|_| {}).unwrap());
    let envs = furprt::accuracy::environments().unwrap();
    // Per environment: 2 band counts × (the march + the sweep at 2 budgets) × 2 windows.
    assert_eq!(rows.len(), envs.len() * 2 * 3 * 2);
    assert!(rows
        .iter()
        .any(|r| r.method == BakeMethod::Sweep && r.sweep_budget == 1.0));
    for r in &rows {
        assert!(r.rel_rmse.is_finite() && r.max_abs.is_finite() && r.image_rel_rmse.is_finite());
        assert!(r.bake_ms > 0.0 && r.frame_ms > 0.0 && r.frame_fragment_ms > 0.0);
    }
    // A window's rows share their bake: the same bake and frame times. One band has only
    // l = 0, whose Hanning weight is 1, so there the window changes nothing; at 4 bands the
    // window scales bands 1-3 by 0.854, 0.5 and 0.146, and under Green's light (whose
    // coefficients in those bands are far from 0) the light changes.
    let find = |env: &str, bands, method, budget, window| {
        rows.iter()
            .find(|r| {
                r.env == env
                    && r.bands == bands
                    && r.method == method
                    && r.sweep_budget == budget
                    && r.window == window
            })
            .unwrap()
    };
    for (method, budget) in [
        (BakeMethod::March, 0.0),
        (BakeMethod::Sweep, 1.0),
        (BakeMethod::Sweep, 16.0),
    ] {
        for (env, _) in &envs {
            for bands in [1, 4] {
                let (plain, hann) = (
                    find(env, bands, method, budget, ShWindow::None),
                    find(env, bands, method, budget, ShWindow::Hanning),
                );
                assert_eq!(
                    (plain.bake_ms, plain.frame_ms, plain.frame_fragment_ms),
                    (hann.bake_ms, hann.frame_ms, hann.frame_fragment_ms)
                );
                if bands == 1 {
                    assert_eq!(
                        (plain.rel_rmse, plain.max_abs, plain.image_rel_rmse),
                        (hann.rel_rmse, hann.max_abs, hann.image_rel_rmse),
                        "{env}"
                    );
                }
            }
        }
        let (plain, hann) = (
            find("green", 4, method, budget, ShWindow::None),
            find("green", 4, method, budget, ShWindow::Hanning),
        );
        assert!(
            (plain.rel_rmse - hann.rel_rmse).abs() > 1e-3 * plain.rel_rmse,
            "{} vs {}",
            plain.rel_rmse,
            hann.rel_rmse
        );
    }
    for method in [BakeMethod::Sweep, BakeMethod::March] {
        let green = |bands| {
            rows.iter()
                .find(|r| {
                    r.env == "green"
                        && r.bands == bands
                        && r.method == method
                        && r.window == ShWindow::None
                })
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
        "window",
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
        2,
        "two tables per environment (bake and frame frontiers)"
    );
    assert_eq!(furprt::accuracy::env_names(&rows).len(), envs.len());
}

/// Compression as an axis: every bake also in each clustered-PCA form with fewer stored values
/// than its coefficients, drawn by the compressed renderer in both modes; the stored sizes are
/// the layouts' (counted here by hand); the CSV carries the form and reads back.
#[test]
fn tiny_sweep_measures_compressed_forms() {
    use furprt::accuracy::Compression;
    let scene = Scene::from_toml(
        "[volume]\nwidth = 12\nheight = 12\nshells = 6\n[[layers]]\ncount = 150\nbase_width = [0.3, 0.9]\nlength = [0.3, 1.0]\n",
        "tiny",
    )
    .unwrap();
    let desc = SweepDesc {
        bands: vec![4],
        directions: vec![64],
        storages: vec![Storage::F16],
        coverages: vec![CoverageMode::Exact],
        methods: vec![BakeMethod::Sweep],
        envs: vec!["green".into(), "constant".into()],
        compress: vec![Compression::None, Compression::Cpca],
        clusters: vec![1, 4],
        // 15 and 16 weights store no fewer values than the 16 coefficients: left out.
        weights: vec![3, 8, 15, 16],
        width: 64,
        height: 48,
        frames: 1,
        ..Default::default()
    };
    let rows = with_gpu(|ctx| sweep(ctx, &scene, &desc, &|_| {}).unwrap());
    // Per environment: the plain form and 2 cluster counts × 2 weight counts.
    assert_eq!(rows.len(), 2 * 5);
    let plain = |env: &str| {
        rows.iter()
            .find(|r| r.env == env && r.compression == Compression::None)
            .unwrap()
    };
    for r in &rows {
        assert!(r.rel_rmse.is_finite() && r.image_rel_rmse.is_finite());
        assert!(r.frame_ms > 0.0 && r.frame_fragment_ms > 0.0);
        // 4 bands: 16 f16 coefficients in 4 layers of 4 channels (32 bytes); 3 weights and
        // the id fill one layer (8 bytes), 8 weights and the id three (24 bytes).
        let (values, bytes) = match (r.compression, r.weights) {
            (Compression::None, _) => (16, 32),
            (Compression::Cpca, 3) => (4, 8),
            (Compression::Cpca, 8) => (9, 24),
            other => panic!("unexpected form {other:?}"),
        };
        assert_eq!((r.values_per_voxel, r.bytes_per_voxel), (values, bytes));
        if r.compression == Compression::Cpca {
            // The same bake, plus the compression.
            assert!(r.bake_ms > plain(&r.env).bake_ms);
            assert!([1, 4].contains(&r.clusters));
        }
    }
    let text = csv(&rows);
    for col in [
        "compression",
        "clusters",
        "weights",
        "values_per_voxel",
        "bytes_per_voxel",
    ] {
        assert!(text.lines().next().unwrap().split(',').any(|c| c == col));
    }
    let back = furprt::accuracy::parse_csv(&text, "test").unwrap();
    let form = |r: &furprt::accuracy::Row| {
        (
            r.compression,
            r.clusters,
            r.weights,
            r.values_per_voxel,
            r.bytes_per_voxel,
        )
    };
    assert_eq!(
        back.iter().map(form).collect::<Vec<_>>(),
        rows.iter().map(form).collect::<Vec<_>>()
    );
    assert!(markdown(&rows).contains("4 bands, CPCA 4 × 8"));
}

/// A results.csv written before compression was an axis reads back as plain rows.
#[test]
fn a_csv_without_compression_columns_reads_as_plain() {
    use furprt::accuracy::Compression;
    let text = "env,bands,directions,storage,coverage,method,sweep_budget,window,bake_ms,frame_ms,frame_fragment_ms,rel_rmse,max_abs,image_rel_rmse\n\
                green,5,1024,f16,approximate,sweep,8,none,10,2,3,0.05,0.1,0.04\n";
    let rows = furprt::accuracy::parse_csv(text, "old").unwrap();
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    assert_eq!(r.compression, Compression::None);
    // 25 f16 coefficients in 7 layers of 4 channels.
    assert_eq!((r.values_per_voxel, r.bytes_per_voxel), (25, 56));
}

#[test]
fn window_names_are_the_scene_names() {
    // `furprt accuracy --windows` and the CSV's `window` column use the names a scene does.
    for w in [ShWindow::None, ShWindow::Hanning] {
        let scene = Scene::from_toml(
            &format!("[environment]\nwindow = \"{}\"\n", w.name()),
            "window",
        )
        .unwrap();
        assert_eq!(scene.environment.window, w);
        assert_eq!(ShWindow::from_name(w.name()), Some(w));
    }
    assert_eq!(ShWindow::from_name("lanczos"), None);
}
