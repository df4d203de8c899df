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
use furprt::render::{self, Mode, Offscreen, SceneView};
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

#[derive(clap::Args, Clone, Debug)]
struct ViewArgs {
    /// Image width (default: the scene's render.width).
    #[arg(long)]
    width: Option<u32>,
    /// Image height (default: the scene's render.height).
    #[arg(long)]
    height: Option<u32>,
    /// Reconstruction mode (default: the scene's render.mode).
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Bake again instead of reading or writing the bake cache.
    #[arg(long)]
    no_cache: bool,
    /// Camera position `x,y,z` in world units (default: the scene's camera.position).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    camera_position: Option<[f64; 3]>,
    /// Camera target `x,y,z` (default: the scene's camera.target).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    camera_target: Option<[f64; 3]>,
    /// Vertical field of view in degrees (default: the scene's camera.fov_deg).
    #[arg(long)]
    fov: Option<f64>,
}

/// `x,y,z` → three finite numbers.
fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("`{p}`: {e}")))
        .collect::<std::result::Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("`{s}`: expected three finite numbers x,y,z")),
    }
}

impl ViewArgs {
    /// Applies the camera flags to the scene and checks the result like a scene file.
    fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(p) = self.camera_position {
            scene.camera.position = p;
        }
        if let Some(t) = self.camera_target {
            scene.camera.target = t;
        }
        if let Some(f) = self.fov {
            scene.camera.fov_deg = f;
        }
        scene.validate("command line")?;
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ModeArg {
    Fragment,
    Texture,
    Floor,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Fragment => Mode::Fragment,
            ModeArg::Texture => Mode::Texture,
            ModeArg::Floor => Mode::Floor,
        }
    }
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
        /// Print what the bake leaves out for this scene, and why.
        #[arg(long)]
        explain: bool,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// List the Vulkan devices and what each lacks for furprt.
    Devices,
    /// Render the fur patch to a PNG (tone-mapped) or EXR (linear) image.
    Render {
        scene: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        view: ViewArgs,
        /// Light rotation about the x axis in degrees (0: as in the scene).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        light_angle: f64,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Render the light rotating around the fur (the paper's Figure 5) to a GIF or a folder.
    Animate {
        scene: Option<PathBuf>,
        /// Output .gif, or a folder for numbered PNG frames.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value_t = 24)]
        frames: u32,
        #[command(flatten)]
        view: ViewArgs,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Measure the bake and the frame time of every render mode in one run.
    Bench {
        scene: Option<PathBuf>,
        #[command(flatten)]
        opts: BenchOpts,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Measure every approximation's error against ground truth with its cost, and write
    /// results.csv, results.md and a plot per environment into DIR.
    Accuracy {
        scene: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        /// SH band counts to sweep.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5,6,7,8")]
        bands: Vec<usize>,
        /// Direction counts to sweep.
        #[arg(long, value_delimiter = ',', default_value = "64,256,1024,4096")]
        directions: Vec<usize>,
        /// Optical-path methods to sweep: sweep (the fast approximation), march (the paper's).
        #[arg(long, value_delimiter = ',', default_value = "sweep,march")]
        methods: Vec<String>,
        /// Walk budgets (`bake.sweep_budget`, texel steps) to measure the sweep at, e.g. `1,8`.
        #[arg(long, value_delimiter = ',', default_value = "8")]
        sweep_budgets: Vec<f64>,
        /// Environments to measure (default: all six), e.g. `green`.
        #[arg(long, value_delimiter = ',')]
        envs: Vec<String>,
        /// SH windows to light each bake with (none, hanning), each its own row, e.g.
        /// `none,hanning`.
        #[arg(long, value_delimiter = ',', default_value = "none")]
        windows: Vec<String>,
        /// Render size for frame times and image errors.
        #[arg(long, default_value_t = 320)]
        width: u32,
        #[arg(long, default_value_t = 256)]
        height: u32,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Print how much of the scene's environment each SH band count keeps (energy fraction and
    /// the relative L2 error of the projected environment).
    EnvBands {
        scene: Option<PathBuf>,
        #[arg(long, default_value_t = 16)]
        max_bands: usize,
    },
    /// Write furprt's generated, licence-clean sky probe (lat-long) as .hdr or .exr.
    Probe {
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value_t = 128)]
        width: usize,
        #[arg(long, default_value_t = 64)]
        height: usize,
    },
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

/// Loads a scene (or the default) and, when it states `bake.tolerance`, replaces its bands,
/// directions and storage by the cheapest setting that meets it (see `furprt::select`).
fn load_scene(path: Option<&Path>) -> Result<Scene> {
    let mut scene = match path {
        Some(p) => Scene::load(p)?,
        None => Scene::from_toml(DEFAULT_SCENE_TOML, "<default scene>")?,
    };
    if scene.bake.tolerance > 0.0 {
        let vol = DensityVolume::from_scene(&scene);
        let env = Environment::from_desc(&scene.environment, scene_dir(path).as_deref())?;
        if let Some(s) = furprt::select::apply(&mut scene, &vol, &env)? {
            eprintln!(
                "select: tolerance {} → {} bands, {} directions, {:?} storage (predicted relative RMSE {:.4}{})",
                scene.bake.tolerance,
                s.bands,
                s.directions,
                s.storage,
                s.predicted_rel_rmse,
                if s.meets_tolerance { "" } else { "; no candidate meets the tolerance, the most accurate is used" }
            );
        }
    }
    Ok(scene)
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

/// The folder a scene file's relative paths (probes) are taken from.
fn scene_dir(path: Option<&Path>) -> Option<PathBuf> {
    path.and_then(|p| p.parent()).map(Path::to_path_buf)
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

/// A context, the scene's volume and its transfer (from the cache or a GPU bake).
fn prepared(
    scene: &Scene,
    gpu: &GpuArgs,
    no_cache: bool,
) -> Result<(furprt::gpu::Context, DensityVolume, Transfer)> {
    let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
        validation: gpu.validate,
        device_name: gpu.name.clone(),
    })?;
    let vol = DensityVolume::from_scene(scene);
    if !no_cache {
        if let Some(t) = furprt::cache::load(scene, &vol) {
            eprintln!(
                "bake: from the cache ({})",
                furprt::cache::path(scene)
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            );
            return Ok((ctx, vol, t));
        }
    }
    let desc = BakeDesc::from_scene(scene)?;
    let bar = progress_bar(vol.voxels() as u64, "baking (gpu)");
    let t0 = Instant::now();
    let t = bake::gpu::bake_gpu(&ctx, &vol, &desc, scene.bake.storage, &|n| {
        bar.set_position(n)
    })?;
    bar.finish_and_clear();
    eprintln!(
        "gpu bake: {:.2} s on {}",
        t0.elapsed().as_secs_f64(),
        ctx.device_name
    );
    if !no_cache {
        if let Err(e) = furprt::cache::store(scene, &vol, &t) {
            eprintln!("furprt: warning: the bake cache was not written: {e}");
        }
    }
    Ok((ctx, vol, t))
}

fn fail_on_validation(ctx: &furprt::gpu::Context) -> Result<()> {
    let messages = ctx.take_validation_messages();
    if !messages.is_empty() {
        bail!(
            "validation reported {} message(s):\n{}",
            messages.len(),
            messages.join("\n")
        );
    }
    Ok(())
}

/// Writes a frame as EXR (linear) or PNG (exposure, tone map, sRGB) by the extension.
fn write_frame(path: &Path, frame: &render::Frame, exposure: f32) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "exr" => {
            let rgb: Vec<f32> = frame
                .rgba
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            furprt::light::probe::write_rgb(
                path,
                frame.width as usize,
                frame.height as usize,
                &rgb,
            )?;
        }
        "png" => furprt::output::sheet::write_sheet(path, &render::tonemap(frame, exposure))?,
        _ => bail!("{}: the output must end in .png or .exr", path.display()),
    }
    Ok(())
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
            explain,
            gpu,
        } => {
            let scene = load_scene(scene.as_deref())?;
            if explain {
                explain_bake(&scene);
            }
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
        Command::Render {
            scene,
            output,
            view,
            light_angle,
            gpu,
        } => {
            let dir = scene_dir(scene.as_deref());
            let mut scene = load_scene(scene.as_deref())?;
            view.apply(&mut scene)?;
            check_output(&output)?;
            let (w, h) = (
                view.width.unwrap_or(scene.render.width),
                view.height.unwrap_or(scene.render.height),
            );
            let mode = view.mode.map(Mode::from).unwrap_or(scene.render.mode);
            let (ctx, vol, t) = prepared(&scene, &gpu, view.no_cache)?;
            let env = Environment::from_desc(&scene.environment, dir.as_deref())?
                .rotated(render::light_rotation(light_angle));
            let desc = BakeDesc::from_scene(&scene)?;
            let e = env.project(&Basis::new(desc.bands), &desc.directions);
            let mut off = Offscreen::new(&ctx, &vol, &t, scene.bake.storage, w, h, &[mode])?;
            let sv = SceneView::from_scene(&scene);
            let result = off.render(&ctx, &sv.frame(&e, mode, w, h), true);
            let destroyed = off.destroy(&ctx);
            let (ms, frame) = result?;
            destroyed?;
            fail_on_validation(&ctx)?;
            let frame = frame.ok_or_else(|| anyhow::anyhow!("no pixels were read back"))?;
            write_frame(&output, &frame, scene.render.exposure as f32)?;
            eprintln!(
                "render: {w}×{h}, {mode:?} mode, {ms:.1} ms on {}; wrote {}",
                ctx.device_name,
                output.display()
            );
        }
        Command::Animate {
            scene,
            output,
            frames,
            view,
            gpu,
        } => {
            let dir = scene_dir(scene.as_deref());
            let mut scene = load_scene(scene.as_deref())?;
            view.apply(&mut scene)?;
            let is_gif = output
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
            if is_gif {
                check_output(&output)?;
            } else {
                std::fs::create_dir_all(&output)
                    .with_context(|| format!("creating {}", output.display()))?;
            }
            if frames == 0 || frames > 10_000 {
                bail!("--frames = {frames} is out of range; allowed: 1 ..= 10000");
            }
            let (w, h) = (view.width.unwrap_or(480), view.height.unwrap_or(384));
            let mode = view.mode.map(Mode::from).unwrap_or(scene.render.mode);
            let (ctx, vol, t) = prepared(&scene, &gpu, view.no_cache)?;
            let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
            let desc = BakeDesc::from_scene(&scene)?;
            let basis = Basis::new(desc.bands);
            let sv = SceneView::from_scene(&scene);
            let mut off = Offscreen::new(&ctx, &vol, &t, scene.bake.storage, w, h, &[mode])?;
            let mut images = vec![];
            let result = (|| -> Result<()> {
                for i in 0..frames {
                    // The light swings from behind the patch over the top to the camera's side.
                    let angle = -90.0 + 180.0 * i as f64 / (frames.max(2) - 1) as f64;
                    let e = env
                        .rotated(render::light_rotation(angle))
                        .project(&basis, &desc.directions);
                    let (_, frame) = off.render(&ctx, &sv.frame(&e, mode, w, h), true)?;
                    let frame = frame.ok_or_else(|| anyhow::anyhow!("no pixels were read back"))?;
                    let img = render::tonemap(&frame, scene.render.exposure as f32);
                    if is_gif {
                        images.push(img);
                    } else {
                        let p = output.join(format!("frame{i:04}.png"));
                        furprt::output::sheet::write_sheet(&p, &img)?;
                    }
                }
                Ok(())
            })();
            let destroyed = off.destroy(&ctx);
            result?;
            destroyed?;
            fail_on_validation(&ctx)?;
            if is_gif {
                furprt::output::write_atomic(&output, |tmp| {
                    let file = std::fs::File::create(tmp).map_err(|e| furprt::Error::io(tmp, e))?;
                    let mut enc = image::codecs::gif::GifEncoder::new_with_speed(file, 10);
                    let _ = enc.set_repeat(image::codecs::gif::Repeat::Infinite);
                    for img in images {
                        let rgba = image::DynamicImage::ImageRgb8(img).to_rgba8();
                        let frame = image::Frame::from_parts(
                            rgba,
                            0,
                            0,
                            image::Delay::from_numer_denom_ms(80, 1),
                        );
                        enc.encode_frame(frame).map_err(|e| furprt::Error::Image {
                            path: output.clone(),
                            message: e.to_string(),
                        })?;
                    }
                    Ok(())
                })?;
            }
            eprintln!(
                "animate: {frames} frames of {w}×{h}; wrote {}",
                output.display()
            );
        }
        Command::Bench { scene, opts, gpu } => bench(scene.as_deref(), &opts, &gpu)?,
        Command::Probe {
            output,
            width,
            height,
        } => {
            check_output(&output)?;
            let rgb =
                furprt::light::probe::generated_sky(width.clamp(2, 16384), height.clamp(1, 16384));
            furprt::light::probe::write_rgb(
                &output,
                width.clamp(2, 16384),
                height.clamp(1, 16384),
                &rgb,
            )?;
            eprintln!("wrote {}", output.display());
        }
        Command::Accuracy {
            scene,
            output,
            bands,
            directions,
            methods,
            sweep_budgets,
            envs,
            windows,
            width,
            height,
            gpu,
        } => {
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
            std::fs::create_dir_all(&output)
                .with_context(|| format!("creating {}", output.display()))?;
            let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
                validation: gpu.validate,
                device_name: gpu.name.clone(),
            })?;
            let desc = furprt::accuracy::SweepDesc {
                bands,
                directions,
                methods,
                sweep_budgets,
                envs,
                windows,
                width,
                height,
                ..Default::default()
            };
            let t0 = Instant::now();
            let rows =
                furprt::accuracy::sweep(&ctx, &scene, &desc, &|m| eprintln!("accuracy: {m}"))?;
            fail_on_validation(&ctx)?;
            let write = |name: &str, text: &str| -> Result<()> {
                let p = output.join(name);
                furprt::output::write_atomic(&p, |tmp| {
                    std::fs::write(tmp, text).map_err(|e| furprt::Error::io(tmp, e))
                })?;
                Ok(())
            };
            write("results.csv", &furprt::accuracy::csv(&rows))?;
            write("results.md", &furprt::accuracy::markdown(&rows))?;
            for env in furprt::accuracy::env_names(&rows) {
                let img = furprt::accuracy::plot(&rows, env, 640, 400);
                furprt::output::sheet::write_sheet(&output.join(format!("plot-{env}.png")), &img)?;
            }
            eprintln!(
                "accuracy: {} rows in {:.0} s; wrote {}",
                rows.len(),
                t0.elapsed().as_secs_f64(),
                output.display()
            );
        }
        Command::EnvBands { scene, max_bands } => {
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
                println!("  {:2} bands: {:.4} of the energy, projected environment off by {:.4} (relative L2)", i + 1, f, (1.0 - f).max(0.0).sqrt());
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
            let scene_dir = scene_dir(scene.as_deref());
            let scene = load_scene(scene.as_deref())?;
            check_output(&output)?;
            let pool = thread_pool(threads)?;
            let (vol, desc, transfer, _) = bake_scene(&scene, &pool)?;
            let env = Environment::from_desc(&scene.environment, scene_dir.as_deref())?;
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
    // Cost: the same random hairs splatted by each mode, timed over all the texels they touch.
    let mut rng = furprt::rng::Rng::new(9, 9);
    let hairs: Vec<(f64, f64, f64)> = (0..200_000)
        .map(|_| {
            (
                rng.range(0.0, 64.0),
                rng.range(0.0, 64.0),
                rng.range(0.05, 0.5),
            )
        })
        .collect();
    let cost = |mode: CoverageMode| {
        let mut best = f64::INFINITY;
        let mut texels = 0u64;
        for _ in 0..5 {
            let mut sum = 0.0;
            texels = 0;
            let t = std::time::Instant::now();
            for &(cx, cy, r) in &hairs {
                splat(mode, cx, cy, r, |_, _, a| {
                    sum += a;
                    texels += 1;
                });
            }
            std::hint::black_box(sum);
            best = best.min(t.elapsed().as_secs_f64());
        }
        (best * 1e9 / texels as f64, texels)
    };
    let (approx_ns, approx_n) = cost(CoverageMode::Approximate);
    let (exact_ns, exact_n) = cost(CoverageMode::Exact);
    println!("cost per hair-texel (200000 hairs, diameters 0.1..1, best of 5):");
    println!("  approximate {approx_ns:.1} ns ({approx_n} texels), exact {exact_ns:.1} ns ({exact_n} texels), exact / approximate = {:.2}", exact_ns / approx_ns);
}

