//! Clustered PCA of the transfer against plain SH on a scene (the default without one): the
//! voxel light's relative RMSE under Green's light against the ground truth `furprt accuracy`
//! uses (the exact march over 16384 directions, no SH), with the values stored per voxel and
//! the CPU times of the compression and of one frame's light. A Markdown table on stdout
//! (docs/compression.md). Then whether a band count per shell would store less at the same
//! error (module note in [`per_shell`]), and the same for a weight count per shell
//! ([`per_shell_weights`]) and for clusters found shell by shell ([`per_shell_clusters`]).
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
    let mut five = None;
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
        } else {
            five = Some((t, e));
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
    per_shell(&t, &e, &truth);
    per_shell_weights(&t, &e, &truth, scene.seed)?;
    per_shell_clusters(&t, &e, &truth, scene.seed)?;
    println!();
    println!(
        "| bands | compress.shell_tolerance | values per voxel (whole layers) | light rel. RMSE |"
    );
    println!("|---|---|---|---|");
    if let Some((t5, e5)) = &five {
        shell_rule(t5, e5, &truth);
    }
    shell_rule(&t, &e, &truth);
    Ok(())
}

/// Per-shell band counts against one count for all: each shell `s` (`n_s` voxels) may use its
/// own `b_s ≤ 8` (the first `b_s²` coefficients of the 8-band bake) at a cost of
/// `4·ceil(b_s²/4)` stored values per voxel (whole layers, what a frame fetches). For each
/// Lagrange multiplier `λ` every shell picks the `b` minimising its squared light error plus
/// `λ n_s 4 ceil(b²/4)`, which traces the best per-shell frontier of (values per voxel, light
/// error); printed against the one-count frontier at the errors of 3 to 8 bands for all.
fn per_shell(t: &furprt::bake::Transfer, e: &[f64], truth: &[f64]) {
    let k = t.num_coeffs();
    let plane = t.width * t.height;
    let den: f64 = truth.iter().map(|g| g * g).sum();
    let cost = |b: usize| 4 * (b * b).div_ceil(4);
    // err[s][b - 1]: shell s's squared error at b bands.
    let err: Vec<Vec<f64>> = (0..t.shells)
        .map(|s| {
            (1..=t.bands)
                .map(|b| {
                    let kb = b * b;
                    (0..plane)
                        .map(|p| {
                            let v = s * plane + p;
                            let tv = &t.data[v * k..v * k + kb];
                            let l: f64 = tv.iter().zip(e).map(|(x, y)| x * y).sum();
                            (l - truth[v]).powi(2)
                        })
                        .sum()
                })
                .collect()
        })
        .collect();
    println!();
    println!("| bands for all | values per voxel | light rel. RMSE | per-shell bands at no more error | values per voxel |");
    println!("|---|---|---|---|---|");
    // Option o is o + 1 bands.
    let layers = |o: usize| cost(o + 1);
    for (o, values, g, per, pick) in lagrange_frontier(&err, den, &layers, 0..=t.bands - 1) {
        let b = o + 1;
        if b < 3 {
            continue;
        }
        let mut counts = vec![0; t.bands + 1];
        for &o in &pick {
            counts[o + 1] += 1;
        }
        let list: Vec<String> = (1..=t.bands)
            .filter(|&b| counts[b] > 0)
            .map(|b| format!("{} × {b}", counts[b]))
            .collect();
        println!(
            "| {b} | {values} | {g:.4} | {} shells | {per:.1} ({:.0} %) |",
            list.join(", "),
            100.0 * per / values as f64
        );
    }
}

/// The cheapest per-shell choice at no more error than one choice for all: `err[s][o]` is
/// shell `s`'s squared light error at option `o`, `cost(o)` its stored values per voxel; for
/// each Lagrange multiplier every shell picks the option minimising error plus `λ·cost`. Per
/// option `o` for all: `(o, its values, its rel. RMSE, the per-shell values, the per-shell
/// picks)`.
fn lagrange_frontier(
    err: &[Vec<f64>],
    den: f64,
    cost: &dyn Fn(usize) -> usize,
    options: std::ops::RangeInclusive<usize>,
) -> Vec<(usize, usize, f64, f64, Vec<usize>)> {
    let shells = err.len() as f64;
    let mut front: Vec<(f64, f64, Vec<usize>)> = vec![];
    let mut lambda = 1e-12;
    while lambda < 1e6 {
        let pick: Vec<usize> = err
            .iter()
            .map(|r| {
                options
                    .clone()
                    .min_by(|&a, &b| {
                        let f = |o: usize| r[o] / den + lambda * cost(o) as f64;
                        f(a).total_cmp(&f(b))
                    })
                    .unwrap_or(*options.end())
            })
            .collect();
        let values = pick.iter().map(|&o| cost(o)).sum::<usize>() as f64 / shells;
        let e2: f64 = pick.iter().zip(err).map(|(&o, r)| r[o]).sum();
        front.push((values, (e2 / den).sqrt(), pick));
        lambda *= 1.25;
    }
    options
        .filter_map(|o| {
            let g = (err.iter().map(|r| r[o]).sum::<f64>() / den).sqrt();
            let best = front
                .iter()
                .filter(|f| f.1 <= g * (1.0 + 1e-9))
                .min_by(|a, b| a.0.total_cmp(&b.0))?;
            Some((o, cost(o), g, best.0, best.2.clone()))
        })
        .collect()
}

