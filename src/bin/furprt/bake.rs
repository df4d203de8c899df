//! `furprt bake`: bake a scene to EXR, check the GPU against the CPU, explain what is left out.

use std::path::PathBuf;

use anyhow::Result;

use furprt::bake::sweep::{Lattice, Summary};
use furprt::bake::BakeDesc;
use furprt::fur::DensityVolume;
use furprt::output;
use furprt::scene::{BakeMethod, Scene, Skin};

use crate::args::{Device, GpuArgs};
use crate::common::{bake_scene, check_output, compressed, gpu_bake, load_scene, thread_pool};

/// `furprt bake`'s options.
#[derive(clap::Args)]
pub struct BakeArgs {
    /// Scene file (default: the embedded default scene).
    pub scene: Option<PathBuf>,
    /// Where the bake runs.
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: Device,
    /// Output .exr path (optional with --check).
    #[arg(short, long, required_unless_present = "check")]
    pub output: Option<PathBuf>,
    /// Worker threads for the CPU bake (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Bake on both the CPU and the GPU and print the largest difference.
    #[arg(long)]
    pub check: bool,
    /// Print what the bake leaves out for this scene, and why.
    #[arg(long)]
    pub explain: bool,
    #[command(flatten)]
    pub gpu: GpuArgs,
}

pub fn run(a: BakeArgs) -> Result<()> {
    let BakeArgs {
        scene,
        device,
        output,
        threads,
        check,
        explain,
        gpu,
    } = a;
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
        let (max_t, max_d) = (cpu.max_abs(), cpu.max_abs_diff(&gpu_t));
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
        // A scene with `[compress]` gets the compressed layout (docs/transfer.md).
        match compressed(&scene, &transfer)? {
            Some(c) => output::exr::write_compressed(o, &vol, &c)?,
            None => output::exr::write_bake(o, &vol, &transfer)?,
        }
        eprintln!("wrote {}", o.display());
    }
    Ok(())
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
    match furprt::compress::CpcaDesc::from_scene(scene) {
        Some(c) => println!(
            "explain: {} bands ({k} coefficients) compressed to a cluster id and {} weights (CPCA, {} clusters) in {} texture layers per shell",
            scene.bake.bands,
            c.weights,
            c.clusters,
            furprt::transfer::layers_per_shell(c.weights + 1)
        ),
        None => println!(
            "explain: {} bands ({k} coefficients) in {} texture layers per shell",
            scene.bake.bands,
            furprt::transfer::layers_per_shell(k)
        ),
    }
    if scene.bake.skin == Skin::Opaque {
        println!(
            "explain: opaque skin: the {} directions below the horizon are not marched (T = 0)",
            scene.bake.directions / 2
        );
    }
    let Ok(desc) = BakeDesc::from_scene(scene) else {
        return;
    };
    if scene.bake.snap_deg > 0.0 {
        let moves = desc.snap_moves_deg();
        let moved = moves.iter().filter(|m| **m > 0.0).count();
        println!(
            "explain: bake.snap_deg = {}: {moved} of {} directions moved onto the lattice, by {:.2}° on average and {:.2}° at most",
            scene.bake.snap_deg,
            moves.len(),
            moves.iter().sum::<f64>() / moves.len().max(1) as f64,
            moves.iter().fold(0.0f64, |m, v| m.max(*v))
        );
    }
    if scene.bake.method == BakeMethod::Sweep {
        let s = Summary::of(
            &Lattice::of(&vol, desc.walk()),
            &desc.march,
            &desc.directions,
            vol.shells,
        );
        let strides: Vec<String> = s
            .by_stride
            .iter()
            .map(|(m, n)| format!("{m}: {n}"))
            .collect();
        println!(
            "explain: sweep, budget {} texel steps: directions per stride (shells walked between reads) {{{}}}; {} directions walk to the top and read no shell (the steep ones, moving under bake.sweep_steep = {} texels sideways per shell, and any whose stride spans the fur); {:.1} density reads per voxel and direction on average",
            desc.sweep_budget,
            strides.join(", "),
            s.to_top,
            desc.sweep_steep,
            s.reads_per_voxel
        );
        println!(
            "explain: sweep: {} of {} directions read only voxel centres (or never read a shell), so the sweep is the exact march along them; the other {} read bilinearly; {} directions have rays cut short inside the volume by bake.max_ray_length (handled by a truncation window, not left out)",
            s.exact,
            s.walked,
            s.walked - s.exact,
            s.windows
        );
    } else {
        println!("explain: bake.method = \"march\": the sweep's patterns, rings and pipeline are not built");
    }
}
