//! Steps 2 and 3 of the paper: bake eq. 4's transmittance and project it into real SH.
//!
//! The transfer of voxel `x` is `t_i(x) = ∫ T(x, ω) Y_i(ω) dω`, estimated over the scene's
//! direction set with weight `4π/N`. For an environment with coefficients `e_i`
//! ([`crate::light`]), the light reaching the voxel is `Σ e_i t_i(x)`; its ground truth,
//! `∫ env(ω) T(x, ω) dω`, is integrated directly by [`light_ground_truth`].
//!
//! Two methods compute the optical paths (`bake.method`): [`transmittance`](mod@transmittance), the paper's
//! per-voxel march (exact, the baseline), and [`sweep`], which walks one pattern per direction
//! per shell and reuses the shell before it (the fast approximation, and the default). [`cpu`] is the reference
//! implementation of both; every GPU path is tested against it.

pub mod cpu;
pub mod gpu;
pub mod sweep;
pub mod transmittance;

pub use cpu::{bake_cpu, light_ground_truth, light_ground_truths, BakeDesc, Transfer};
pub use transmittance::{optical_path, transmittance, MarchDesc, RayEnd};