/// `bake --explain`: what this scene's bake leaves out, and why.
fn explain_bake(scene: &Scene) {
    if scene.bake.tolerance > 0.0 {
        println!(
            "explain: bake.tolerance = {}: bands, directions and storage were chosen as the cheapest that meet it on a pilot (see the select line above)",
            scene.bake.tolerance
        );
    }
    let vol = DensityVolume::from_scene(scene);
    let asked = scene.volume.shells as usize;
    if vol.shells < asked {
        println!(
            "explain: shells {}..{} hold no hair (the tallest hair ends in shell {}): not baked, stored or drawn",
            vol.shells,
            asked - 1,
            vol.shells - 1
        );
    } else {
        println!("explain: every shell holds hair; all {asked} are baked");
    }
    let k = scene.num_coeffs();
    println!(
        "explain: {} bands ({k} coefficients) in {} texture layers per shell",
        scene.bake.bands,
        k.div_ceil(4)
    );
    if scene.bake.skin == furprt::scene::Skin::Opaque {
        println!(
            "explain: opaque skin: the {} directions below the horizon are not marched (T = 0)",
            scene.bake.directions / 2
        );
    }
    let Ok(desc) = furprt::bake::BakeDesc::from_scene(scene) else {
        return;
    };
    explain_snap(scene, &desc);
    if scene.bake.method == furprt::scene::BakeMethod::Sweep {
        explain_sweep(&desc, &vol);
    } else {
        println!("explain: bake.method = \"march\": the sweep's patterns, rings and pipeline are not built");
    }
}

