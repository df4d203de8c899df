//! Step 1 of the paper: the fur volume.
//!
//! [`hairs`] places procedural hairs, [`coverage`] turns each cross-section into antialiased
//! texel coverage ([`coverage_error`] measures the paper's approximations of it), and [`volume`] combines them into the density volume that the bake reads.

pub mod coverage;
pub mod coverage_error;
pub mod dynamics;
pub mod extras;
pub mod hairs;
pub mod prefilter;
pub mod tangent;
pub mod tint;
pub mod volume;

pub use extras::VoxelExtras;
pub use tangent::TangentVolume;
pub use tint::TintVolume;
pub use volume::DensityVolume;

/// A 16×16×8 tile of the default scene with a twentieth of its hairs (unit tests).
#[cfg(test)]
pub(crate) fn small_test_scene() -> crate::Scene {
    let mut scene = crate::Scene::default();
    scene.volume.width = 16;
    scene.volume.height = 16;
    scene.volume.shells = 8;
    for l in &mut scene.layers {
        l.count /= 20;
    }
    scene
}
