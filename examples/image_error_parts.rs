//! Where the sweep's image error comes from: the default scene's voxel light from the CPU
//! march and the CPU sweep (f64) rendered on the GPU like `furprt accuracy` renders it (texture
//! mode, f32 storage, 320 × 256, the skin black), against the render of the 16384-direction
//! ground truth (`examples/common/truth.rs`).
//!
//! A bake's image error `e_B` is the march's `e_M` plus the bake's deviation `d` from the
//! march's image, so `|e_B|² = |e_M|² + 2⟨e_M, d⟩ + |d|²`: the deviation raises the error by
//! its size (the "uncorrelated" column, `√(|e_M|² + |d|²)`) and, where it leans the same way as
//! the march's own error, by the correlation term too. Per budget this prints the image error,
//! `|d|` against the march's image, the mean of `d`, the correlation of `d` with `e_M`, and the
//! voxel light's mean change weighted by density (the fur the image shows) and unweighted.
//! With `HYBRID` > 0 it also renders the sweep of that budget below shell `k` and the march
//! from `k` up, to show which shells the deviation comes from.
//!
//! `cargo run --release --example image_error_parts -- [BUDGETS] [ENVS] [HYBRID] [STEEP]`,
//! default `-- 8,16,32 green,constant,probe 8 0.5` (STEEP: `bake.sweep_steep`; 0 reads along
//! every direction, as the sweep did before steep directions walked to the top).

