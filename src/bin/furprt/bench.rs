//! `furprt bench`: every measurement of one scene in one run on one device, as ratios against
//! baselines measured in the same run (the measurements are `furprt::bench`'s).

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use furprt::accuracy::median;
use furprt::bake::{self, BakeDesc, Transfer};
use furprt::bench;
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::render::{self, MeshView, Mode, Offscreen, SceneView};
use furprt::scene::BakeMethod;
use furprt::sh::Basis;

mod json;

use self::json::{
    character_json, dynamics_json, filter_json, mesh_filter_json, mesh_json, order_json, ratio,
};
use crate::args::GpuArgs;
use crate::common::{context, fail_on_validation, load_scene, scene_dir};

/// What `furprt bench` measures and how it prints it.
#[derive(clap::Args, Clone, Debug)]
pub struct BenchOpts {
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
    /// Also time fur on a mesh (`default`: the built-in torus, `plane`, or a .gltf / .glb
    /// file): every mode, the scene's band count, 2 and 8 bands, alternating frame by frame;
    /// reported as `render.mesh`.
    #[arg(long, value_name = "default|plane|FILE")]
    mesh: Option<String>,
}

/// `furprt bench`: the GPU bake and the CPU bake of one scene, the environment projection,
/// and the frame time of every mode, all in one run on one device.
pub fn run(scene_path: Option<&Path>, opts: &BenchOpts, gpu: &GpuArgs) -> Result<()> {
    let BenchOpts {
        json,
        frames,
        width,
        height,
        scaling,
        bake_rounds,
        ..
    } = opts.clone();
    let dir = scene_dir(scene_path);
    let scene = load_scene(scene_path)?;
    // The mesh of `--mesh`, read before any bake so that a bad file fails at once.
    let mesh_view = match &opts.mesh {
        None => None,
        Some(m) => {
            let mut s = scene.clone();
            crate::args::ViewArgs::with_mesh(m.clone()).apply(&mut s)?;
            let view = MeshView::from_scene(&s, dir.as_deref())?;
            Some(view.ok_or_else(|| anyhow::anyhow!("--mesh {m}: not a mesh"))?)
        }
    };
    let (w, h) = (width.unwrap_or(1280), height.unwrap_or(1024));
    let ctx = context(gpu)?;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene)?;
    eprintln!("bench: gpu bake on {} ...", ctx.device_name);
    // One GPU bake, its time and its peak resident memory above the resident size before it.
    let measured = |desc: &BakeDesc| -> Result<(Transfer, f64, Option<f64>)> {
        let b = bench::timed_gpu_bake(&ctx, &vol, desc, scene.bake.storage)?;
        Ok((b.transfer, b.ms, b.peak_rss_mib))
    };
    let (transfer, first_ms, peak_rss_mib) = measured(&desc)?;
    let data_mib = bench::bake_data_mib(&vol, desc.bands, scene.bake.storage);
    // The other method in the same run: the paper's per-voxel march (the naive baseline) and
    // the sweep, whichever the scene does not use.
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
            let s = bench::scaled_scene(&scene, f)?;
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
    let slope = bench::loglog_slope(&scale_rows.iter().map(|r| (r.1, r.2)).collect::<Vec<_>>());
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
    let extras = furprt::fur::VoxelExtras::from_scene(&scene, &vol);
    let mut off = Offscreen::new_surface(
        &ctx,
        &vol,
        &transfer,
        scene.bake.storage,
        [w, h],
        &Mode::ALL,
        render::Surface::Patch,
        render::OffscreenOptions::new(sv.lod.rule.max_level(), &extras),
    )?;
    eprintln!(
        "bench: fragment, texture and floor modes alternating, {frames} frames each at {w}×{h} ..."
    );
    let result = bench::mode_frames(&ctx, &mut off, &sv, &e, [w, h], frames);
    let times: std::collections::BTreeMap<String, f64> = match &result {
        Ok(t) => Mode::ALL
            .iter()
            .zip(t)
            .map(|(m, ms)| (format!("{m:?}").to_lowercase(), *ms))
            .collect(),
        Err(_) => Default::default(),
    };
    let destroyed = off.destroy(&ctx);
    result?;
    destroyed?;
    eprintln!(
        "bench: filters none, mip and prefiltered × 3 modes alternating, at the scene's camera and {}× as far, {frames} frames each at {w}×{h} ...",
        bench::filter::FAR
    );
    let filter_views = bench::filter_frames(
        &ctx,
        &vol,
        (&transfer, scene.bake.storage),
        &sv,
        render::OffscreenOptions::new(sv.lod.rule.max_level(), &extras),
        &e,
        [w, h],
        frames,
    )?;
    let filter_json = filter_json(&filter_views);
    let mode = scene.render.mode;
    eprintln!("bench: levels of detail 0..=3, {mode:?} mode, {frames} frames each at {w}×{h} ...");
    let lod = bench::lod_frames(
        &ctx,
        &vol,
        (&transfer, scene.bake.storage),
        &sv,
        &e,
        mode,
        [w, h],
        frames,
    )?;
    let mesh_bench = match &mesh_view {
        None => None,
        Some(view) => {
            eprintln!("bench: mesh, 3 modes × {{scene's, 2, 8}} bands, {frames} frames each at {w}×{h} ...");
            let env_for = |b: usize| -> furprt::Result<Vec<f64>> {
                Ok(env.project(&Basis::new(b), &desc.directions))
            };
            Some(bench::mesh_frames(
                &ctx,
                &vol,
                (&transfer, scene.bake.storage),
                view,
                [w, h],
                frames,
                &env_for,
            )?)
        }
    };
    let mesh_filter = match &mesh_view {
        None => vec![],
        Some(view) => {
            eprintln!(
                "bench: mesh, filters none, mip and prefiltered × 3 modes alternating, at the scene's camera and {}× as far, {frames} frames each at {w}×{h} ...",
                bench::filter::FAR
            );
            bench::mesh_filter_frames(
                &ctx,
                &vol,
                (&transfer, scene.bake.storage),
                view,
                &e,
                [w, h],
                frames,
            )?
        }
    };
    let order = match &mesh_view {
        None => None,
        Some(view) => {
            eprintln!("bench: mesh, orders shell, sorted and exact alternating, texture mode, {frames} frames each at {w}×{h} ...");
            Some(bench::order_frames(
                &ctx,
                &vol,
                (&transfer, scene.bake.storage),
                view,
                &e,
                [w, h],
                frames,
            )?)
        }
    };
    let dynamics = match &mesh_view {
        None => None,
        Some(view) => {
            eprintln!("bench: mesh, fur dynamics off and on alternating, texture mode, {frames} frames each at {w}×{h} ...");
            Some(bench::dynamics_frames(
                &ctx,
                &vol,
                (&transfer, scene.bake.storage),
                view,
                &e,
                [w, h],
                frames,
            )?)
        }
    };
    let character = match mesh_view.as_ref().filter(|v| v.skin.is_some()) {
        None => None,
        Some(view) => {
            eprintln!("bench: the character posed on the GPU each frame, texture and fragment modes, {frames} frames each at {w}×{h} ...");
            Some(bench::character_frames(
                &ctx,
                &vol,
                (&transfer, scene.bake.storage),
                view,
                [w, h],
                frames,
                &e,
            )?)
        }
    };
    eprintln!(
        "bench: the patch without and with fins ({} per tile and axis), 3 modes, {frames} frames each at {w}×{h} ...",
        sv.fin_slices
    );
    let patch_fins = bench::patch_fins_frames(
        &ctx,
        &vol,
        (&transfer, scene.bake.storage),
        &sv,
        &e,
        [w, h],
        frames,
    )?;
    eprintln!(
        "bench: per-shell band counts within 1 % of the full bands' light against the plain transfer, fragment and texture modes, {frames} frames each at {w}×{h} ..."
    );
    let (shell_bands, shell_times) = bench::shell_bands_frames(
        &ctx,
        &vol,
        (&transfer, scene.bake.storage),
        &sv,
        &e,
        0.01,
        [w, h],
        frames,
    )?;
    let plain_values = 4 * furprt::transfer::layers_per_shell(transfer.num_coeffs());
    let mut shell_json = serde_json::Map::new();
    for (mode, (plain, per)) in ["fragment", "texture"].iter().zip(shell_times) {
        shell_json.insert(
            mode.to_string(),
            serde_json::json!({ "plain": plain, "per_shell": per, "per_shell_over_plain": per / plain }),
        );
    }
    shell_json.insert("tolerance".into(), 0.01.into());
    shell_json.insert("bands".into(), serde_json::json!(shell_bands.per_shell));
    shell_json.insert(
        "values_per_voxel".into(),
        shell_bands.values_per_voxel().into(),
    );
    shell_json.insert("plain_values_per_voxel".into(), plain_values.into());
    let mut fins_json = serde_json::Map::new();
    for (mode, (off, on)) in Mode::ALL.iter().zip(patch_fins) {
        let key = format!("{mode:?}").to_lowercase();
        fins_json.insert(
            key,
            serde_json::json!({ "off": off, "on": on, "fins_share": (on - off) / on }),
        );
    }
    fins_json.insert("slices".into(), sv.fin_slices.into());
    eprintln!(
        "bench: the strand highlight off and on, 3 modes, {frames} frames each at {w}×{h} ..."
    );
    let mut surfaces = vec![("patch", render::SurfaceView::Patch(sv.clone()))];
    if let Some(v) = &mesh_view {
        surfaces.push(("mesh", render::SurfaceView::Mesh(v.clone())));
    }
    let mut specular = serde_json::Map::new();
    let mut specular_rows = vec![];
    for (name, view) in &surfaces {
        let t = bench::specular_frames(
            &ctx,
            &scene,
            &vol,
            (&transfer, scene.bake.storage),
            view,
            &e,
            [w, h],
            frames,
        )?;
        let mut per_mode = serde_json::Map::new();
        for (mode, (off, on)) in Mode::ALL.iter().zip(t) {
            let key = format!("{mode:?}").to_lowercase();
            per_mode.insert(
                key.clone(),
                serde_json::json!({ "off": off, "on": on, "on_over_off": on / off }),
            );
            specular_rows.push((*name, key, off, on));
        }
        specular.insert(name.to_string(), per_mode.into());
    }
    eprintln!("bench: the compressed transfer (8 bands, CPCA 16 × 24) against {} bands, texture and fragment modes, {frames} frames each at {w}×{h} ...", transfer.bands);
    let env_for = |b: usize| -> furprt::Result<Vec<f64>> {
        Ok(env.project(&Basis::new(b), &desc.directions))
    };
    let cpca = furprt::compress::CpcaDesc {
        clusters: 16,
        weights: 24,
        iterations: 20,
        refine: 0,
        seed: scene.seed,
    };
    let cb = bench::compressed_frames(
        &ctx,
        &scene,
        &vol,
        (&transfer, scene.bake.storage),
        (8, &cpca),
        &sv,
        &env_for,
        [w, h],
        frames,
    )?;
    fail_on_validation(&ctx)?;
    eprintln!("bench: the host conventions (one sample, reverse-Z, 4× MSAA, 4× with alpha to coverage), texture mode, {frames} frames each at {w}×{h} ...");
    let targets = bench::target_frames(
        &ctx,
        &vol,
        (&transfer, scene.bake.storage),
        &sv,
        &env_for(transfer.bands)?,
        [w, h],
        frames,
    )?;
    fail_on_validation(&ctx)?;
    let base = targets.first().map_or(f64::NAN, |t| t.1);
    let mut target_json = serde_json::Map::new();
    for (name, ms) in &targets {
        target_json.insert(
            name.to_string(),
            serde_json::json!({ "ms": ms, "over_one_sample": ms / base }),
        );
    }
    eprintln!("bench: furprt's start (bake objects and every render mode's) on fresh contexts, cold and with a warm pipeline cache, 3 rounds ...");
    let new_context = |seed: Vec<u8>| {
        furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
            validation: gpu.validate,
            device_name: gpu.name.clone(),
            pipeline_cache: Some(seed),
        })
    };
    let start = bench::pipeline_start(
        &new_context,
        &|c| bench::scene_start(c, &vol, &desc, (&transfer, scene.bake.storage)),
        3,
    )?;
    if !start.validation.is_empty() {
        anyhow::bail!(
            "validation reported {} message(s):\n{}",
            start.validation.len(),
            start.validation.join("\n")
        );
    }
    let mesh_json = mesh_bench.as_ref().map(|m| {
        let mut j = mesh_json(m, opts.mesh.as_deref().unwrap_or(""));
        j["filter"] = mesh_filter_json(&mesh_filter);
        j
    });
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
            // Texture over the floor from the same alternating run (docs/performance.md).
            "frame_ratios": {
                "texture_over_floor": ratio(times["texture"], times["floor"]),
                "fragment_over_texture": ratio(times["fragment"], times["texture"]),
            },
            "frame_ms_by_lod": lod.iter().map(|(level, shells, ms)| serde_json::json!({
                "level": level, "shells": shells, "ms": ms, "mode": format!("{mode:?}").to_lowercase(),
            })).collect::<Vec<_>>(),
            "filter": filter_json,
            "mesh": mesh_json,
            "character": character.as_ref().map(character_json),
            "order_frame_ms": order.as_ref().map(order_json),
            "dynamics_ms": dynamics.as_ref().map(dynamics_json),
            "specular_frame_ms": specular,
            "patch_fins_frame_ms": fins_json,
            "shell_bands_frame_ms": shell_json,
            "target_frame_ms": target_json,
            "start_ms": {
                "cold": start.cold_ms,
                "warm": start.warm_ms,
                "warm_over_cold": start.warm_ms / start.cold_ms,
                "cache_bytes": start.cache_bytes,
                "rounds": start.rounds,
            },
            "compressed_frame_ms": {
                "plain": { "bands": cb.plain_bands, "values_per_voxel": cb.plain_bands * cb.plain_bands, "ms": cb.plain_ms, "fragment_ms": cb.plain_fragment_ms },
                "cpca": { "bands": cb.bands, "clusters": cb.clusters, "weights": cb.weights, "values_per_voxel": cb.weights + 1, "ms": cb.cpca_ms, "fragment_ms": cb.cpca_fragment_ms },
                "cpca_over_plain": cb.cpca_ms / cb.plain_ms,
                "fragment_cpca_over_plain": cb.cpca_fragment_ms / cb.plain_fragment_ms,
                "bake_ms": cb.bake_ms,
                "compress_ms": cb.compress_ms,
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
        let full = lod.first().map_or(f64::NAN, |l| l.2);
        for (level, shells, ms) in &lod {
            println!(
                "frame, lod {level} ({shells:>2} sh.) {ms:10.1} ms   (over level 0: {:.2}; {mode:?} mode)",
                ms / full
            );
        }
        if let Some(m) = &mesh_bench {
            print_mesh(m);
        }
        for v in &mesh_filter {
            for (f, row) in furprt::scene::Filter::ALL.iter().zip(&v.ms) {
                println!(
                    "mesh, {:<5} {:<11} fragment {:8.1} ms, texture {:8.1} ms, floor {:8.1} ms",
                    v.name,
                    format!("{f:?}").to_lowercase(),
                    row[0],
                    row[1],
                    row[2]
                );
            }
        }
        if let Some(o) = &order {
            println!(
                "mesh, orders          shell {:.1} ms, sorted {:.1} ms ({:.2}×; {} clusters, {} slabs), exact {:.1} ms ({:.2}×)",
                o.frame_ms[0],
                o.frame_ms[1],
                o.frame_ms[1] / o.frame_ms[0],
                o.clusters,
                o.slices,
                o.frame_ms[2],
                o.frame_ms[2] / o.frame_ms[0]
            );
        }
        if let Some(d) = &dynamics {
            println!(
                "mesh, dynamics        pass {:.2} ms ({:.2} % of the texture frame, {} vertices), frame off {:.1} ms, on {:.1} ms ({:.2}×)",
                d.pass_ms,
                100.0 * d.pass_ms / d.frame_ms[0],
                d.vertices,
                d.frame_ms[0],
                d.frame_ms[1],
                d.frame_ms[1] / d.frame_ms[0]
            );
        }
        if let Some(c) = &character {
            println!(
                "character             {} vertices, {} joints: frame {:.1} ms posed, {:.1} ms still; skinning {:.2} ms ({:.3} of the frame), rotation {:.2} ms, with the lit atlas {:.2} ms",
                c.vertices,
                c.joints,
                c.frame_ms,
                c.unskinned_frame_ms,
                c.skin_ms,
                c.skin_ms / c.frame_ms,
                c.rotation_ms,
                c.rotation_and_atlas_ms
            );
        }
        for (name, ms) in &targets {
            println!(
                "target, {name:<24} {ms:8.1} ms (over one sample {:.2})",
                ms / base
            );
        }
        println!(
            "start, cold          {:8.1} ms, warm pipeline cache {:.1} ms (warm / cold = {:.2}; {} bytes cached)",
            start.cold_ms,
            start.warm_ms,
            start.warm_ms / start.cold_ms,
            start.cache_bytes
        );
        println!(
            "compressed, texture  {:8.1} ms ({} bands), {:8.1} ms (CPCA {} × {} of {} bands; over plain {:.2}; compressed in {:.1} s)",
            cb.plain_ms,
            cb.plain_bands,
            cb.cpca_ms,
            cb.clusters,
            cb.weights,
            cb.bands,
            cb.cpca_ms / cb.plain_ms,
            cb.compress_ms / 1e3
        );
        println!(
            "compressed, fragment {:8.1} ms ({} bands), {:8.1} ms (CPCA, four texels per fragment; over plain {:.2})",
            cb.plain_fragment_ms,
            cb.plain_bands,
            cb.cpca_fragment_ms,
            cb.cpca_fragment_ms / cb.plain_fragment_ms
        );
        for (mode, (plain, per)) in ["fragment", "texture"].iter().zip(shell_times) {
            println!(
                "per-shell bands, {mode:<8} {plain:8.1} ms plain, {per:8.1} ms per-shell ({:.1} values per voxel instead of {plain_values}; per-shell / plain {:.2})",
                shell_bands.values_per_voxel(),
                per / plain
            );
        }
        for (mode, (off, on)) in Mode::ALL.iter().zip(patch_fins) {
            let mode = format!("{mode:?}").to_lowercase();
            println!(
                "patch fins, {mode:<8} {off:8.1} ms off, {on:8.1} ms on   (their share of the frame {:.3})",
                (on - off) / on
            );
        }
        for (surface, mode, off, on) in &specular_rows {
            println!(
                "highlight, {surface:<5} {mode:<8} {off:8.1} ms off, {on:8.1} ms on   (on / off = {:.2})",
                on / off
            );
        }
    }
    Ok(())
}

fn print_mesh(m: &bench::MeshBench) {
    println!(
        "mesh                  {} vertices, {} triangles, lit atlas {}×{}",
        m.vertices, m.triangles, m.atlas[0], m.atlas[1]
    );
    for (b, [f, t, l]) in &m.frame_ms {
        println!(
            "mesh frame, {b} bands   texture {t:8.1} ms, fragment {f:8.1} ms, floor {l:8.1} ms   (texture / floor = {:.2}, fragment / floor = {:.2})",
            ratio(*t, *l),
            ratio(*f, *l)
        );
    }
    let [ff, ft, fl] = m.fins_frame_ms;
    println!(
        "mesh frame with fins  texture {ft:8.1} ms, fragment {ff:8.1} ms, floor {fl:8.1} ms   ({} fins; their share of the texture frame {:.3})",
        m.edges,
        ratio(ft - m.frame_ms[0].1[1], ft)
    );
    println!(
        "mesh rotation pass    {:10.2} ms   (with the lit atlas {:.2} ms)",
        m.rotation_ms, m.rotation_and_atlas_ms
    );
}
