//! # furprt: real-time fur with precomputed radiance transfer
//!
//! An implementation of Kloetzli, *Real-Time Fur with Precomputed Radiance Transfer*, in four
//! steps that map onto the modules:
//!
//! 1. [`fur`]: procedural hairs with a tapered width and a parabolic curl, as layers
//!    (undercoat, overcoat), with antialiased coverage on every shell texel → a density volume.
//! 2. [`bake::transmittance`]: eq. 4's transmittance from every voxel toward a light at
//!    infinity, by exact voxel traversal.
//! 3. [`sh`] and [`bake`]: projection of the transmittance into real spherical harmonics
//!    (eq. 6), giving `bands²` transfer coefficients per voxel.
//! 4. [`light`]: environments and their SH projection (eq. 7); the light reaching a voxel is
//!    `Σ e_i t_i`.
//!
//! [`scene`] describes a whole run (TOML), [`output`] writes the EXR bake and the PNG contact
//! sheet. All library errors are [`Error`]; nothing here panics on user input.

pub mod bake;
pub mod error;
pub mod fur;
pub mod light;
pub mod output;
pub mod rng;
pub mod scene;
pub mod sh;

pub use error::{Error, Result};
pub use scene::Scene;
