//! Lighting environments and their projection to SH (paper eq. 7).
//!
//! An environment is a radiance function on the sphere of directions, `env(ω)`, with `ω` a
//! unit vector (`z` along the skin normal). Its SH coefficients are
//! `e_i = ∫ env(ω) Y_i(ω) dω`, estimated over the bake's direction set with the equal weight
//! `4π/N`. The paper's eq. 7 writes the plain mean `(1/N) Σ env(r_i) Y_i(r_i)`, which is
//! `e_i / 4π`; furprt keeps the factor so that the light reaching a voxel is exactly
//! `Σ e_i t_i = ∫ env·T dω` with the transfer of `bake` (which carries the same weight).

pub mod probe;

use std::path::Path;
use std::sync::Arc;

use glam::{DMat3, DVec3};

use crate::error::Result;
use crate::scene::{EnvironmentDesc, EnvironmentKind};
use crate::sh::Basis;
pub use probe::Probe;

#[derive(Clone, Debug, PartialEq)]
pub enum Environment {
    /// The same radiance from every direction.
    Constant(f64),
    /// Green 2003's test light, `max(0, 5cosθ − 4) + max(0, −4·sin(θ−π)·cos(φ−2.5) − 3)`,
    /// scaled by `intensity` and seen through `rotation` (`env(ω) = green(Rᵀω)`).
    Green { intensity: f64, rotation: DMat3 },
    /// A directional lobe `intensity · max(0, ω·a)^sharpness` around `a = R·ẑ`.
    Lobe {
        intensity: f64,
        sharpness: f64,
        rotation: DMat3,
    },
    /// Another environment whose SH projection is windowed (`[environment] window`); its
    /// radiance, and so every ground truth, is the inner environment's.
    Windowed {
        inner: Box<Environment>,
        window: ShWindow,
    },
    /// A lat-long probe (luminance), `env(ω) = intensity · probe(Rᵀω)`.
    Probe {
        intensity: f64,
        rotation: DMat3,
        probe: Arc<Probe>,
    },
}

impl Environment {
    /// The environment a scene describes; a probe path is taken relative to `base_dir`.
    pub fn from_desc(desc: &EnvironmentDesc, base_dir: Option<&Path>) -> Result<Self> {
        let rotation = crate::scene::rotation_deg(desc.rotation_deg);
        let intensity = desc.intensity;
        let env = match desc.kind {
            EnvironmentKind::Constant => Environment::Constant(intensity),
            EnvironmentKind::Green => Environment::Green {
                intensity,
                rotation,
            },
            EnvironmentKind::Lobe => Environment::Lobe {
                intensity,
                sharpness: desc.sharpness,
                rotation,
            },
            EnvironmentKind::Probe => {
                let p = Path::new(&desc.probe);
                let path = match base_dir {
                    Some(b) if p.is_relative() => b.join(p),
                    _ => p.to_path_buf(),
                };
                Environment::Probe {
                    intensity,
                    rotation,
                    probe: Arc::new(Probe::load(&path)?),
                }
            }
        };
        Ok(match desc.window {
            ShWindow::None => env,
            window => Environment::Windowed {
                inner: Box::new(env),
                window,
            },
        })
    }

    /// The same environment turned by `r` (applied after its own rotation).
    pub fn rotated(&self, r: DMat3) -> Self {
        let mut e = self.clone();
        match &mut e {
            Environment::Constant(_) => {}
            Environment::Windowed { inner, .. } => **inner = inner.rotated(r),
            Environment::Green { rotation, .. }
            | Environment::Lobe { rotation, .. }
            | Environment::Probe { rotation, .. } => *rotation = r * *rotation,
        }
        e
    }

    /// Radiance arriving from direction `dir` (unit vector).
    pub fn radiance(&self, dir: DVec3) -> f64 {
        match self {
            Environment::Constant(c) => *c,
            Environment::Windowed { inner, .. } => inner.radiance(dir),
            Environment::Green {
                intensity,
                rotation,
            } => intensity * green(rotation.transpose() * dir),
            Environment::Lobe {
                intensity,
                sharpness,
                rotation,
            } => {
                let c = (rotation.transpose() * dir).z;
                if c <= 0.0 {
                    0.0
                } else {
                    intensity * c.powf(*sharpness)
                }
            }
            Environment::Probe {
                intensity,
                rotation,
                probe,
            } => intensity * probe.lookup(rotation.transpose() * dir),
        }
    }

