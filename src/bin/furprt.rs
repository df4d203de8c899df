//! The furprt command line.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use furprt::bake::{self, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::output;
use furprt::scene::{Scene, DEFAULT_SCENE_TOML};
use furprt::sh::Basis;

#[derive(Parser)]
#[command(
    name = "furprt",
    version,
    about = "Real-time fur with precomputed radiance transfer"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Device {
    Cpu,
    Gpu,
}

#[derive(clap::Args, Clone, Debug)]
struct GpuArgs {
    /// Vulkan device to use: a case-insensitive part of its name (also `FURPRT_DEVICE`).
    #[arg(long = "gpu", value_name = "NAME")]
    name: Option<String>,
    /// Enable the Khronos validation layer and synchronization validation.
    #[arg(long)]
    validate: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Print the default scene (commented) or the resolved form of a scene file.
    Scene {
        /// Print the embedded default scene, with a comment on every field.
        #[arg(long)]
        print_default: bool,
        /// A scene file to check and print in full.
        scene: Option<PathBuf>,
    },
    /// Bake the density volume and SH transfer to a multi-layer OpenEXR file.
    Bake {
        /// Scene file (default: the embedded default scene).
        scene: Option<PathBuf>,
        /// Where the bake runs.
        #[arg(long, value_enum, default_value = "cpu")]
        device: Device,
        /// Output .exr path (optional with --check).
        #[arg(short, long, required_unless_present = "check")]
        output: Option<PathBuf>,
        /// Worker threads for the CPU bake (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Bake on both the CPU and the GPU and print the largest difference.
        #[arg(long)]
        check: bool,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// List the Vulkan devices and what each lacks for furprt.
    Devices,
    /// Bake on the CPU and write a PNG contact sheet: each shell's density beside the light
    /// reaching it under the scene's environment.
    Sheet {
        scene: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        threads: Option<usize>,
        /// Pixels per texel.
        #[arg(long, default_value_t = 2)]
        scale: u32,
    },
    /// Measure the paper's coverage approximations (eq. 1 chord, eq. 2 wedge, and the
    /// four-case texel coverage) against the exact areas.
    CoverageError {
        /// Samples per axis of the sweep.
        #[arg(long, default_value_t = 400)]
        steps: usize,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("furprt: {e:#}");
        std::process::exit(1);
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    Ok(match path {
        Some(p) => Scene::load(p)?,
        None => Scene::from_toml(DEFAULT_SCENE_TOML, "<default scene>")?,
    })
}

/// Refuses an output path that cannot be written before any work is done.
fn check_output(path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("{}: is a directory, expected a file path", path.display());
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            bail!(
                "{}: the folder {} does not exist",
                path.display(),
                parent.display()
            );
        }
    }
    Ok(())
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads = 0 is out of range; allowed: 1 or more");
        }
        b = b.num_threads(n);
    }
    b.build().context("creating the worker thread pool")
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} voxels ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Builds the volume and bakes it on the CPU, with a progress bar; returns the bake seconds.
fn bake_scene(
    scene: &Scene,
    pool: &rayon::ThreadPool,
) -> Result<(DensityVolume, BakeDesc, Transfer, f64)> {
    let t0 = Instant::now();
    let vol = pool.install(|| DensityVolume::from_scene(scene));
    eprintln!(
        "fur volume: {}×{}×{} voxels, {} hairs in {} layers, {:.2} s",
        vol.width,
        vol.height,
        vol.shells,
        scene.layers.iter().map(|l| l.count as u64).sum::<u64>(),
        scene.layers.len(),
        t0.elapsed().as_secs_f64()
    );
    let desc = BakeDesc::from_scene(scene)?;
    let bar = progress_bar(vol.voxels() as u64, "baking (cpu)");
    let t1 = Instant::now();
    let transfer = pool.install(|| bake::bake_cpu(&vol, &desc, &|n| bar.set_position(n)))?;
    let secs = t1.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "cpu bake: {} voxels × {} directions × {} coefficients in {:.2} s on {} threads",
        vol.voxels(),
        desc.directions.len(),
        transfer.num_coeffs(),
        secs,
        pool.current_num_threads()
    );
    Ok((vol, desc, transfer, secs))
}

