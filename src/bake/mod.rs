//! Steps 2 and 3 of the paper: bake eq. 4's transmittance and project it into real SH.
//!
//! The transfer of voxel `x` is `t_i(x) = ∫ T(x, ω) Y_i(ω) dω`, estimated over the scene's
//! direction set with weight `4π/N`. For an environment with coefficients `e_i`
//! ([`crate::light`]), the light reaching the voxel is `Σ e_i t_i(x)`; its ground truth,
//! `∫ env(ω) T(x, ω) dω`, is integrated directly by [`light_ground_truth`].
//!
//! Split by method and by device:
//! * methods (`bake.method`): [`transmittance`](mod@transmittance), the paper's per-voxel
//!   march (exact, the baseline), and [`sweep`], which walks one pattern per direction per
//!   shell and reuses the shell before it (the fast approximation, and the default);
//! * devices: [`cpu`], the f64 reference of both methods, and [`gpu`], the compute-shader
//!   bake, tested against it;
//! * shared: [`desc`] (what a bake computes), [`check`] (the checks before allocating) and
//!   [`truth`] (ground truth).
//!
//! Within `bake`, `cpu` and `gpu` use the method modules and the shared ones; the method
//! modules use neither device (`tests/layering.rs`).

pub mod check;
pub mod cpu;
pub mod desc;
pub mod gpu;
pub mod sweep;
pub mod transmittance;
pub mod truth;

pub use crate::transfer::Transfer;
pub use cpu::bake_cpu;
pub use desc::BakeDesc;
pub use transmittance::{optical_path, transmittance, MarchDesc, RayEnd};
pub use truth::{light_ground_truth, light_ground_truths};
