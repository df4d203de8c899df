//! Step 1 of the paper: the fur volume.
//!
//! [`hairs`] places procedural hairs, [`coverage`] turns each cross-section into antialiased
//! texel coverage, and [`volume`] combines them into the density volume that the bake reads.

pub mod coverage;
pub mod hairs;
pub mod volume;

pub use volume::DensityVolume;
