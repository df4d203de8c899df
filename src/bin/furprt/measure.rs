//! `furprt accuracy`, `furprt env-bands` and `furprt coverage-error`: measurements against
//! ground truth and exact answers (computed in the library; formatted here).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use furprt::fur::coverage_error::{approximation_errors, random_hairs, splat_cost};
use furprt::light::Environment;
use furprt::scene::CoverageMode;

use crate::args::GpuArgs;
use crate::common::{context, fail_on_validation, load_scene, scene_dir, write_text};

/// `furprt accuracy`'s options.
#[derive(clap::Args)]
pub struct AccuracyArgs {
    pub scene: Option<PathBuf>,
    #[arg(short, long)]
    pub output: PathBuf,
    /// Measure nothing: read DIR/results.csv and write results.md and the plots again.
    #[arg(long)]
    pub replot: bool,
    /// SH band counts to sweep.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5,6,7,8")]
    pub bands: Vec<usize>,
    /// Direction counts to sweep.
    #[arg(long, value_delimiter = ',', default_value = "64,256,1024,4096")]
    pub directions: Vec<usize>,
    /// Optical-path methods to sweep: sweep (the fast approximation), march (the paper's).
    #[arg(long, value_delimiter = ',', default_value = "sweep,march")]
    pub methods: Vec<String>,
    /// Walk budgets (`bake.sweep_budget`, texel steps) to measure the sweep at, e.g. `1,8`.
    #[arg(long, value_delimiter = ',', default_value = "8")]
    pub sweep_budgets: Vec<f64>,
    /// Environments to measure (default: all six), e.g. `green`.
    #[arg(long, value_delimiter = ',')]
    pub envs: Vec<String>,
    /// SH windows to light each bake with (none, hanning), each its own row, e.g.
    /// `none,hanning`.
    #[arg(long, value_delimiter = ',', default_value = "none")]
    pub windows: Vec<String>,
    /// Transfer forms to measure each bake in: none (the coefficients), cpca (clustered PCA at
    /// every --clusters × --weights with fewer values than the coefficients), e.g. `none,cpca`.
    #[arg(long, value_delimiter = ',', default_value = "none")]
    pub compress: Vec<String>,
    /// Cluster counts of the cpca forms.
    #[arg(long, value_delimiter = ',', default_value = "16")]
    pub clusters: Vec<usize>,
    /// Weight counts of the cpca forms (values stored per voxel: weights + 1).
    #[arg(long, value_delimiter = ',', default_value = "8,16,24")]
    pub weights: Vec<usize>,
    /// Render size for frame times and image errors.
    #[arg(long, default_value_t = 320)]
    pub width: u32,
    #[arg(long, default_value_t = 256)]
    pub height: u32,
    #[command(flatten)]
    pub gpu: GpuArgs,
}

