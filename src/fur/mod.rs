//! Step 1 of the paper: the fur volume.
//!
//! [`hairs`] places procedural hairs, [`coverage`] turns each cross-section into antialiased
//! texel coverage ([`coverage_error`] measures the paper's approximations of it), and [`volume`] combines them into the density volume that the bake reads.

pub mod coverage;
pub mod coverage_error;
pub mod hairs;
pub mod tint;
pub mod volume;

pub use tint::TintVolume;
pub use volume::DensityVolume;