/// Per-shell weight counts `M_s` over one set of 16 clusters: the PCA bases are nested (the
/// first `M_s` vectors of the 31-vector basis are the `M_s` basis), so one compression with
/// `M = 31` gives every shell's light error at every `M_s`, at `4·ceil((M_s + 1)/4)` stored
/// values per voxel (whole layers).
fn per_shell_weights(
    t: &furprt::bake::Transfer,
    e: &[f64],
    truth: &[f64],
    seed: u64,
) -> anyhow::Result<()> {
    let full = 31;
    let c = compress(
        t,
        &CpcaDesc {
            clusters: 16,
            weights: full,
            iterations: 20,
            refine: 0,
            seed,
        },
    )?;
    let proj: Vec<f64> = (0..c.clusters)
        .flat_map(|k| (0..=full).map(move |j| (k, j)))
        .map(|(k, j)| c.table.row(k, j).iter().zip(e).map(|(x, y)| x * y).sum())
        .collect();
    let plane = t.width * t.height;
    let den: f64 = truth.iter().map(|g| g * g).sum();
    let err: Vec<Vec<f64>> = (0..t.shells)
        .map(|s| {
            let mut by_m = vec![0.0; full + 1];
            for p in 0..plane {
                let v = s * plane + p;
                let k = c.ids[v] as usize;
                let mut light = proj[k * (full + 1)];
                by_m[0] += (light - truth[v]).powi(2);
                for j in 0..full {
                    light += c.w[v * full + j] * proj[k * (full + 1) + j + 1];
                    by_m[j + 1] += (light - truth[v]).powi(2);
                }
            }
            by_m
        })
        .collect();
    let cost = |m: usize| 4 * (m + 1).div_ceil(4);
    println!();
    println!("| CPCA 16 × M for all | values per voxel | light rel. RMSE | per-shell M at no more error: values per voxel |");
    println!("|---|---|---|---|");
    for (m, values, g, per, _) in lagrange_frontier(&err, den, &cost, 0..=full) {
        if [3, 7, 11, 15, 23, 31].contains(&m) {
            println!(
                "| {m} | {values} | {g:.4} | {per:.1} ({:.0} %) |",
                100.0 * per / values as f64
            );
        }
    }
    Ok(())
}

/// Clusters found shell by shell (each shell's voxels compressed on their own, `C_s` clusters
/// each) against clusters over the whole volume, at the same total cluster count and the same
/// `M`: whether the sparse tips and the dense undercoat want clusters of their own.
fn per_shell_clusters(
    t: &furprt::bake::Transfer,
    e: &[f64],
    truth: &[f64],
    seed: u64,
) -> anyhow::Result<()> {
    let plane = t.width * t.height;
    let k = t.num_coeffs();
    let desc = |clusters, weights| CpcaDesc {
        clusters,
        weights,
        iterations: 20,
        refine: 0,
        seed,
    };
    println!();
    println!("| M | clusters over the volume | light rel. RMSE | clusters per shell (total) | light rel. RMSE |");
    println!("|---|---|---|---|---|");
    for weights in [8, 16] {
        for per in [1usize, 2, 8] {
            let total = per * t.shells;
            let whole = compress(t, &desc(total, weights))?.light(e);
            let mut shelled = Vec::with_capacity(truth.len());
            for s in 0..t.shells {
                let one = furprt::bake::Transfer {
                    width: t.width,
                    height: t.height,
                    shells: 1,
                    bands: t.bands,
                    data: t.data[s * plane * k..(s + 1) * plane * k].to_vec(),
                };
                shelled.extend(compress(&one, &desc(per, weights))?.light(e));
            }
            println!(
                "| {weights} | {total} | {:.4} | {per} ({total}) | {:.4} |",
                rel_rmse(&whole, truth),
                rel_rmse(&shelled, truth)
            );
        }
    }
    Ok(())
}

/// The rule `[compress] shell_tolerance` applies (`transfer::ShellBands::choose`, against the
/// bake's own full bands, no ground truth): its stored values and its error against the
/// ground truth, at a few tolerances.
fn shell_rule(t: &furprt::bake::Transfer, e: &[f64], truth: &[f64]) {
    for tol in [0.0, 0.005, 0.01, 0.02, 0.05] {
        let b = furprt::transfer::ShellBands::choose(t, e, tol);
        let light = b.truncate(t).light(e);
        println!(
            "| {} | {tol} | {:.1} | {:.4} |",
            t.bands,
            b.values_per_voxel(),
            rel_rmse(&light, truth)
        );
    }
}
