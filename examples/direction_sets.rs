//! The quadrature a direction set gives: the voxel light of the default scene baked by the CPU
//! (f64, the scene's method) with the Fibonacci set (`bake.snap_deg = 0`) or moved onto the
//! lattice (`snap_deg` > 0), against the 16384-direction ground truth under each of
//! `furprt accuracy`'s six environments (relative RMSE). The ground truth is marched once for
//! all six and kept in `$TMPDIR/furprt-direction-sets-truth.bin` for later runs
//! (`examples/common/truth.rs`).
//!
//! `cargo run --release --example direction_sets -- DIRECTIONS SNAPS [BUDGET] [march|sweep]
//! [STEEP]`, e.g. `-- 256,1024 0,1,2 32 march` (default budget 32, method march, STEEP
//! `bake.sweep_steep` 0.5).

use anyhow::{Context as _, Result};
use furprt::bake::{bake_cpu, BakeDesc};
use furprt::fur::DensityVolume;
use furprt::scene::BakeMethod;
use furprt::sh::Basis;

#[path = "common/truth.rs"]
mod truth;

fn list<T: std::str::FromStr>(arg: Option<&String>, what: &str) -> Result<Vec<T>> {
    arg.with_context(|| format!("missing {what}"))?
        .split(',')
        .map(|v| v.parse().ok().with_context(|| format!("bad {what}: {v}")))
        .collect()
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let counts: Vec<u32> = list(args.first(), "direction counts")?;
    let snaps: Vec<f64> = list(args.get(1), "snap angles")?;
    let budget: f64 = args.get(2).map_or(Ok(32.0), |b| b.parse())?;
    let steep: f64 = args
        .get(4)
        .map_or(Ok(furprt::bake::sweep::DEFAULT_STEEP), |b| b.parse())?;
    let method = match args.get(3).map(String::as_str) {
        Some("sweep") => BakeMethod::Sweep,
        _ => BakeMethod::March,
    };
    let scene = furprt::Scene::default();
    let vol = DensityVolume::from_scene(&scene);
    let envs = furprt::accuracy::environments()?;
    let truths = truth::ground_truths(&scene, &vol, &envs)?;
    print!("{:>10} {:>8}", "directions", "snap_deg");
    for (name, _) in &envs {
        print!(" {name:>10}");
    }
    println!();
    let basis = Basis::new(scene.bake.bands as usize);
    for &n in &counts {
        for &snap in &snaps {
            let mut s = scene.clone();
            s.bake.directions = n;
            s.bake.snap_deg = snap;
            s.bake.sweep_budget = budget;
            s.bake.sweep_steep = steep;
            s.bake.method = method;
            let desc = BakeDesc::from_scene(&s)?;
            let t = bake_cpu(&vol, &desc, &|_| {})?;
            print!("{n:>10} {snap:>8}");
            for ((_, env), truth) in envs.iter().zip(&truths) {
                let light = t.light(&env.project(&basis, &desc.directions));
                let err: f64 = light.iter().zip(truth).map(|(a, b)| (a - b).powi(2)).sum();
                let norm: f64 = truth.iter().map(|b| b * b).sum();
                print!(" {:>9.3}%", 100.0 * (err / norm).sqrt());
            }
            println!();
        }
    }
    Ok(())
}
