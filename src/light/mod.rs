//! Lighting environments and their projection to SH (paper eq. 7).
//!
//! An environment is a radiance function on the sphere of directions, `env(ω)`, with `ω` a
//! unit vector (`z` along the skin normal). Its SH coefficients are
//! `e_i = ∫ env(ω) Y_i(ω) dω`, estimated over the bake's direction set with the equal weight
//! `4π/N`. The paper's eq. 7 writes the plain mean `(1/N) Σ env(r_i) Y_i(r_i)`, which is
//! `e_i / 4π`; furprt keeps the factor so that the light reaching a voxel is exactly
//! `Σ e_i t_i = ∫ env·T dω` with the transfer of `bake` (which carries the same weight).

use glam::{DMat3, DVec3};

use crate::scene::{EnvironmentDesc, EnvironmentKind};
use crate::sh::Basis;

#[derive(Clone, Debug, PartialEq)]
pub enum Environment {
    /// The same radiance from every direction.
    Constant(f64),
    /// Green 2003's test light, `max(0, 5cosθ − 4) + max(0, −4·sin(θ−π)·cos(φ−2.5) − 3)`,
    /// scaled by `intensity` and seen through `rotation` (`env(ω) = green(Rᵀω)`).
    Green { intensity: f64, rotation: DMat3 },
}

impl Environment {
    pub fn from_desc(desc: &EnvironmentDesc) -> Self {
        let [rx, ry, rz] = desc.rotation_deg.map(f64::to_radians);
        let rotation =
            DMat3::from_rotation_z(rz) * DMat3::from_rotation_y(ry) * DMat3::from_rotation_x(rx);
        match desc.kind {
            EnvironmentKind::Constant => Environment::Constant(desc.intensity),
            EnvironmentKind::Green => Environment::Green {
                intensity: desc.intensity,
                rotation,
            },
        }
    }

    /// The same environment turned by `r` (applied after its own rotation).
    pub fn rotated(&self, r: DMat3) -> Self {
        match self {
            Environment::Constant(c) => Environment::Constant(*c),
            Environment::Green {
                intensity,
                rotation,
            } => Environment::Green {
                intensity: *intensity,
                rotation: r * *rotation,
            },
        }
    }

    /// Radiance arriving from direction `dir` (unit vector).
    pub fn radiance(&self, dir: DVec3) -> f64 {
        match self {
            Environment::Constant(c) => *c,
            Environment::Green {
                intensity,
                rotation,
            } => intensity * green(rotation.transpose() * dir),
        }
    }

    /// `e_i = Σ_d env(d) Y_i(d) · 4π/N` over `dirs` (eq. 7 with the solid-angle weight).
    pub fn project(&self, basis: &Basis, dirs: &[DVec3]) -> Vec<f64> {
        let k = basis.num_coeffs();
        let w = crate::sh::directions::weight(dirs.len());
        let mut e = vec![0.0; k];
        let mut y = vec![0.0; k];
        for d in dirs {
            let l = self.radiance(*d);
            if l == 0.0 {
                continue;
            }
            basis.eval(*d, &mut y);
            for (ei, yi) in e.iter_mut().zip(&y) {
                *ei += w * l * yi;
            }
        }
        e
    }
}

/// Green's test light at unit direction `d` (θ from +z, φ = atan2(y, x)).
pub fn green(d: DVec3) -> f64 {
    let cos_t = d.z.clamp(-1.0, 1.0);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = d.y.atan2(d.x);
    // sin(θ − π) = −sin θ.
    (5.0 * cos_t - 4.0).max(0.0) + (4.0 * sin_t * (phi - 2.5).cos() - 3.0).max(0.0)
}