/// `--explain` for `bake.snap_deg` (either method): how far the directions moved onto the
/// lattice.
fn explain_snap(scene: &Scene, desc: &furprt::bake::BakeDesc) {
    if scene.bake.snap_deg > 0.0 {
        let fib = furprt::sh::directions::fibonacci_quad_symmetric(desc.directions.len())
            .unwrap_or_default();
        let moves: Vec<f64> = desc
            .directions
            .iter()
            .zip(&fib)
            .map(|(a, b)| a.dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
            .collect();
        let moved = moves.iter().filter(|m| **m > 0.0).count();
        println!(
            "explain: bake.snap_deg = {}: {moved} of {} directions moved onto the lattice, by {:.2}° on average and {:.2}° at most",
            scene.bake.snap_deg,
            moves.len(),
            moves.iter().sum::<f64>() / moves.len().max(1) as f64,
            moves.iter().fold(0.0f64, |m, v| m.max(*v))
        );
    }
}

/// The sweep's per-direction strides for `--explain`.
fn explain_sweep(desc: &furprt::bake::BakeDesc, vol: &DensityVolume) {
    use furprt::bake::sweep::{Lattice, Pattern};
    let mut by_stride = std::collections::BTreeMap::<usize, usize>::new();
    let (mut reads, mut walked, mut to_top) = (0.0f64, 0usize, 0usize);
    let (mut exact, mut windows) = (0usize, 0usize);
    let lattice = Lattice::of(vol, desc.walk());
    let n = vol.shells;
    for d in &desc.directions {
        if let Some(p) = Pattern::new(&lattice, &desc.march, *d) {
            if p.spans_fur(n) {
                to_top += 1;
            } else {
                *by_stride.entry(p.stride).or_default() += 1;
            }
            reads += p.reads_per_voxel(n);
            walked += 1;
            let whole = |o: [f64; 2]| o.iter().all(|v| v.fract() == 0.0);
            exact += usize::from(
                !p.recurse
                    || p.spans_fur(n)
                    || (whole(p.offset) && p.window.as_ref().is_none_or(|w| whole(w.offset))),
            );
            windows += usize::from(p.window.is_some());
        }
    }
    let strides: Vec<String> = by_stride.iter().map(|(m, n)| format!("{m}: {n}")).collect();
    println!(
        "explain: sweep, budget {} texel steps: directions per stride (shells walked between reads) {{{}}}; {to_top} directions walk to the top and read no shell (the steep ones, moving under bake.sweep_steep = {} texels sideways per shell, and any whose stride spans the fur); {:.1} density reads per voxel and direction on average",
        desc.sweep_budget,
        strides.join(", "),
        desc.sweep_steep,
        reads / walked.max(1) as f64
    );
    println!(
        "explain: sweep: {exact} of {walked} directions read only voxel centres (or never read a shell), so the sweep is the exact march along them; the other {} read bilinearly; {windows} directions have rays cut short inside the volume by bake.max_ray_length (handled by a truncation window, not left out)",
        walked - exact
    );
}

/// A `/proc/self/status` field in KiB (Linux), e.g. `VmRSS` or `VmHWM`.
fn rss_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Resets the peak-RSS counter (`VmHWM`) where Linux allows it.
fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

use furprt::accuracy::median;

/// What `furprt bench` measures and how it prints it.
#[derive(clap::Args, Clone, Copy, Debug)]
struct BenchOpts {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Timed frames per mode (after 2 warm-up frames); the median is reported.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    #[arg(long)]
    width: Option<u32>,
    #[arg(long)]
    height: Option<u32>,
    /// Also bake the scene at half and double its size in every dimension (hair counts
    /// scaled with the area) and report the log-log slope of bake time against
    /// voxels × directions.
    #[arg(long)]
    scaling: bool,
    /// Rounds of the two GPU bakes (the scene's method, then the other), alternating; each
    /// method reports its median. One round bakes each once; more even out this machine's
    /// drift, which a 9 s march and a 1 s sweep, baked once each, see differently.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=20))]
    bake_rounds: u32,
}

/// `furprt bench`: the GPU bake and the CPU bake of one scene, the environment projection,
/// and the frame time of every mode, all in one run on one device.
fn bench(scene_path: Option<&Path>, opts: &BenchOpts, gpu: &GpuArgs) -> Result<()> {
    let BenchOpts {
        json,
        frames,
        width,
        height,
        scaling,
        bake_rounds,
    } = *opts;
    let dir = scene_dir(scene_path);
    let scene = load_scene(scene_path)?;
    let (w, h) = (width.unwrap_or(1280), height.unwrap_or(1024));
    let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
        validation: gpu.validate,
        device_name: gpu.name.clone(),
    })?;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene)?;
    eprintln!("bench: gpu bake on {} ...", ctx.device_name);
    // One GPU bake, its time and its peak resident memory above the resident size before it.
    let measured = |desc: &BakeDesc| -> Result<(furprt::bake::Transfer, f64, Option<f64>)> {
        let rss_before = rss_kib("VmRSS");
        reset_peak_rss();
        let t0 = Instant::now();
        let transfer = bake::gpu::bake_gpu(&ctx, &vol, desc, scene.bake.storage, &|_| {})?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let peak = rss_kib("VmHWM")
            .zip(rss_before)
            .map(|(p, b)| p.saturating_sub(b) as f64 / 1024.0);
        Ok((transfer, ms, peak))
    };
    let (transfer, first_ms, peak_rss_mib) = measured(&desc)?;
    // The bake's own data: density, the texture array (on lavapipe device memory is host
    // memory), and the f64 transfer returned to the caller.
    let k = transfer.num_coeffs() as u64;
    let texel = furprt::gpu::conv::transfer_texel_bytes(scene.bake.storage);
    let data_mib =
        (vol.voxels() as u64 * (4 + k.div_ceil(4) * texel + k * 8)) as f64 / (1024.0 * 1024.0);
    // The other method in the same run: the paper's per-voxel march (the naive baseline) and
    // the sweep, whichever the scene does not use.
    use furprt::scene::BakeMethod;
    let other = match desc.method {
        BakeMethod::March => BakeMethod::Sweep,
        BakeMethod::Sweep => BakeMethod::March,
    };
    eprintln!("bench: {other:?} gpu bake ...");
    let other_desc = BakeDesc {
        method: other,
        ..desc.clone()
    };
    let (_, other_first_ms, other_rss) = measured(&other_desc)?;
    // Further rounds, alternating as the first did; the peak RSS stays the first round's.
    let (mut own_rounds, mut other_rounds) = (vec![first_ms], vec![other_first_ms]);
    for round in 1..bake_rounds {
        eprintln!("bench: bake round {} of {bake_rounds} ...", round + 1);
        own_rounds.push(measured(&desc)?.1);
        other_rounds.push(measured(&other_desc)?.1);
    }
    let (gpu_ms, other_ms) = (median(own_rounds.clone()), median(other_rounds.clone()));
    let ((naive_ms, naive_rss, naive_rounds), (sweep_ms, sweep_rss, sweep_rounds)) =
        match desc.method {
            BakeMethod::March => (
                (gpu_ms, peak_rss_mib, &own_rounds),
                (other_ms, other_rss, &other_rounds),
            ),
            BakeMethod::Sweep => (
                (other_ms, other_rss, &other_rounds),
                (gpu_ms, peak_rss_mib, &own_rounds),
            ),
        };
    // Each round's own ratio (its two bakes ran back to back).
    let round_speedups: Vec<f64> = naive_rounds
        .iter()
        .zip(sweep_rounds)
        .map(|(n, s)| n / s)
        .collect();
    let mut scale_rows = vec![];
    if scaling {
        for f in [0.5f64, 1.0, 2.0] {
            let mut s = scene.clone();
            s.volume.width = ((scene.volume.width as f64 * f).round() as u32).max(1);
            s.volume.height = ((scene.volume.height as f64 * f).round() as u32).max(1);
            s.volume.shells = ((scene.volume.shells as f64 * f).round() as u32).max(1);
            s.volume.shell_spacing = scene.volume.shell_spacing / f; // same fur height
            for l in &mut s.layers {
                l.count = ((l.count as f64) * f * f).round() as u32;
            }
            s.validate("bench --scaling")?;
            let v = DensityVolume::from_scene(&s);
            let d = BakeDesc::from_scene(&s)?;
            eprintln!(
                "bench: scaling bake {}×{}×{} ...",
                v.width, v.height, v.shells
            );
            let t = Instant::now();
            bake::gpu::bake_gpu(&ctx, &v, &d, s.bake.storage, &|_| {})?;
            scale_rows.push((
                [v.width, v.height, v.shells],
                (v.voxels() * d.directions.len()) as f64,
                t.elapsed().as_secs_f64() * 1e3,
            ));
        }
    }
    let slope = (scale_rows.len() >= 2).then(|| {
        let pts: Vec<(f64, f64)> = scale_rows.iter().map(|r| (r.1.ln(), r.2.ln())).collect();
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    });
    eprintln!("bench: cpu bake ...");
    let t1 = Instant::now();
    let _cpu = bake::bake_cpu(&vol, &desc, &|_| {})?;
    let cpu_ms = t1.elapsed().as_secs_f64() * 1e3;

    let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
    let basis = Basis::new(desc.bands);
    let mut project = vec![];
    for i in 0..21 {
        let t = Instant::now();
        let e = env
            .rotated(render::light_rotation(i as f64))
            .project(&basis, &desc.directions);
        project.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(e);
    }
    let project_ms = median(project);
    let e = env.project(&basis, &desc.directions);
    let sv = SceneView::from_scene(&scene);
    let mut off = Offscreen::new(&ctx, &vol, &transfer, scene.bake.storage, w, h, &Mode::ALL)?;
    let mut times = std::collections::BTreeMap::new();
    let result = (|| -> Result<()> {
        for mode in Mode::ALL {
            eprintln!("bench: {mode:?} mode, {frames} frames at {w}×{h} ...");
            let mut ms = vec![];
            for i in 0..frames + 2 {
                let (t, _) = off.render(&ctx, &sv.frame(&e, mode, w, h), false)?;
                if i >= 2 {
                    ms.push(t);
                }
            }
            times.insert(format!("{mode:?}").to_lowercase(), median(ms));
        }
        Ok(())
    })();
    let destroyed = off.destroy(&ctx);
    result?;
    destroyed?;
    fail_on_validation(&ctx)?;
    let scene_name = scene_path
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<default>".into());
    let out = serde_json::json!({
        "device": ctx.device_name,
        "scene": scene_name,
        "bake": {
            "ms": gpu_ms,
            "method": format!("{:?}", desc.method).to_lowercase(),
            "naive_ms": naive_ms,
            "sweep_ms": sweep_ms,
            "sweep_speedup": naive_ms / sweep_ms,
            "rounds": bake_rounds,
            "naive_ms_rounds": naive_rounds,
            "sweep_ms_rounds": sweep_rounds,
            "sweep_speedup_rounds": round_speedups,
            "sweep_budget": desc.sweep_budget,
            "sweep_steep": desc.sweep_steep,
            "cpu_ms": cpu_ms,
            "voxels": vol.voxels(),
            "directions": desc.directions.len(),
            "coefficients": transfer.num_coeffs(),
            "storage": format!("{:?}", scene.bake.storage).to_lowercase(),
            "peak_rss_mib": peak_rss_mib,
            "naive_peak_rss_mib": naive_rss,
            "sweep_peak_rss_mib": sweep_rss,
            "data_mib": data_mib,
            "scaling": scale_rows.iter().map(|r| serde_json::json!({"size": r.0, "marches": r.1, "ms": r.2})).collect::<Vec<_>>(),
            "scaling_slope": slope,
        },
        "light": { "project_ms": project_ms },
        "render": {
            "width": w,
            "height": h,
            "shells": vol.shells,
            "frames": frames,
            "frame_ms": {
                "texture": times.get("texture"),
                "fragment": times.get("fragment"),
                "floor": times.get("floor"),
            },
        },
    });
    if json {
        println!("{out}");
    } else {
        let f = |k: &str| times.get(k).copied().unwrap_or(f64::NAN);
        println!("device                {}", ctx.device_name);
        println!("scene                 {scene_name}");
        println!("bake (gpu)            {gpu_ms:10.1} ms   ({} voxels × {} directions × {} coefficients)", vol.voxels(), desc.directions.len(), transfer.num_coeffs());
        println!(
            "bake (gpu, march)     {naive_ms:10.1} ms   (the paper's per-voxel march: the naive baseline)"
        );
        println!(
            "bake (gpu, sweep)     {sweep_ms:10.1} ms   (march / sweep = {:.2})",
            naive_ms / sweep_ms
        );
        if bake_rounds > 1 {
            let list: Vec<String> = round_speedups.iter().map(|r| format!("{r:.2}")).collect();
            println!(
                "bake rounds           {bake_rounds:10}      (medians above; march / sweep by round: {})",
                list.join(", ")
            );
        }
        println!(
            "bake (cpu, 1 run)     {cpu_ms:10.1} ms   (cpu / gpu = {:.2})",
            cpu_ms / gpu_ms
        );
        println!("env → SH (cpu)        {project_ms:10.3} ms per frame");
        for (label, rss) in [("march", naive_rss), ("sweep", sweep_rss)] {
            if let Some(p) = rss {
                println!(
                    "bake peak RSS, {label}  {p:10.1} MiB  (bake data {data_mib:.1} MiB, ratio {:.2})",
                    p / data_mib
                );
            }
        }
        for r in &scale_rows {
            println!(
                "scaling bake {:>4}×{:<4}×{:<3} {:10.1} ms",
                r.0[0], r.0[1], r.0[2], r.2
            );
        }
        if let Some(s) = slope {
            println!("scaling slope         {s:10.3}   (log bake time vs log voxels × directions)");
        }
        println!(
            "frame, texture        {:10.1} ms   (median of {frames}, {w}×{h}, {} shells)",
            f("texture"),
            vol.shells
        );
        println!(
            "frame, fragment       {:10.1} ms   (fragment / texture = {:.2})",
            f("fragment"),
            f("fragment") / f("texture")
        );
        println!(
            "frame, floor          {:10.1} ms   (texture / floor = {:.2})",
            f("floor"),
            f("texture") / f("floor")
        );
    }
    Ok(())
}