use anyhow::{Context as _, Result};
use furprt::bake::{bake_cpu, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::gpu::{Context, ContextDesc};
use furprt::render::{Mode, Offscreen, SceneView};
use furprt::scene::{BakeMethod, Storage};
use furprt::sh::Basis;

#[path = "common/truth.rs"]
mod truth;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 256;

/// The linear RGB of one frame lit by `light` (one value per voxel).
fn render(
    ctx: &Context,
    scene: &furprt::Scene,
    vol: &DensityVolume,
    light: &[f64],
) -> Result<Vec<f64>> {
    let t = Transfer::from_light(vol, light.to_vec());
    let mut off = Offscreen::new(ctx, vol, &t, Storage::F32, WIDTH, HEIGHT, &[Mode::Texture])?;
    let frame = SceneView::from_scene(scene).frame(&[1.0], Mode::Texture, WIDTH, HEIGHT);
    let pixels = off.render(ctx, &frame, true);
    off.destroy(ctx)?;
    let rgba = pixels?.1.context("no pixels read back")?.rgba;
    Ok(rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
        .collect())
}

fn norm(a: &[f64]) -> f64 {
    a.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let budgets: Vec<f64> = args
        .first()
        .map_or("8,16,32", String::as_str)
        .split(',')
        .map(|b| b.parse().context("a budget"))
        .collect::<Result<_>>()?;
    let names: Vec<&str> = args
        .get(1)
        .map_or("green,constant,probe", String::as_str)
        .split(',')
        .collect();
    let hybrid: f64 = args.get(2).map_or(Ok(8.0), |b| b.parse())?;
    let steep: f64 = args
        .get(3)
        .map_or(Ok(furprt::bake::sweep::DEFAULT_STEEP), |b| b.parse())?;

    let mut scene = furprt::Scene::default();
    scene.render.skin_colour = [0.0; 3]; // as `furprt accuracy`: the image error is the fur's
    let vol = DensityVolume::from_scene(&scene);
    let envs = furprt::accuracy::environments()?;
    let truths = truth::ground_truths(&scene, &vol, &envs)?;
    let ctx = Context::new(&ContextDesc::default())?;
    let basis = Basis::new(scene.bake.bands as usize);
    let plane = vol.width * vol.height;
    let bake = |method: BakeMethod, budget: f64| -> Result<(BakeDesc, Transfer)> {
        let mut s = scene.clone();
        s.bake.method = method;
        s.bake.sweep_budget = budget;
        s.bake.sweep_steep = steep;
        let desc = BakeDesc::from_scene(&s)?;
        let t = bake_cpu(&vol, &desc, &|_| {})?;
        Ok((desc, t))
    };
    let (desc, march_t) = bake(BakeMethod::March, 8.0)?;
    let sweeps: Vec<Transfer> = budgets
        .iter()
        .map(|&b| Ok(bake(BakeMethod::Sweep, b)?.1))
        .collect::<Result<_>>()?;
    let hybrid_t = match hybrid > 0.0 {
        true => Some(bake(BakeMethod::Sweep, hybrid)?.1),
        false => None,
    };
    let weighted = |l: &[f64]| -> f64 { l.iter().zip(&vol.data).map(|(a, r)| a * *r as f64).sum() };
    for (n, name) in names.iter().enumerate() {
        let i = envs
            .iter()
            .position(|(e, _)| e == name)
            .with_context(|| format!("no environment {name}"))?;
        let coeffs = envs[i].1.project(&basis, &desc.directions);
        let truth_img = render(&ctx, &scene, &vol, &truths[i])?;
        let march = march_t.light(&coeffs);
        let march_img = render(&ctx, &scene, &vol, &march)?;
        let e = diff(&march_img, &truth_img);
        let (en, tn, sum) = (norm(&e), norm(&truth_img), truth_img.iter().sum::<f64>());
        println!(
            "{name}: march image error {:.4} % (mean {:+.4} %)",
            100.0 * en / tn,
            100.0 * e.iter().sum::<f64>() / sum
        );
        println!("  budget  image error  |d| vs march  mean of d  corr(d, e_M)  uncorrelated  voxel bias (density-weighted, plain)");
        for (b, t) in budgets.iter().zip(&sweeps) {
            let light = t.light(&coeffs);
            let img = render(&ctx, &scene, &vol, &light)?;
            let d = diff(&img, &march_img);
            let dn = norm(&d);
            let dot: f64 = d.iter().zip(&e).map(|(x, y)| x * y).sum();
            let total = |l: &[f64]| l.iter().sum::<f64>();
            println!(
                "  {b:>6}  {:>9.4} %  {:>10.4} %  {:>+8.4} %  {:>+12.3}  {:>10.4} %  {:>+8.4} %, {:>+8.4} %",
                100.0 * norm(&diff(&img, &truth_img)) / tn,
                100.0 * dn / tn,
                100.0 * d.iter().sum::<f64>() / sum,
                dot / (dn * en).max(f64::MIN_POSITIVE),
                100.0 * (en * en + dn * dn).sqrt() / tn,
                100.0 * (weighted(&light) - weighted(&march)) / weighted(&march),
                100.0 * (total(&light) - total(&march)) / total(&march),
            );
        }
        if n == 0 {
            // Each shell's voxel light against the ground truth (relative to that shell's RMS
            // ground-truth light), top down: where the reads smooth the quadrature's noise.
            let lights: Vec<Vec<f64>> = sweeps.iter().map(|t| t.light(&coeffs)).collect();
            print!("  shell  march");
            for b in &budgets {
                print!("  budget {b:<3}");
            }
            println!("   (voxel light against the ground truth, per shell)");
            let rms = |l: &[f64], t: &[f64]| {
                (l.iter().zip(t).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
                    / t.iter().map(|b| b * b).sum::<f64>().max(f64::MIN_POSITIVE))
                .sqrt()
            };
            for s in (0..vol.shells).rev() {
                let r = s * plane..(s + 1) * plane;
                let t = &truths[i][r.clone()];
                print!("  {s:>5} {:>6.3} %", 100.0 * rms(&march[r.clone()], t));
                for l in &lights {
                    print!("  {:>8.3} %", 100.0 * rms(&l[r.clone()], t));
                }
                println!();
            }
        }
        if let Some(t) = &hybrid_t {
            let sweep = t.light(&coeffs);
            println!("  budget {hybrid} below shell k, the march from k up:");
            for k in (0..=vol.shells).step_by(4) {
                let mixed: Vec<f64> = (0..vol.voxels())
                    .map(|v| if v / plane < k { sweep[v] } else { march[v] })
                    .collect();
                let img = render(&ctx, &scene, &vol, &mixed)?;
                println!(
                    "    k = {k:2}: image error {:.4} %, |d| vs march {:.4} %",
                    100.0 * norm(&diff(&img, &truth_img)) / tn,
                    100.0 * norm(&diff(&img, &march_img)) / tn
                );
            }
        }
    }
    Ok(())
}