/// The GPU bake with a progress bar; returns the transfer, the bake seconds and the device.
fn gpu_bake(scene: &Scene, vol: &DensityVolume, args: &GpuArgs) -> Result<(Transfer, f64, String)> {
    let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
        validation: args.validate,
        device_name: args.name.clone(),
    })?;
    let desc = BakeDesc::from_scene(scene)?;
    let bar = progress_bar(vol.voxels() as u64, "baking (gpu)");
    let t0 = Instant::now();
    let t = bake::gpu::bake_gpu(&ctx, vol, &desc, scene.bake.storage, &|n| {
        bar.set_position(n)
    })?;
    let secs = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "gpu bake: {} voxels × {} directions × {} coefficients in {secs:.2} s on {} ({:?} storage)",
        vol.voxels(),
        desc.directions.len(),
        t.num_coeffs(),
        ctx.device_name,
        scene.bake.storage
    );
    let messages = ctx.take_validation_messages();
    if !messages.is_empty() {
        bail!(
            "validation reported {} message(s):\n{}",
            messages.len(),
            messages.join("\n")
        );
    }
    Ok((t, secs, ctx.device_name.clone()))
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Scene {
            print_default,
            scene,
        } => {
            if print_default {
                print!("{DEFAULT_SCENE_TOML}");
            } else {
                print!("{}", load_scene(scene.as_deref())?.to_toml());
            }
        }
        Command::Bake {
            scene,
            device,
            output,
            threads,
            check,
            gpu,
        } => {
            let scene = load_scene(scene.as_deref())?;
            if let Some(o) = &output {
                check_output(o)?;
            }
            let pool = thread_pool(threads)?;
            let (vol, transfer) = if check {
                let (vol, _, cpu, cpu_s) = bake_scene(&scene, &pool)?;
                let (gpu_t, gpu_s, name) = gpu_bake(&scene, &vol, &gpu)?;
                let max_t = cpu.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let max_d = cpu
                    .data
                    .iter()
                    .zip(&gpu_t.data)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                println!(
                    "check: max |gpu - cpu| = {max_d:.3e} ({:.3e} of max |t| = {max_t:.4}); storage {:?}; cpu {cpu_s:.2} s, gpu {gpu_s:.2} s on {name}",
                    max_d / max_t.max(1e-300),
                    scene.bake.storage,
                );
                match device {
                    Device::Cpu => (vol, cpu),
                    Device::Gpu => (vol, gpu_t),
                }
            } else {
                match device {
                    Device::Cpu => {
                        let (vol, _, t, _) = bake_scene(&scene, &pool)?;
                        (vol, t)
                    }
                    Device::Gpu => {
                        let vol = pool.install(|| DensityVolume::from_scene(&scene));
                        let (t, _, _) = gpu_bake(&scene, &vol, &gpu)?;
                        (vol, t)
                    }
                }
            };
            if let Some(o) = &output {
                output::exr::write_bake(o, &vol, &transfer)?;
                eprintln!("wrote {}", o.display());
            }
        }
        Command::Devices => {
            for d in furprt::gpu::list_devices()? {
                let status = if d.missing.is_empty() {
                    "usable".to_string()
                } else {
                    format!("lacks {}", d.missing.join(", "))
                };
                println!(
                    "{} ({}, Vulkan {}, {}): {status}",
                    d.name, d.kind, d.api_version, d.driver
                );
            }
        }
        Command::Sheet {
            scene,
            output,
            threads,
            scale,
        } => {
            let scene = load_scene(scene.as_deref())?;
            check_output(&output)?;
            let pool = thread_pool(threads)?;
            let (vol, desc, transfer, _) = bake_scene(&scene, &pool)?;
            let env = Environment::from_desc(&scene.environment);
            let e = env.project(&Basis::new(desc.bands), &desc.directions);
            let light = transfer.light(&e);
            let sheet_desc = output::sheet::SheetDesc {
                scale,
                ..Default::default()
            };
            let img = output::sheet::render_sheet(&vol, &light, &sheet_desc)?;
            output::sheet::write_sheet(&output, &img)?;
            eprintln!("wrote {}", output.display());
        }
        Command::CoverageError { steps } => coverage_error(steps.max(2)),
    }
    Ok(())
}

