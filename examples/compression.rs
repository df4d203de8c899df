//! Clustered PCA of the transfer against plain SH on a scene (the default without one): the
//! voxel light's relative RMSE under Green's light against the ground truth `furprt accuracy`
//! uses (the exact march over 16384 directions, no SH), with the values stored per voxel and
//! the CPU times of the compression and of one frame's light. A Markdown table on stdout
//! (docs/compression.md).
//!
//! `cargo run --release --example compression -- [SCENE.toml]`

use std::time::Instant;

use anyhow::Result;
use furprt::accuracy::{ground_truth_lights, rel_rmse};
use furprt::bake::{bake_cpu, BakeDesc};
use furprt::compress::{compress, CpcaDesc};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::sh::Basis;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> Result<()> {
    let mut scene = match std::env::args().nth(1) {
        Some(path) => furprt::Scene::from_toml(&std::fs::read_to_string(&path)?, &path)?,
        None => furprt::Scene::default(),
    };
    let vol = DensityVolume::from_scene(&scene);
    let env = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::IDENTITY,
    };
    let march = BakeDesc::from_scene(&scene)?.march;
    eprintln!("ground truth over {} voxels ...", vol.voxels());
    let truth = ground_truth_lights(&vol, &march, &[("green".into(), env.clone())]).remove(0);
    println!("| form | values per voxel | light rel. RMSE | compression | frame light (CPU) |");
    println!("|---|---|---|---|---|");
    let mut eight = None;
    for bands in [5usize, 8] {
        scene.bake.bands = bands as u32;
        let desc = BakeDesc::from_scene(&scene)?;
        eprintln!("{bands}-band bake ...");
        let t = bake_cpu(&vol, &desc, &|_| {})?;
        let e = env.project(&Basis::new(bands), &desc.directions);
        let start = Instant::now();
        let light = t.light(&e);
        let frame = ms(start);
        println!(
            "| {bands} bands | {} | {:.4} | | {frame:.1} ms |",
            bands * bands,
            rel_rmse(&light, &truth)
        );
        if bands == 8 {
            eight = Some((t, e));
        }
    }
    let Some((t, e)) = eight else {
        return Ok(());
    };
    let mut runs: Vec<(usize, usize, usize)> = vec![];
    for clusters in [16, 64, 256] {
        for weights in [8, 16, 24, 31] {
            runs.push((clusters, weights, 0));
        }
    }
    // Sloan's iterative CPCA (5 rounds) against k-means then PCA.
    for clusters in [16, 64] {
        for weights in [8, 24] {
            runs.push((clusters, weights, 5));
        }
    }
    for (clusters, weights, refine) in runs {
        eprintln!("CPCA {clusters} × {weights}, {refine} rounds of refinement ...");
        let start = Instant::now();
        let c = compress(
            &t,
            &CpcaDesc {
                clusters,
                weights,
                iterations: 20,
                refine,
                seed: scene.seed,
            },
        )?;
        let took = ms(start);
        let start = Instant::now();
        let light = c.light(&e);
        let frame = ms(start);
        let how = if refine > 0 { ", refined" } else { "" };
        println!(
            "| 8 bands, CPCA {clusters} × {weights}{how} | {} | {:.4} | {:.1} s | {frame:.1} ms |",
            c.values_per_voxel(),
            rel_rmse(&light, &truth),
            took / 1e3
        );
    }
    Ok(())
}
