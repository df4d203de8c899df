//! What several commands do alike: load a scene, check an output path, bake with a progress
//! bar, open a device, write a frame.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use furprt::bake::{self, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::render;
use furprt::scene::{Scene, DEFAULT_SCENE_TOML};

use crate::args::GpuArgs;

/// Loads a scene (or the default) and, when it states `bake.tolerance`, replaces its bands,
/// directions and storage (and an "auto" compression) by the cheapest setting that meets it
/// (see `furprt::select`).
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    let mut scene = match path {
        Some(p) => Scene::load(p)?,
        None => Scene::from_toml(DEFAULT_SCENE_TOML, "<default scene>")?,
    };
    if scene.bake.tolerance > 0.0 {
        let vol = DensityVolume::from_scene(&scene);
        let env = Environment::from_desc(&scene.environment, scene_dir(path).as_deref())?;
        if let Some(s) = furprt::select::apply(&mut scene, &vol, &env)? {
            eprintln!(
                "select: tolerance {} → {} bands, {} directions, {:?} storage{} (predicted relative RMSE {:.4}{})",
                scene.bake.tolerance,
                s.bands,
                s.directions,
                s.storage,
                match s.compression {
                    Some((c, m)) => format!(", CPCA {c} clusters × {m} weights"),
                    None => String::new(),
                },
                s.predicted_rel_rmse,
                if s.meets_tolerance { "" } else { "; no candidate meets the tolerance, the most accurate is used" }
            );
        }
    }
    Ok(scene)
}

/// Refuses an output path that cannot be written before any work is done.
pub fn check_output(path: &Path) -> Result<()> {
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
pub fn scene_dir(path: Option<&Path>) -> Option<PathBuf> {
    path.and_then(|p| p.parent()).map(Path::to_path_buf)
}

pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads = 0 is out of range; allowed: 1 or more");
        }
        b = b.num_threads(n);
    }
    b.build().context("creating the worker thread pool")
}

pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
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
pub fn bake_scene(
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

/// The standalone GPU bake of `scene` with a progress bar; the transfer and the seconds.
fn bake_with_bar(
    ctx: &furprt::gpu::Context,
    scene: &Scene,
    vol: &DensityVolume,
    desc: &BakeDesc,
) -> Result<(Transfer, f64)> {
    let bar = progress_bar(vol.voxels() as u64, "baking (gpu)");
    let t0 = Instant::now();
    let t = bake::gpu::bake_gpu(ctx, vol, desc, scene.bake.storage, &|n| bar.set_position(n))?;
    let secs = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((t, secs))
}

/// The GPU bake with a progress bar; returns the transfer, the bake seconds and the device.
pub fn gpu_bake(
    scene: &Scene,
    vol: &DensityVolume,
    args: &GpuArgs,
) -> Result<(Transfer, f64, String)> {
    let ctx = context(args)?;
    let desc = BakeDesc::from_scene(scene)?;
    let (t, secs) = bake_with_bar(&ctx, scene, vol, &desc)?;
    eprintln!(
        "gpu bake: {} voxels × {} directions × {} coefficients in {secs:.2} s on {} ({:?} storage)",
        vol.voxels(),
        desc.directions.len(),
        t.num_coeffs(),
        ctx.device_name,
        scene.bake.storage
    );
    fail_on_validation(&ctx)?;
    Ok((t, secs, ctx.device_name.clone()))
}

/// A context, the scene's volume and its transfer (from the cache or a GPU bake); `target`,
/// the attachments the renders will state, is checked against the device first, so a target
/// it cannot draw is one line before any bake.
pub fn prepared(
    scene: &Scene,
    gpu: &GpuArgs,
    no_cache: bool,
    target: &furprt::render::TargetDesc,
) -> Result<(Gpu, DensityVolume, Transfer)> {
    let ctx = context(gpu)?;
    target.check(&ctx)?;
    let vol = DensityVolume::from_scene(scene);
    let t = transfer(&ctx, scene, &vol, no_cache)?;
    Ok((ctx, vol, t))
}

/// The transfer of `scene` over `vol`: from the bake cache, else baked on `ctx`'s device with
/// a progress bar (and stored in the cache, unless `no_cache`).
pub fn transfer(
    ctx: &furprt::gpu::Context,
    scene: &Scene,
    vol: &DensityVolume,
    no_cache: bool,
) -> Result<Transfer> {
    if !no_cache {
        if let Some(t) = furprt::cache::load(scene, vol) {
            eprintln!(
                "bake: from the cache ({})",
                furprt::cache::path(scene)
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            );
            return Ok(t);
        }
    }
    let desc = BakeDesc::from_scene(scene)?;
    let (t, secs) = bake_with_bar(ctx, scene, vol, &desc)?;
    eprintln!("gpu bake: {secs:.2} s on {}", ctx.device_name);
    if !no_cache {
        if let Err(e) = furprt::cache::store(scene, vol, &t) {
            eprintln!("furprt: warning: the bake cache was not written: {e}");
        }
    }
    Ok(t)
}

pub fn fail_on_validation(ctx: &furprt::gpu::Context) -> Result<()> {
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
pub fn write_frame(path: &Path, frame: &render::Frame, exposure: f32) -> Result<()> {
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

/// The standalone Vulkan context the GPU options ask for.
pub fn context(gpu: &GpuArgs) -> Result<Gpu> {
    let file = pipeline_cache_file();
    let seed = file.as_ref().and_then(|f| std::fs::read(f).ok());
    let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
        validation: gpu.validate,
        device_name: gpu.name.clone(),
        pipeline_cache: Some(seed.unwrap_or_default()),
    })?;
    Ok(Gpu { ctx, file })
}

/// The CLI's pipeline cache file: `pipelines.bin` in the bake cache's folder
/// (`furprt::cache::dir`); `None` where there is no such folder.
pub fn pipeline_cache_file() -> Option<PathBuf> {
    furprt::cache::dir().map(|d| d.join("pipelines.bin"))
}

/// furprt's context for a CLI command, its pipeline cache seeded from
/// [`pipeline_cache_file`] and written back to it (atomically) when dropped, so pipelines do
/// not compile again at the next start. A cache that cannot be written is skipped silently:
/// it only saves time.
pub struct Gpu {
    ctx: furprt::gpu::Context,
    file: Option<PathBuf>,
}

impl std::ops::Deref for Gpu {
    type Target = furprt::gpu::Context;
    fn deref(&self) -> &furprt::gpu::Context {
        &self.ctx
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        if let (Some(file), Ok(data)) = (&self.file, self.ctx.pipeline_cache_data()) {
            save_pipeline_cache(file, &data);
        }
    }
}

/// Writes a pipeline cache's `data` to `file` (atomically) unless it is empty or already
/// there; a failure is skipped silently, since the cache only saves time.
pub fn save_pipeline_cache(file: &Path, data: &[u8]) {
    if data.is_empty() || std::fs::read(file).is_ok_and(|old| old == data) {
        return;
    }
    if let Some(dir) = file.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let _ = furprt::output::write_atomic(file, |tmp| {
        std::fs::write(tmp, data).map_err(|e| furprt::Error::io(tmp, e))
    });
}

/// Writes `text` to `dir/name` atomically.
pub fn write_text(dir: &Path, name: &str, text: &str) -> Result<()> {
    let p = dir.join(name);
    furprt::output::write_atomic(&p, |tmp| {
        std::fs::write(tmp, text).map_err(|e| furprt::Error::io(tmp, e))
    })?;
    Ok(())
}

/// The scene's per-shell band counts for `t` under the light `e` (`compress.shell_tolerance`
/// over 0, a plain transfer), with a line on stderr.
pub fn shell_bands(scene: &Scene, t: &Transfer, e: &[f64]) -> Option<furprt::transfer::ShellBands> {
    let c = &scene.compress;
    if c.shell_tolerance <= 0.0 || c.method != furprt::scene::CompressMethod::None {
        return None;
    }
    let b = furprt::transfer::ShellBands::choose(t, e, c.shell_tolerance);
    eprintln!(
        "per-shell bands within {}: {:.1} stored values per voxel instead of {} ({:?})",
        c.shell_tolerance,
        b.values_per_voxel(),
        4 * furprt::transfer::layers_per_shell(t.num_coeffs()),
        b.per_shell
    );
    Some(b)
}

/// The scene's `[compress]` form of `t`, if it asks for one (compressed on the CPU, with a
/// line on stderr).
pub fn compressed(scene: &Scene, t: &Transfer) -> Result<Option<furprt::compress::Compressed>> {
    let Some(desc) = furprt::compress::CpcaDesc::from_scene(scene) else {
        return Ok(None);
    };
    eprintln!(
        "compressing: {} clusters × {} weights ...",
        desc.clusters, desc.weights
    );
    Ok(Some(furprt::compress::compress(t, &desc)?))
}
