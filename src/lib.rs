//! # furprt: real-time fur with precomputed radiance transfer
//!
//! An implementation of Kloetzli, *Real-Time Fur with Precomputed Radiance Transfer*, in four
//! steps that map onto the modules:
//!
//! 1. [`fur`]: procedural hairs with a tapered width and a parabolic curl, as layers
//!    (undercoat, overcoat), with antialiased coverage on every shell texel → a density volume.
//! 2. [`bake::transmittance`](mod@bake::transmittance): eq. 4's transmittance from every voxel toward a light at
//!    infinity, by exact voxel traversal.
//! 3. [`sh`] and [`bake`]: projection of the transmittance into real spherical harmonics
//!    (eq. 6), giving `bands²` transfer coefficients per voxel.
//! 4. [`light`]: environments and their SH projection (eq. 7); the light reaching a voxel is
//!    `Σ e_i t_i`.
//!
//! [`transfer`] is the bake→render contract: the coefficients and the texture-array layout
//! the GPU bake writes and the renderer samples. [`scene`] describes a whole run (TOML),
//! [`output`] writes the EXR bake and the PNG contact sheet, [`gpu`] is the Vulkan mechanics
//! (no domain type), and [`accuracy`] and [`select`] measure the rest against ground truth.
//! All library errors are [`Error`]; nothing here panics on user input.
//!
//! # Layers
//! Modules are layered in the pipeline's order: each uses only the modules its row names
//! (`tests/layering.rs` reads this table and every `crate::` path under `src/`, and within
//! each folder the sibling modules form no cycle). See `docs/architecture.md`.
//!
//! | module | may use |
//! |---|---|
//! | `error`, `rng` | nothing |
//! | `gpu` | `error` |
//! | `scene`, `sh` | `error` |
//! | `fur` | `error`, `rng`, `scene` |
//! | `mesh` | `error` |
//! | `transfer` | `error`, `scene`, `fur`, `sh` |
//! | `compress` | `error`, `rng`, `scene`, `transfer` |
//! | `output` | `error`, `scene`, `fur`, `transfer`, `compress` |
//! | `light` | `error`, `scene`, `sh`, `output` |
//! | `bake` | `error`, `scene`, `fur`, `sh`, `transfer`, `gpu` |
//! | `render` | `error`, `scene`, `fur`, `sh`, `mesh`, `transfer`, `compress`, `gpu` |
//! | `cache` | `error`, `scene`, `fur`, `transfer`, `output` |
//! | `select`, `accuracy`, `bench` | anything |
//!
//! ```
//! use furprt::bake::{bake_cpu, BakeDesc};
//! use furprt::fur::DensityVolume;
//! use furprt::light::Environment;
//! use furprt::sh::Basis;
//!
//! // A small tile of the default fur, 16 directions, 3 bands (9 functions).
//! let scene = furprt::Scene::from_toml(
//!     "[volume]\nwidth = 8\nheight = 8\nshells = 4\n[bake]\nbands = 3\ndirections = 16\n",
//!     "example",
//! )?;
//! let volume = DensityVolume::from_scene(&scene);
//! let desc = BakeDesc::from_scene(&scene)?;
//! let transfer = bake_cpu(&volume, &desc, &|_voxels_done| {})?;
//! assert_eq!(transfer.num_coeffs(), 9);
//!
//! // Light reaching every voxel under the scene's environment: Σ e_i t_i.
//! let env = Environment::from_desc(&scene.environment, None)?;
//! let light = transfer.light(&env.project(&Basis::new(desc.bands), &desc.directions));
//! assert_eq!(light.len(), volume.voxels());
//! # Ok::<(), furprt::Error>(())
//! ```

// Library code has no panic paths on input or on Vulkan results (tests may unwrap).
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod accuracy;
pub mod bake;
pub mod bench;
pub mod cache;
pub mod compress;
pub mod error;
pub mod fur;
pub mod gpu;
pub mod light;
pub mod mesh;
pub mod output;
pub mod render;
pub mod rng;
pub mod scene;
pub mod select;
pub mod sh;
pub mod transfer;

pub use error::{Error, Result};
pub use scene::Scene;

/// furprt's version and the hash of the shader manifest it embeds
/// (`gpu::shaders::MANIFEST_HASH`): `furprt --version` prints it, and a host can log it.
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (shader manifest ",
    env!("FURPRT_SHADER_MANIFEST"),
    ")"
);

/// The README's Rust example compiles (`cargo test --doc`).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
