//! Error against run time: every approximation of the pipeline measured against ground truth,
//! with its cost (`furprt accuracy`).
//!
//! # Ground truth
//! Per voxel, `∫ env(ω) T(x, ω) dω` by direct integration over 16384 directions of the
//! 90°-symmetric Fibonacci set, with the exact march and no SH ([`crate::bake::light_ground_truth`]),
//! for each coverage mode's own volume (the coverage approximation is part of what is measured,
//! so the reference volume is always the exact-coverage one).
//!
//! # Sweep
//! The product of bands × directions × storage × coverage × optical-path method. For each
//! setting: the GPU bake's wall time, the frame time of both render modes (GPU timestamps,
//! median), and for each environment the voxel light's relative RMSE and max abs error against
//! ground truth, and the rendered image's relative RMSE against a render of the ground-truth
//! light (texture mode, f32, the skin drawn black so that only the fur is compared).
//!
//! # SH windowing
//! One more axis, [`SweepDesc::windows`]: each bake is also lit with the environment's
//! coefficients windowed band by band ([`ShWindow`], Sloan's ringing suppression; `[environment]
//! window` in a scene). A window changes only the light's coefficients, not the bake or the
//! draw, so its rows share their setting's bake and frame times; the ground truth is the
//! unwindowed environment's, so a window's blur counts as error as much as the ringing it
//! removes.
//!
//! # Compression
//! One more axis, [`SweepDesc::compress`]: each bake is also measured in clustered-PCA form
//! ([`crate::compress`]) at every [`SweepDesc::clusters`] × [`SweepDesc::weights`] with fewer
//! stored values than the plain coefficients (`M + 1 < K`). A compressed row's bake time is the
//! bake plus the compression, its frame times are those of the renderer drawing the stored form,
//! its light is [`crate::compress::Compressed::light`], and its memory the stored form's
//! texture ([`Row::bytes_per_voxel`]).

pub mod plot;
pub mod report;

pub use plot::plot;
pub use report::{csv, env_names, form_label, markdown, method_label, pareto, parse_csv};

use glam::DVec3;

use crate::bake::{self, BakeDesc, MarchDesc, Transfer};
use crate::compress::{Compressed, CpcaDesc};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::light::Environment;
use crate::render::{Mode, Offscreen, OffscreenOptions, SceneView, Surface};
use crate::scene::{BakeMethod, CoverageMode, Scene, ShWindow, Storage};
use crate::sh::{self, Basis};

/// A row's transfer form (`results.csv`'s `compression`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// The bake's coefficients.
    None,
    /// Clustered PCA ([`crate::compress`]).
    Cpca,
}

