//! The furprt command line: it parses and formats; what it computes is the library's.
//! One file per command group.

mod args;
mod bake;
mod bench;
mod common;
mod measure;
mod misc;
mod render;
mod view;

use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::args::{GpuArgs, ViewArgs};
use crate::bench::BenchOpts;

#[derive(Parser)]
#[command(
    name = "furprt",
    version = furprt::VERSION,
    about = "Real-time fur with precomputed radiance transfer"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
    Bake(bake::BakeArgs),
    /// List the Vulkan devices and what each lacks for furprt.
    Devices,
    /// Render the fur (on the patch or a mesh) to a PNG (tone-mapped) or EXR (linear) image.
    Render {
        scene: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        view: ViewArgs,
        /// Light rotation about the x axis in degrees (0: as in the scene).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        light_angle: f64,
        /// A rigged file's animation, by name or index (default: the scene's mesh.animation;
        /// none: the rest pose).
        #[arg(long, value_name = "NAME|INDEX")]
        animation: Option<String>,
        /// The animation's time in seconds (default: the scene's mesh.time).
        #[arg(long, value_name = "SECONDS")]
        time: Option<f64>,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Render the light rotating around the fur (the paper's Figure 5), or a mesh turning
    /// under it, to a GIF or a folder.
    Animate {
        scene: Option<PathBuf>,
        /// Output .gif, or a folder for numbered PNG frames.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value_t = 24)]
        frames: u32,
        /// What turns: the light (over the top, −90° to 90°) or, on a mesh, the mesh (once
        /// around the world z axis). Default: the light, or nothing with --animation.
        #[arg(long, value_enum)]
        turn: Option<render::Turn>,
        /// Play a rigged file's animation (by name or index), skinned on the GPU each frame:
        /// frame i at i / FPS seconds.
        #[arg(long, value_name = "NAME|INDEX")]
        animation: Option<String>,
        /// Frames per second of the animation's time (with --animation) and of the fur's
        /// dynamics (--dynamics on).
        #[arg(long, default_value_t = 24.0)]
        fps: f64,
        /// With --dynamics on: each frame shows the straight fur (left) beside the moving fur
        /// (right), the same pose, twice the width.
        #[arg(long)]
        beside_straight: bool,
        #[command(flatten)]
        view: ViewArgs,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Open a window on the fur (on the patch or a mesh) and move the camera, the light, the
    /// mode and the bands; or, with --frames, render N frames and exit (tests, benchmarks).
    #[command(after_help = view::HELP)]
    View(view::ViewCmd),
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
    Accuracy(measure::AccuracyArgs),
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

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Scene {
            print_default,
            scene,
        } => misc::scene(print_default, scene),
        Command::Bake(args) => bake::run(args),
        Command::Devices => misc::devices(),
        Command::Render {
            scene,
            output,
            view,
            light_angle,
            animation,
            time,
            gpu,
        } => render::render(scene, output, view, light_angle, (animation, time), gpu),
        Command::Animate {
            scene,
            output,
            frames,
            turn,
            animation,
            fps,
            beside_straight,
            view,
            gpu,
        } => render::animate(
            scene,
            output,
            frames,
            (turn, animation, fps, beside_straight),
            view,
            gpu,
        ),
        Command::View(cmd) => view::run(cmd),
        Command::Bench { scene, opts, gpu } => bench::run(scene.as_deref(), &opts, &gpu),
        Command::Accuracy(args) => measure::accuracy(args),
        Command::EnvBands { scene, max_bands } => measure::env_bands(scene, max_bands),
        Command::Probe {
            output,
            width,
            height,
        } => misc::probe(output, width, height),
        Command::Sheet {
            scene,
            output,
            threads,
            scale,
        } => misc::sheet(scene, output, threads, scale),
        Command::CoverageError { steps } => {
            measure::coverage_error(steps.max(2));
            Ok(())
        }
    }
}