    /// `e_i = ∫ env Y_i dω`. Analytic environments use eq. 7 over `dirs` with weight `4π/N`;
    /// a probe sums its pixels weighted by their exact solid angles (independent of `dirs`).
    pub fn project(&self, basis: &Basis, dirs: &[DVec3]) -> Vec<f64> {
        let k = basis.num_coeffs();
        let mut e = vec![0.0; k];
        let mut y = vec![0.0; k];
        let mut add = |d: DVec3, weight: f64, e: &mut Vec<f64>| {
            if weight == 0.0 {
                return;
            }
            basis.eval(d, &mut y);
            for (ei, yi) in e.iter_mut().zip(&y) {
                *ei += weight * yi;
            }
        };
        match self {
            Environment::Windowed { inner, window } => {
                e = inner.project(basis, dirs);
                window.apply(&mut e, basis.bands());
            }
            Environment::Probe {
                intensity,
                rotation,
                probe,
            } => {
                for j in 0..probe.height {
                    let dw = probe.pixel_solid_angle(j);
                    for i in 0..probe.width {
                        let l = probe.data[j * probe.width + i] as f64;
                        add(
                            *rotation * probe.pixel_direction(i, j),
                            intensity * l * dw,
                            &mut e,
                        );
                    }
                }
            }
            _ => {
                let w = crate::sh::directions::weight(dirs.len());
                for d in dirs {
                    add(*d, w * self.radiance(*d), &mut e);
                }
            }
        }
        e
    }
}

/// Ringing suppression applied to an environment's SH coefficients (Sloan, "Stupid Spherical
/// Harmonics (SH) Tricks", 2008): band `l` of a `b`-band projection is scaled by `w_l`.
/// Truncating a sharp light at `b` bands rings (negative lobes, clamped at 0 by the shell
/// shader); a window trades that ringing for blur. `w_0 = 1`, so a constant environment (the
/// white furnace) is unchanged.
pub use crate::scene::ShWindow;

impl ShWindow {
    /// `w_l` for band `l` of a `bands`-band projection: `None` → 1; `Hanning` →
    /// `(1 + cos(π l / bands)) / 2`.
    pub fn weight(self, l: usize, bands: usize) -> f64 {
        match self {
            ShWindow::None => 1.0,
            ShWindow::Hanning => {
                0.5 * (1.0 + (std::f64::consts::PI * l as f64 / bands.max(1) as f64).cos())
            }
        }
    }

    /// The name a scene and `furprt accuracy --windows` use (`"none"`, `"hanning"`).
    pub fn name(self) -> &'static str {
        match self {
            ShWindow::None => "none",
            ShWindow::Hanning => "hanning",
        }
    }

    /// The window [`ShWindow::name`] names.
    pub fn from_name(name: &str) -> Option<ShWindow> {
        [ShWindow::None, ShWindow::Hanning]
            .into_iter()
            .find(|w| w.name() == name)
    }

    /// Scales the coefficients `e` (index `l(l+1)+m`) band by band.
    pub fn apply(self, e: &mut [f64], bands: usize) {
        for (i, v) in e.iter_mut().enumerate() {
            *v *= self.weight(crate::sh::lm(i).0, bands);
        }
    }
}

/// How much of an environment SH truncation keeps: for `b = 1..=max_bands`, the fraction of
/// `∫ env²` held by the first `b²` coefficients (Parseval), integrated with a Gauss–Legendre ×
/// azimuth product rule of `n × 2n` points (exact for band-limited functions of degree < 2n).
pub fn band_energy(env: &Environment, max_bands: usize, n: usize) -> Vec<f64> {
    let rule = crate::sh::quadrature::sphere_product_rule(n.max(1));
    let basis = Basis::new(max_bands.max(1));
    let k = basis.num_coeffs();
    let (mut e, mut y, mut total) = (vec![0.0; k], vec![0.0; k], 0.0);
    for (d, w) in &rule {
        let l = env.radiance(*d);
        total += w * l * l;
        if l != 0.0 {
            basis.eval(*d, &mut y);
            for (ei, yi) in e.iter_mut().zip(&y) {
                *ei += w * l * yi;
            }
        }
    }
    (1..=max_bands.max(1))
        .map(|b| {
            let kept: f64 = e[..b * b].iter().map(|c| c * c).sum();
            if total > 0.0 {
                (kept / total).min(1.0)
            } else {
                1.0
            }
        })
        .collect()
}

/// Green's test light at unit direction `d` (θ from +z, φ = atan2(y, x)).
pub fn green(d: DVec3) -> f64 {
    let cos_t = d.z.clamp(-1.0, 1.0);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = d.y.atan2(d.x);
    // sin(θ − π) = −sin θ.
    (5.0 * cos_t - 4.0).max(0.0) + (4.0 * sin_t * (phi - 2.5).cos() - 3.0).max(0.0)
}