impl Compression {
    /// `none` or `cpca`, as in a scene's `compress.method` and `--compress`.
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Cpca => "cpca",
        }
    }

    /// The form named `name`.
    pub fn from_name(name: &str) -> Option<Compression> {
        [Compression::None, Compression::Cpca]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// Directions of the ground truth.
pub const GROUND_TRUTH_DIRECTIONS: usize = 16384;

/// One measured setting under one environment.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub env: String,
    pub bands: usize,
    pub directions: usize,
    pub storage: Storage,
    pub coverage: CoverageMode,
    pub method: BakeMethod,
    /// The sweep's walk budget (`bake.sweep_budget`); 0 for the march.
    pub sweep_budget: f64,
    /// The SH window on the environment's coefficients (module note, "SH windowing").
    pub window: ShWindow,
    /// The transfer's form (module note, "Compression"): `None`, or `Cpca` with `clusters`
    /// and `weights` (both 0 for `None`).
    pub compression: Compression,
    pub clusters: usize,
    pub weights: usize,
    /// Values the texture array stores per voxel: `bands²`, or `weights + 1`.
    pub values_per_voxel: usize,
    /// The texture array's bytes per voxel: whole 4-channel layers of the storage format
    /// (the per-cluster projections, `C·ceil((M + 1)/4)` vec4s per frame, are not counted).
    pub bytes_per_voxel: usize,
    /// The bake's wall time, plus the compression's for a compressed row.
    pub bake_ms: f64,
    /// Texture mode (the default).
    pub frame_ms: f64,
    pub frame_fragment_ms: f64,
    pub rel_rmse: f64,
    pub max_abs: f64,
    pub image_rel_rmse: f64,
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepDesc {
    pub bands: Vec<usize>,
    pub directions: Vec<usize>,
    pub storages: Vec<Storage>,
    pub coverages: Vec<CoverageMode>,
    /// Optical-path methods: the sweep and the paper's march.
    pub methods: Vec<BakeMethod>,
    /// Walk budgets the sweep is measured at (`bake.sweep_budget`), each its own row.
    pub sweep_budgets: Vec<f64>,
    /// Environments to measure, by name (see [`environments`]); empty: all of them.
    pub envs: Vec<String>,
    /// SH windows each bake is lit with, each its own row (module note, "SH windowing").
    pub windows: Vec<ShWindow>,
    /// Forms each bake is measured in (module note, "Compression").
    pub compress: Vec<Compression>,
    /// Cluster counts `C` and weight counts `M` of the compressed forms.
    pub clusters: Vec<usize>,
    pub weights: Vec<usize>,
    /// Render size for frame times and image errors.
    pub width: u32,
    pub height: u32,
    /// Timed frames per mode (median).
    pub frames: u32,
}

impl Default for SweepDesc {
    fn default() -> Self {
        SweepDesc {
            bands: (1..=8).collect(),
            directions: vec![64, 256, 1024, 4096],
            storages: vec![Storage::F16, Storage::F32],
            coverages: vec![CoverageMode::Approximate, CoverageMode::Exact],
            methods: vec![BakeMethod::Sweep, BakeMethod::March],
            sweep_budgets: vec![crate::scene::DEFAULT_SWEEP_BUDGET],
            envs: vec![],
            windows: vec![ShWindow::None],
            compress: vec![Compression::None],
            clusters: vec![16],
            weights: vec![8, 16, 24],
            width: 320,
            height: 256,
            frames: 3,
        }
    }
}

/// The environments measured: constant, Green's light at three rotations, a sharp lobe, and
/// furprt's generated sky probe.
pub fn environments() -> Result<Vec<(String, Environment)>> {
    let green = Environment::Green {
        intensity: 1.0,
        rotation: glam::DMat3::IDENTITY,
    };
    let rgb = crate::light::probe::generated_sky(128, 64);
    let probe = crate::light::Probe::from_rgb(128, 64, &rgb, "generated sky")?;
    let tilt = |deg: f64| glam::DMat3::from_rotation_x(deg.to_radians());
    Ok(vec![
        ("constant".into(), Environment::Constant(1.0)),
        ("green".into(), green.clone()),
        ("green-60".into(), green.rotated(tilt(60.0))),
        ("green-120".into(), green.rotated(tilt(120.0))),
        (
            "lobe-64".into(),
            Environment::Lobe {
                intensity: 1.0,
                sharpness: 64.0,
                rotation: tilt(30.0),
            },
        ),
        (
            "probe".into(),
            Environment::Probe {
                intensity: 1.0,
                rotation: glam::DMat3::IDENTITY,
                probe: std::sync::Arc::new(probe),
            },
        ),
    ])
}

/// `‖a − truth‖ / ‖truth‖` (the absolute RMS norm where `truth` is all 0): the voxel light's
/// error measure.
pub fn rel_rmse(a: &[f64], truth: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(truth).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = truth.iter().map(|y| y * y).sum();
    if den == 0.0 {
        num.sqrt()
    } else {
        (num / den).sqrt()
    }
}

/// The texture array's bytes per voxel for `values` stored values: whole layers of
/// [`crate::transfer::CHANNELS`] channels of `storage`.
pub fn bytes_per_voxel(values: usize, storage: Storage) -> usize {
    let channel = match storage {
        Storage::F16 => 2,
        Storage::F32 => 4,
    };
    crate::transfer::layers_per_shell(values) * crate::transfer::CHANNELS * channel
}

/// The median (upper middle for even counts) of timings; NaN when there are none.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Renders one frame of `e` (read back) and then `frames` timed frames; returns the linear
/// RGBA pixels and the median GPU frame time.
fn frames(
    ctx: &Context,
    off: &mut Offscreen,
    sv: &SceneView,
    e: &[f64],
    mode: Mode,
    desc: &SweepDesc,
    timed: u32,
) -> Result<(Vec<f32>, f64)> {
    // Every shell and no highlight: the sweep measures the light's error, not a level of
    // detail's or the highlight's.
    let frame = crate::render::FrameDesc {
        lod: 0,
        specular: None,
        ..sv.frame(e, mode, desc.width, desc.height)
    };
    let (_, first) = off.render(ctx, &frame, true)?;
    let mut times = vec![];
    for _ in 0..timed {
        times.push(off.render(ctx, &frame, false)?.0);
    }
    Ok((first.map(|f| f.rgba).unwrap_or_default(), median(times)))
}

/// Runs `f` with an offscreen renderer of `t` (or of its `compressed` form) for `modes`,
/// destroying it afterwards.
fn with_offscreen<T>(
    ctx: &Context,
    (vol, t, storage, compressed): (&DensityVolume, &Transfer, Storage, Option<&Compressed>),
    modes: &[Mode],
    desc: &SweepDesc,
    f: impl FnOnce(&mut Offscreen) -> Result<T>,
) -> Result<T> {
    let options = OffscreenOptions {
        compressed,
        ..Default::default()
    };
    let size = [desc.width, desc.height];
    let mut off =
        Offscreen::new_surface(ctx, vol, t, storage, size, modes, Surface::Patch, options)?;
    let result = f(&mut off);
    let destroyed = off.destroy(ctx);
    let r = result?;
    destroyed?;
    Ok(r)
}

/// The ground truth of every voxel's light under each of `envs`, in order: `∫ env T dω` over
/// [`GROUND_TRUTH_DIRECTIONS`] directions of the 90°-symmetric Fibonacci set with equal
/// weights, by the exact march and no SH, one march for all the environments
/// ([`bake::light_ground_truths`]).
pub fn ground_truth_lights(
    vol: &DensityVolume,
    march: &MarchDesc,
    envs: &[(String, Environment)],
) -> Vec<Vec<f64>> {
    let dirs =
        sh::directions::fibonacci_quad_symmetric(GROUND_TRUTH_DIRECTIONS).unwrap_or_default();
    let w = sh::directions::weight(dirs.len());
    let rule: Vec<(DVec3, f64)> = dirs.iter().map(|d| (*d, w)).collect();
    let radiances: Vec<_> = envs
        .iter()
        .map(|(_, env)| move |d| env.radiance(d))
        .collect();
    bake::light_ground_truths(vol, march, &radiances, &rule)
}

/// One form a bake is measured in: the plain coefficients, or a compressed form and the time
/// its compression took.
struct Form {
    compressed: Option<Compressed>,
    compress_ms: f64,
}

/// The forms of `t` that `desc` asks for: the plain one (with [`Compression::None`]) and
/// each clusters × weights with fewer stored values than `t`'s coefficients.
fn forms(t: &Transfer, desc: &SweepDesc, seed: u64, progress: &dyn Fn(&str)) -> Result<Vec<Form>> {
    let mut out = vec![];
    for &method in &desc.compress {
        if method == Compression::None {
            out.push(Form {
                compressed: None,
                compress_ms: 0.0,
            });
            continue;
        }
        for &clusters in &desc.clusters {
            for &weights in desc.weights.iter().filter(|&&m| m + 1 < t.num_coeffs()) {
                progress(&format!("compress: CPCA {clusters} × {weights}"));
                let t0 = std::time::Instant::now();
                let cpca = CpcaDesc {
                    clusters,
                    weights,
                    iterations: 20,
                    refine: 0,
                    seed,
                };
                let compressed = crate::compress::compress(t, &cpca)?;
                out.push(Form {
                    compressed: Some(compressed),
                    compress_ms: t0.elapsed().as_secs_f64() * 1e3,
                });
            }
        }
    }
    Ok(out)
}

/// Runs the sweep on `scene` (its volume per coverage mode). `progress` gets a line per step.
pub fn sweep(
    ctx: &Context,
    scene: &Scene,
    desc: &SweepDesc,
    progress: &dyn Fn(&str),
) -> Result<Vec<Row>> {
    let mut envs = environments()?;
    if !desc.envs.is_empty() {
        let known: Vec<String> = envs.iter().map(|(n, _)| n.clone()).collect();
        if let Some(bad) = desc.envs.iter().find(|e| !known.contains(e)) {
            return Err(crate::Error::Argument {
                field: "environments",
                value: bad.clone(),
                allowed: known.join(", "),
            });
        }
        envs.retain(|(n, _)| desc.envs.contains(n));
    }
    // Frame times are measured under Green's light where it is swept, else the first.
    let timing_env = envs.iter().position(|(n, _)| n == "green").unwrap_or(0);

    // The skin is drawn black in every render here, so the image error measures the fur alone.
    let mut scene = scene.clone();
    scene.render.skin_colour = [0.0; 3];
    let scene = &scene;
    // Ground truth on the exact-coverage volume, shared by every coverage mode's rows.
    let mut reference = scene.clone();
    reference.volume.coverage = CoverageMode::Exact;
    let ref_vol = DensityVolume::from_scene(&reference);
    let march = BakeDesc::from_scene(scene)?.march;
    let mut truths = vec![];
    progress(&format!(
        "ground truth: {} ({GROUND_TRUTH_DIRECTIONS} directions, one march for all)",
        envs.iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    ));
    for light in ground_truth_lights(&ref_vol, &march, &envs) {
        let t = Transfer::from_light(&ref_vol, light.clone());
        let sv = SceneView::from_scene(&reference);
        let (img, _) = with_offscreen(
            ctx,
            (&ref_vol, &t, Storage::F32, None),
            &[Mode::Texture],
            desc,
            |off| frames(ctx, off, &sv, &[1.0], Mode::Texture, desc, 0),
        )?;
        truths.push((light, img));
    }

    // The optical-path settings: the march once; the sweep once per walk budget.
    let paths: Vec<(BakeMethod, f64)> = desc
        .methods
        .iter()
        .flat_map(|&m| match m {
            BakeMethod::March => vec![(m, 0.0)],
            BakeMethod::Sweep => desc.sweep_budgets.iter().map(|&b| (m, b)).collect(),
        })
        .collect();
    let mut rows = vec![];
    for &coverage in &desc.coverages {
        let mut s = scene.clone();
        s.volume.coverage = coverage;
        let vol = DensityVolume::from_scene(&s);
        if vol.shells != ref_vol.shells {
            // Coverage changed which shells hold hair: compare over the common shells only.
            progress(
                "note: the coverage modes keep different shell counts; comparing common shells",
            );
        }
        for &n in &desc.directions {
            for &bands in &desc.bands {
                for (&storage, &(method, budget)) in desc
                    .storages
                    .iter()
                    .flat_map(|st| paths.iter().map(move |m| (st, m)))
                {
                    s.bake.bands = bands as u32;
                    s.bake.directions = n as u32;
                    s.bake.storage = storage;
                    s.bake.method = method;
                    if method == BakeMethod::Sweep {
                        s.bake.sweep_budget = budget;
                    }
                    s.validate("accuracy sweep")?;
                    let bd = BakeDesc::from_scene(&s)?;
                    progress(&format!(
                        "bake: {coverage:?} coverage, {n} directions, {bands} bands, {storage:?}, {}",
                        method_label(method, budget)
                    ));
                    let t0 = std::time::Instant::now();
                    let t = bake::gpu::bake_gpu(ctx, &vol, &bd, storage, &|_| {})?;
                    let bake_ms = t0.elapsed().as_secs_f64() * 1e3;
                    let basis = Basis::new(bands);
                    let sv = SceneView::from_scene(&s);
                    let projected: Vec<Vec<f64>> = envs
                        .iter()
                        .map(|(_, env)| env.project(&basis, &bd.directions))
                        .collect();
                    // Per environment, then per window: the light's coefficients.
                    let lights: Vec<(usize, ShWindow, Vec<f64>)> = projected
                        .iter()
                        .enumerate()
                        .flat_map(|(i, e)| {
                            desc.windows.iter().map(move |&w| {
                                let mut e = e.clone();
                                w.apply(&mut e, bands);
                                (i, w, e)
                            })
                        })
                        .collect();
                    for form in forms(&t, desc, scene.seed, progress)? {
                        let c = form.compressed.as_ref();
                        // Frame times under the timing environment, unwindowed (a window
                        // changes no work); one read-back image per environment and window.
                        let (images, frame_ms, frame_fragment_ms) = with_offscreen(
                            ctx,
                            (&vol, &t, storage, c),
                            &[Mode::Texture, Mode::Fragment],
                            desc,
                            |off| {
                                let timing = &projected[timing_env];
                                let (_, tex) = frames(
                                    ctx,
                                    off,
                                    &sv,
                                    timing,
                                    Mode::Texture,
                                    desc,
                                    desc.frames,
                                )?;
                                let (_, frag) = frames(
                                    ctx,
                                    off,
                                    &sv,
                                    timing,
                                    Mode::Fragment,
                                    desc,
                                    desc.frames,
                                )?;
                                let mut images = vec![];
                                for (_, _, e) in &lights {
                                    images
                                        .push(frames(ctx, off, &sv, e, Mode::Texture, desc, 0)?.0);
                                }
                                Ok((images, tex, frag))
                            },
                        )?;
                        let values = c.map_or(t.num_coeffs(), |c| c.values_per_voxel());
                        for ((i, window, e), img) in lights.iter().zip(&images) {
                            let (name, (truth, truth_img)) = (&envs[*i].0, &truths[*i]);
                            let light = match c {
                                Some(c) => c.light(e),
                                None => t.light(e),
                            };
                            let common = light.len().min(truth.len());
                            let max_abs = light[..common]
                                .iter()
                                .zip(&truth[..common])
                                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                            // RGB only: alpha is 1 everywhere and would swamp the comparison.
                            let rgb = |px: &[f32]| -> Vec<f64> {
                                px.chunks_exact(4)
                                    .flat_map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                                    .collect()
                            };
                            let (img64, truth64) = (rgb(img), rgb(truth_img));
                            rows.push(Row {
                                env: name.clone(),
                                bands,
                                directions: n,
                                storage,
                                coverage,
                                method,
                                sweep_budget: budget,
                                window: *window,
                                compression: match c {
                                    Some(_) => Compression::Cpca,
                                    None => Compression::None,
                                },
                                clusters: c.map_or(0, |c| c.clusters),
                                weights: c.map_or(0, |c| c.weights),
                                values_per_voxel: values,
                                bytes_per_voxel: bytes_per_voxel(values, storage),
                                bake_ms: bake_ms + form.compress_ms,
                                frame_ms,
                                frame_fragment_ms,
                                rel_rmse: rel_rmse(&light[..common], &truth[..common]),
                                max_abs,
                                image_rel_rmse: rel_rmse(&img64, &truth64),
                            });
                        }
                    }
                }
            }
        }
    }
    Ok(rows)
}
