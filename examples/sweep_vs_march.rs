//! The sweep's own error: the light `Σ e_i t_i` every voxel of a scene gets from the CPU sweep
//! at several walk budgets, against the CPU march of the same directions (relative RMSE), with
//! the density reads per voxel and direction each budget costs (pattern and window pieces).
//! No ground truth: this isolates what the sweep changes from what the SH and the quadrature
//! leave (`furprt accuracy` measures those).
//!
//! `cargo run --release --example sweep_vs_march -- [SCENE.toml] [BUDGETS] [--shells]
//! [--directions] [--steep=X]` (`--steep` overrides the scene's `bake.sweep_steep`), e.g.
//! `-- docs/accuracy-scene.toml 1,8,16` (`default` names the default scene); without
//! arguments the default scene and 1,8,16,24, under the scene's own environment. `--shells`
//! adds each shell's own relative RMSE (against that shell's RMS light): the reads compound
//! down the fur, so the error grows toward the skin.
//! `--directions` adds the transmittance itself by elevation: per band of `ω_z`, the RMS
//! difference from the march's `T` over every voxel and direction of the band, the mean `T`,
//! and the mean difference weighted by density (over the upward directions of the first
//! azimuth quadrant, which the set's quarter turns repeat).

use anyhow::{Context as _, Result};
use furprt::bake::cpu::transmittance_all;
use furprt::bake::sweep::{Lattice, Pattern};
use furprt::bake::{bake_cpu, transmittance, BakeDesc};
use furprt::fur::DensityVolume;
use furprt::scene::BakeMethod;
use furprt::sh::Basis;

fn main() -> Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let per_shell = args.iter().any(|a| a == "--shells");
    let per_direction = args.iter().any(|a| a == "--directions");
    let steep: Option<f64> = args
        .iter()
        .find_map(|a| a.strip_prefix("--steep="))
        .map(|v| v.parse().context("--steep=X"))
        .transpose()?;
    args.retain(|a| a != "--shells" && a != "--directions" && !a.starts_with("--steep="));
    let (scene, dir) = match args.first().filter(|p| *p != "default") {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| path.clone())?;
            let dir = std::path::Path::new(path).parent().map(|p| p.to_path_buf());
            (furprt::Scene::from_toml(&text, path)?, dir)
        }
        None => (furprt::Scene::default(), None),
    };
    let budgets: Vec<f64> = match args.get(1) {
        Some(list) => list
            .split(',')
            .map(|b| b.parse().context("a budget"))
            .collect::<Result<_>>()?,
        None => vec![1.0, 8.0, 16.0, 24.0],
    };
    let vol = DensityVolume::from_scene(&scene);
    let env = furprt::light::Environment::from_desc(&scene.environment, dir.as_deref())?;
    let mut desc = BakeDesc::from_scene(&scene)?;
    desc.method = BakeMethod::March;
    let coeffs = env.project(&Basis::new(desc.bands), &desc.directions);
    let march = bake_cpu(&vol, &desc, &|_| {})?.light(&coeffs);
    let norm: f64 = march.iter().map(|v| v * v).sum();
    desc.method = BakeMethod::Sweep;
    desc.sweep_steep = steep.unwrap_or(desc.sweep_steep);
    for budget in budgets {
        desc.sweep_budget = budget;
        let light = bake_cpu(&vol, &desc, &|_| {})?.light(&coeffs);
        let err: f64 = light.iter().zip(&march).map(|(a, b)| (a - b).powi(2)).sum();
        let lattice = Lattice::of(&vol, desc.walk());
        let patterns: Vec<Pattern> = desc
            .directions
            .iter()
            .filter_map(|d| Pattern::new(&lattice, &desc.march, *d))
            .collect();
        let reads: f64 = patterns.iter().map(|p| p.reads_per_voxel(vol.shells)).sum();
        println!(
            "budget {budget}: {:.3} % against the march, {:.1} density reads per voxel and direction",
            100.0 * (err / norm.max(f64::MIN_POSITIVE)).sqrt(),
            reads / patterns.len().max(1) as f64
        );
        if per_shell {
            let plane = vol.width * vol.height;
            for (s, (l, m)) in light
                .chunks_exact(plane)
                .zip(march.chunks_exact(plane))
                .enumerate()
            {
                let e: f64 = l.iter().zip(m).map(|(a, b)| (a - b).powi(2)).sum();
                let n: f64 = m.iter().map(|v| v * v).sum();
                println!(
                    "  shell {s:3}: {:.3} %",
                    100.0 * (e / n.max(f64::MIN_POSITIVE)).sqrt()
                );
            }
        }
        if per_direction {
            by_elevation(&vol, &desc);
        }
    }
    Ok(())
}

/// The sweep's transmittance against the march's per band of elevation (`--directions`).
fn by_elevation(vol: &DensityVolume, desc: &BakeDesc) {
    use rayon::prelude::*;
    let bands = [
        (0.9, 1.0),
        (0.7, 0.9),
        (0.5, 0.7),
        (0.3, 0.5),
        (0.15, 0.3),
        (0.0, 0.15),
    ];
    // Per band: directions, Σ ΔT², Σ T, Σ ρ ΔT.
    let mut sums = [(0usize, 0.0f64, 0.0f64, 0.0f64); 6];
    let (w, h) = (vol.width, vol.height);
    let mut sweep = vec![0.0; vol.voxels()];
    let rho_sum: f64 = vol.data.iter().map(|r| *r as f64).sum();
    for d in &desc.directions {
        if d.z <= 0.0 || d.x <= 0.0 || d.y < 0.0 {
            continue;
        }
        let Some(b) = bands.iter().position(|(lo, hi)| d.z >= *lo && d.z <= *hi) else {
            continue;
        };
        transmittance_all(vol, &desc.march, desc.walk(), *d, &mut sweep);
        let march: Vec<f64> = (0..vol.voxels())
            .into_par_iter()
            .map(|v| transmittance(vol, &desc.march, [v % w, (v / w) % h, v / (w * h)], *d))
            .collect();
        let s = &mut sums[b];
        s.0 += 1;
        for ((a, m), r) in sweep.iter().zip(&march).zip(&vol.data) {
            s.1 += (a - m).powi(2);
            s.2 += m;
            s.3 += (a - m) * *r as f64;
        }
    }
    let n = vol.voxels() as f64;
    for ((lo, hi), (count, sq, t, dw)) in bands.iter().zip(sums) {
        if count == 0 {
            continue;
        }
        let c = count as f64;
        println!(
            "  ω_z in [{lo:.2}, {hi:.2}]: {count:3} directions, RMS ΔT {:.4}, mean T {:.3}, density-weighted mean ΔT {:+.5}",
            (sq / (c * n)).sqrt(),
            t / (c * n),
            dw / (c * rho_sum.max(f64::MIN_POSITIVE))
        );
    }
}