pub fn accuracy(a: AccuracyArgs) -> Result<()> {
    let AccuracyArgs {
        scene,
        output,
        replot,
        bands,
        directions,
        methods,
        sweep_budgets,
        envs,
        windows,
        compress,
        clusters,
        weights,
        width,
        height,
        gpu,
    } = a;
    if replot {
        let path = output.join("results.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let rows = furprt::accuracy::parse_csv(&text, &path.display().to_string())?;
        write_text(&output, "results.md", &furprt::accuracy::markdown(&rows))?;
        write_plots(&output, &rows)?;
        eprintln!(
            "accuracy: {} rows replotted into {}",
            rows.len(),
            output.display()
        );
        return Ok(());
    }
    let scene = load_scene(scene.as_deref())?;
    // The options are checked before anything is created or a device is opened.
    let methods = methods
        .iter()
        .map(|m| match m.as_str() {
            "sweep" => Ok(furprt::scene::BakeMethod::Sweep),
            "march" => Ok(furprt::scene::BakeMethod::March),
            other => Err(anyhow::anyhow!(
                "--methods: {other:?} is not a method (allowed: sweep, march)"
            )),
        })
        .collect::<Result<Vec<_>>>()?;
    let windows = windows
        .iter()
        .map(|w| {
            furprt::light::ShWindow::from_name(w).ok_or_else(|| {
                anyhow::anyhow!("--windows: {w:?} is not a window (allowed: none, hanning)")
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let compress = compress
        .iter()
        .map(|c| {
            furprt::accuracy::Compression::from_name(c).ok_or_else(|| {
                anyhow::anyhow!("--compress: {c:?} is not a form (allowed: none, cpca)")
            })
        })
        .collect::<Result<Vec<_>>>()?;
    if let Some(c) = clusters.iter().find(|&&c| !(1..=2048).contains(&c)) {
        anyhow::bail!("--clusters: {c} is out of range; allowed: 1 ..= 2048");
    }
    std::fs::create_dir_all(&output).with_context(|| format!("creating {}", output.display()))?;
    let ctx = context(&gpu)?;
    let desc = furprt::accuracy::SweepDesc {
        bands,
        directions,
        methods,
        sweep_budgets,
        envs,
        windows,
        compress,
        clusters,
        weights,
        width,
        height,
        ..Default::default()
    };
    let t0 = Instant::now();
    let rows = furprt::accuracy::sweep(&ctx, &scene, &desc, &|m| eprintln!("accuracy: {m}"))?;
    fail_on_validation(&ctx)?;
    write_text(&output, "results.csv", &furprt::accuracy::csv(&rows))?;
    write_text(&output, "results.md", &furprt::accuracy::markdown(&rows))?;
    write_plots(&output, &rows)?;
    eprintln!(
        "accuracy: {} rows in {:.0} s; wrote {}",
        rows.len(),
        t0.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}

/// `plot-<env>.png` for every environment of `rows`.
fn write_plots(dir: &std::path::Path, rows: &[furprt::accuracy::Row]) -> Result<()> {
    for env in furprt::accuracy::env_names(rows) {
        let img = furprt::accuracy::plot(rows, env, 1280, 540)?;
        furprt::output::sheet::write_sheet(&dir.join(format!("plot-{env}.png")), &img)?;
    }
    Ok(())
}

pub fn env_bands(scene: Option<PathBuf>, max_bands: usize) -> Result<()> {
    let dir = scene_dir(scene.as_deref());
    let scene = load_scene(scene.as_deref())?;
    let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
    let max_bands = max_bands.clamp(1, 64);
    println!(
        "environment {:?} (Gauss-Legendre 200 x 400 product rule)",
        scene.environment.kind
    );
    for (i, f) in furprt::light::band_energy(&env, max_bands, 200)
        .iter()
        .enumerate()
    {
        println!(
            "  {:2} bands: {:.4} of the energy, projected environment off by {:.4} (relative L2)",
            i + 1,
            f,
            (1.0 - f).max(0.0).sqrt()
        );
    }
    Ok(())
}

/// Prints the paper's approximations against the exact areas, and their cost.
pub fn coverage_error(steps: usize) {
    let e = approximation_errors(steps);
    let steps = e.steps;
    println!("eq. 1 chord (Harris-Stocker), d/r in (0, 2], {steps} steps:");
    println!(
        "  max relative error {:.4} % (at d/r = {:.3}), max abs error {:.5} r^2",
        100.0 * e.chord_rel,
        e.chord_at,
        e.chord_abs
    );
    println!(
        "eq. 2 wedge (quarter circle of mean side), corners inside the circle, {steps}x{steps}:"
    );
    println!(
        "  max abs error {:.5} r^2 ({:.2} % of the circle), max relative error {:.1} % (at corner offset {:.3}, {:.3} r)",
        e.wedge_abs,
        100.0 * e.wedge_abs / std::f64::consts::PI,
        100.0 * e.wedge_rel,
        e.wedge_at.0,
        e.wedge_at.1
    );
    let n = e.texel_centres;
    println!("four-case texel coverage vs exact, diameters 0.1..1 texel, {n}x{n} centres:");
    println!(
        "  max abs error {:.5} of a texel (at centre ({:.3}, {:.3}), diameter {:.2})",
        e.texel_abs, e.texel_worst.0, e.texel_worst.1, e.texel_worst.2
    );
    let hairs = random_hairs(200_000);
    let (approx_ns, approx_n) = splat_cost(CoverageMode::Approximate, &hairs, 5);
    let (exact_ns, exact_n) = splat_cost(CoverageMode::Exact, &hairs, 5);
    println!("cost per hair-texel (200000 hairs, diameters 0.1..1, best of 5):");
    println!("  approximate {approx_ns:.1} ns ({approx_n} texels), exact {exact_ns:.1} ns ({exact_n} texels), exact / approximate = {:.2}", exact_ns / approx_ns);
}