/// Sweeps the approximations against the exact areas and prints the largest errors.
fn coverage_error(steps: usize) {
    use furprt::fur::coverage::*;
    use furprt::scene::CoverageMode;

    // Eq. 1 over d/r ∈ (0, 2].
    let (mut chord_abs, mut chord_rel, mut chord_at) = (0.0f64, 0.0f64, 0.0);
    for i in 1..=steps {
        let d = 2.0 * i as f64 / steps as f64;
        let (a, e) = (chord_approx(1.0, d), exact_chord(1.0, d));
        let err = (a - e).abs();
        if err / e > chord_rel {
            chord_rel = err / e;
            chord_at = d;
        }
        chord_abs = chord_abs.max(err);
    }
    // Eq. 2 over corners (dx, dy) inside the unit circle; side lengths from the exact circle.
    let (mut wedge_abs, mut wedge_rel, mut wedge_at) = (0.0f64, 0.0f64, (0.0, 0.0));
    for i in 0..steps {
        for j in 0..steps {
            let (dx, dy) = (i as f64 / steps as f64, j as f64 / steps as f64);
            if dx * dx + dy * dy >= 1.0 {
                continue;
            }
            let s1 = (1.0 - dx * dx).sqrt() - dy;
            let s2 = (1.0 - dy * dy).sqrt() - dx;
            let (a, e) = (wedge_approx(s1, s2), exact_wedge(1.0, dx, dy));
            let err = (a - e).abs();
            wedge_abs = wedge_abs.max(err);
            if e > 1e-9 && err / e > wedge_rel {
                wedge_rel = err / e;
                wedge_at = (dx, dy);
            }
        }
    }
    // Whole-texel coverage: centres over a texel, diameters up to 1 texel.
    let mut texel_abs = 0.0f64;
    let mut worst = (0.0, 0.0, 0.0);
    let n = steps.min(120);
    for wi in 1..=10 {
        let r = 0.05 * wi as f64;
        for i in 0..n {
            for j in 0..n {
                let (cx, cy) = (i as f64 / n as f64, j as f64 / n as f64);
                let mut approx = std::collections::HashMap::new();
                splat(CoverageMode::Approximate, cx, cy, r, |x, y, a| {
                    approx.insert((x, y), a);
                });
                for y in -1..=1 {
                    for x in -1..=1 {
                        let e = exact_rect_area(
                            cx,
                            cy,
                            r,
                            x as f64,
                            y as f64,
                            x as f64 + 1.0,
                            y as f64 + 1.0,
                        );
                        let a = approx.get(&(x, y)).copied().unwrap_or(0.0);
                        if (a - e).abs() > texel_abs {
                            texel_abs = (a - e).abs();
                            worst = (cx, cy, 2.0 * r);
                        }
                    }
                }
            }
        }
    }
    println!("eq. 1 chord (Harris-Stocker), d/r in (0, 2], {steps} steps:");
    println!(
        "  max relative error {:.4} % (at d/r = {chord_at:.3}), max abs error {:.5} r^2",
        100.0 * chord_rel,
        chord_abs
    );
    println!(
        "eq. 2 wedge (quarter circle of mean side), corners inside the circle, {steps}x{steps}:"
    );
    println!(
        "  max abs error {:.5} r^2 ({:.2} % of the circle), max relative error {:.1} % (at corner offset {:.3}, {:.3} r)",
        wedge_abs,
        100.0 * wedge_abs / std::f64::consts::PI,
        100.0 * wedge_rel,
        wedge_at.0,
        wedge_at.1
    );
    println!("four-case texel coverage vs exact, diameters 0.1..1 texel, {n}x{n} centres:");
    println!(
        "  max abs error {:.5} of a texel (at centre ({:.3}, {:.3}), diameter {:.2})",
        texel_abs, worst.0, worst.1, worst.2
    );
}
