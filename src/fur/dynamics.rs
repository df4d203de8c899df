//! Fur that moves: the f64 reference of the per-vertex spring that swings the fur's tip
//! (docs/dynamics.md). The GPU pass is checked against it.
//!
//! # The model
//! Each vertex carries the offset `x` of its fur's tip from the straight extrusion (world units)
//! and its velocity `v`. They obey a damped spring
//! `x'' = −k x − c x' + f`, with stiffness `k` (1/s²) and damping `c` (1/s).
//! - The force per unit mass is `f = g − a + w`: gravity `g`, minus the surface point's own
//!   acceleration `a` (inertia: a surface accelerating along +x trails its fur toward −x), plus
//!   the wind `w` ([`Wind::at`]: a mean and three seeded travelling waves of turbulence).
//! - Shell `s` at height `h_s` of `H` is displaced by `x · (h_s / H)^p` ([`bend`]), so roots
//!   stay put and tips swing.
//!
//! Closed forms, for the tests and the docs:
//! - the static deflection under a constant `f` is `f / k` ([`Spring::static_deflection`]);
//! - a released deflection oscillates at `ω_d = √(k − c²/4)` ([`Spring::damped_frequency`]);
//! - it decays at the rate `c / 2` ([`Spring::decay_rate`]).
//!
//! # The integrator
//! The trapezoidal rule (implicit midpoint for this linear system), with the force held over
//! the frame. It runs in `n` equal substeps of `h = dt / n`, `n = ⌈dt √k / 0.2⌉`, capped at
//! [`MAX_SUBSTEPS`]. One substep solves the 2 × 2 implicit system in closed form:
//! `v' (1 + h c/2 + h² k/4) = v (1 − h c/2 − h² k/4) − h k x + h f`, then
//! `x' = x + h (v + v') / 2`.
//!
//! Stability. The rule is A-stable: for any `h`, `k ≥ 0` and `c ≥ 0` the energy
//! `E = v²/2 + k x²/2` of the unforced spring never grows. Its change over a substep is
//! `−c h ((v + v')/2)² ≤ 0`, and 0 exactly without damping. So any frame time is stable, and
//! the substeps only buy accuracy: with `√k h ≤ 0.2` the frequency is within 0.4 % of `ω_d`
//! and the decay rate within 1 % of `c / 2` (the tests measure both from one substep's map).
//!
//! Invariant: a vertex at rest with no force stays exactly at rest, bit for bit.

use glam::DVec3;

use crate::error::{Error, Result};

/// The waves a [`Wind`]'s turbulence sums.
pub const WIND_WAVES: usize = 3;

/// The wind: a mean force plus seeded turbulence, three travelling waves
/// `|mean| · τ / 3 · d_i sin(k_i · p − ω_i t + φ_i)` with random unit directions `d_i` and
/// `k̂_i`, `|k_i| = 2π / wavelength`, `ω_i = 2π / period · [0.5, 1.5)` and phases `φ_i`, all
/// from `seed`. No mean, no turbulence; `τ` bounds the gust to `τ |mean|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wind {
    /// Per unit mass, world units / s².
    pub mean: DVec3,
    /// `τ`, `0 ..= 4`.
    pub turbulence: f64,
    /// The gusts' length across the world (world units) and their period (s).
    pub wavelength: f64,
    pub period: f64,
    pub seed: u64,
}

/// One wave of a [`Wind`]'s turbulence: `amplitude sin(k · p − ω t + φ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindWave {
    pub k: DVec3,
    pub omega: f64,
    /// The wave's direction times its amplitude (world units / s²).
    pub amplitude: DVec3,
    pub phase: f64,
}

impl Wind {
    /// No wind.
    pub const CALM: Wind = Wind {
        mean: DVec3::ZERO,
        turbulence: 0.0,
        wavelength: 1.0,
        period: 1.0,
        seed: 0,
    };

    /// Refuses a wind out of range, naming the field.
    pub fn check(&self) -> Result<()> {
        let bad = |field: &'static str, v: f64, allowed: &str| Error::Argument {
            field,
            value: v.to_string(),
            allowed: allowed.into(),
        };
        if !self.mean.is_finite() || self.mean.length() > 1e6 {
            let v = self.mean.length();
            return Err(bad("mesh.dynamics.wind", v, "finite, |wind| ≤ 1e6"));
        }
        if !(0.0..=4.0).contains(&self.turbulence) {
            let v = self.turbulence;
            return Err(bad("mesh.dynamics.turbulence", v, "0 ..= 4"));
        }
        for (field, v) in [
            ("mesh.dynamics.gust_length", self.wavelength),
            ("mesh.dynamics.gust_period", self.period),
        ] {
            if !(v.is_finite() && v > 1e-6 && v <= 1e6) {
                return Err(bad(field, v, "> 1e-6 and ≤ 1e6"));
            }
        }
        Ok(())
    }

    /// The turbulence's waves, the same for the same wind (the GPU pass is given these).
    pub fn waves(&self) -> [WindWave; WIND_WAVES] {
        let mut rng = crate::rng::Rng::new(self.seed, 0x77_1d);
        let amp = self.mean.length() * self.turbulence / WIND_WAVES as f64;
        let tau = std::f64::consts::TAU;
        let unit = |rng: &mut crate::rng::Rng| {
            // Uniform on the sphere (Archimedes).
            let z = rng.range(-1.0, 1.0);
            let a = rng.unit() * tau;
            let r = (1.0 - z * z).max(0.0).sqrt();
            DVec3::new(r * a.cos(), r * a.sin(), z)
        };
        std::array::from_fn(|_| {
            let k = unit(&mut rng) * (tau / self.wavelength);
            let d = unit(&mut rng);
            let omega = tau / self.period * rng.range(0.5, 1.5);
            let phase = rng.unit() * tau;
            WindWave {
                k,
                omega,
                amplitude: d * amp,
                phase,
            }
        })
    }

    /// The wind at world point `p` at time `t` (s).
    pub fn at(&self, p: DVec3, t: f64) -> DVec3 {
        self.waves().iter().fold(self.mean, |w, wave| {
            w + wave.amplitude * (wave.k.dot(p) - wave.omega * t + wave.phase).sin()
        })
    }
}

/// The tip's offset as the shells use it: its part along the extrusion normal `n` (unit)
/// removed, so fur bends over the skin and never into it, and its length capped at `bound`.
pub fn bend_offset(offset: DVec3, n: DVec3, bound: f64) -> DVec3 {
    let t = offset - n * offset.dot(n);
    let l = t.length();
    if l > bound {
        t * (bound / l)
    } else {
        t
    }
}

/// The most substeps one frame takes; past it the substeps grow longer, still stable.
pub const MAX_SUBSTEPS: u32 = 64;

/// The largest phase `√k h` a substep advances before the frame is split further.
pub const MAX_PHASE: f64 = 0.2;

/// One vertex's tip: its offset from the straight fur and its velocity (world units, per s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TipState {
    pub offset: DVec3,
    pub velocity: DVec3,
}

/// The damped spring of every vertex's tip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// `k`, 1/s².
    pub stiffness: f64,
    /// `c`, 1/s.
    pub damping: f64,
}

impl Spring {
    /// A spring of stiffness `k > 0` and damping `c ≥ 0` (both finite).
    pub fn new(stiffness: f64, damping: f64) -> Result<Spring> {
        if !(stiffness.is_finite() && stiffness > 0.0 && stiffness <= 1e8) {
            return Err(Error::Argument {
                field: "mesh.dynamics.stiffness",
                value: stiffness.to_string(),
                allowed: "> 0 and ≤ 1e8 (1/s²)".into(),
            });
        }
        if !(damping.is_finite() && (0.0..=1e6).contains(&damping)) {
            return Err(Error::Argument {
                field: "mesh.dynamics.damping",
                value: damping.to_string(),
                allowed: "0 ..= 1e6 (1/s)".into(),
            });
        }
        Ok(Spring { stiffness, damping })
    }

    /// The substeps a frame of `dt` seconds takes.
    pub fn substeps(&self, dt: f64) -> u32 {
        let n = (dt.max(0.0) * self.stiffness.sqrt() / MAX_PHASE).ceil();
        (n as u32).clamp(1, MAX_SUBSTEPS)
    }

    /// Advances `tip` by a frame of `dt` seconds under the force `force` (per unit mass, held
    /// over the frame). A `dt` of 0 or less leaves it as it is.
    pub fn step(&self, tip: &mut TipState, force: DVec3, dt: f64) {
        if dt.is_nan() || dt <= 0.0 {
            return;
        }
        let n = self.substeps(dt);
        let h = dt / n as f64;
        let (k, c) = (self.stiffness, self.damping);
        let a = 0.5 * h * c + 0.25 * h * h * k;
        let (keep, gain) = ((1.0 - a) / (1.0 + a), 1.0 / (1.0 + a));
        for _ in 0..n {
            let v = keep * tip.velocity + gain * h * (force - k * tip.offset);
            tip.offset += 0.5 * h * (tip.velocity + v);
            tip.velocity = v;
        }
    }

    /// The offset at which a constant `force` holds the tip still: `f / k`.
    pub fn static_deflection(&self, force: DVec3) -> DVec3 {
        force / self.stiffness
    }

    /// `ω_d = √(k − c²/4)`, rad/s; `None` when critically damped or over.
    pub fn damped_frequency(&self) -> Option<f64> {
        let w2 = self.stiffness - 0.25 * self.damping * self.damping;
        (w2 > 0.0).then(|| w2.sqrt())
    }

    /// The envelope's decay rate `c / 2`, 1/s (underdamped).
    pub fn decay_rate(&self) -> f64 {
        0.5 * self.damping
    }

    /// `v²/2 + k x²/2` per unit mass.
    pub fn energy(&self, tip: &TipState) -> f64 {
        0.5 * tip.velocity.length_squared() + 0.5 * self.stiffness * tip.offset.length_squared()
    }
}

/// Shell displacement for a tip offset `offset`, at height fraction `height` (`h_s / H`) and
/// bend exponent `p`: `offset · height^p`.
pub fn bend(offset: DVec3, height: f64, exponent: f64) -> DVec3 {
    offset * height.clamp(0.0, 1.0).powf(exponent)
}

/// A surface point's acceleration from its last three positions `p0, p1, p2`, `dt01` and
/// `dt12` seconds apart: the second divided difference, exact for motion quadratic in time.
pub fn surface_acceleration(p: [DVec3; 3], dt01: f64, dt12: f64) -> DVec3 {
    if !(dt01 > 0.0 && dt12 > 0.0) {
        return DVec3::ZERO;
    }
    let v01 = (p[1] - p[0]) / dt01;
    let v12 = (p[2] - p[1]) / dt12;
    2.0 * (v12 - v01) / (dt01 + dt12)
}

/// Whether a surface point moved further than `bound` world units in one frame: a teleport,
/// after which its tip restarts at rest in its static deflection (as on its first frame).
pub fn teleported(before: DVec3, after: DVec3, bound: f64) -> bool {
    let moved = (after - before).length();
    moved.is_nan() || moved > bound
}

#[cfg(test)]
mod tests {
    use super::*;

    const DTS: [f64; 3] = [0.001, 0.016, 0.1];

    fn spring() -> Spring {
        Spring::new(400.0, 2.0).unwrap()
    }

    /// The linear map one unforced frame applies to `(x, v)` along one axis.
    fn transition(s: &Spring, dt: f64) -> [[f64; 2]; 2] {
        let col = |x: f64, v: f64| {
            let mut t = TipState {
                offset: DVec3::new(x, 0.0, 0.0),
                velocity: DVec3::new(v, 0.0, 0.0),
            };
            s.step(&mut t, DVec3::ZERO, dt);
            [t.offset.x, t.velocity.x]
        };
        let (a, b) = (col(1.0, 0.0), col(0.0, 1.0));
        [[a[0], b[0]], [a[1], b[1]]]
    }

    #[test]
    fn a_still_surface_under_gravity_settles_to_the_static_deflection() {
        let s = spring();
        let g = DVec3::new(0.0, 0.0, -9.81);
        let want = s.static_deflection(g);
        assert!((want.z + 9.81 / 400.0).abs() < 1e-15);
        for dt in DTS {
            let mut tip = TipState::default();
            // 30 s: the envelope falls by e^-30.
            for _ in 0..(30.0 / dt) as usize {
                s.step(&mut tip, g, dt);
            }
            let err = (tip.offset - want).length();
            eprintln!("dt {dt}: settled within {err:.1e} of g / k");
            assert!(err < 1e-4 * want.length(), "dt {dt}: {err}");
            // The bend law: shell at half height, exponent 2, a quarter of the tip's.
            let half = bend(tip.offset, 0.5, 2.0);
            assert!((half - 0.25 * want).length() < 1e-4 * want.length());
        }
    }

    #[test]
    fn a_released_deflection_oscillates_and_decays_at_the_closed_forms() {
        for s in [spring(), Spring::new(2500.0, 10.0).unwrap()] {
            let (wd, rate) = (s.damped_frequency().unwrap(), s.decay_rate());
            for dt in DTS {
                // A frame is n equal substeps h; one substep's map (a frame of h takes one)
                // has eigenvalues r e^{±iθ}: the frequency θ / h, the decay −ln r / h. Per
                // substep θ ≤ 0.2 < π, so nothing aliases (ω_d dt reaches 5 at 100 ms).
                let h = dt / s.substeps(dt) as f64;
                assert_eq!(s.substeps(h), 1);
                let [[a, b], [c, d]] = transition(&s, h);
                let (tr, det) = (a + d, a * d - b * c);
                let disc = det - 0.25 * tr * tr;
                assert!(disc > 0.0, "dt {dt}: complex eigenvalues");
                let (re, im) = (0.5 * tr, disc.sqrt());
                let theta = im.atan2(re);
                let (freq, decay) = (theta / h, -0.5 * det.ln() / h);
                let (ef, ed) = ((freq - wd).abs() / wd, (decay - rate).abs() / rate);
                eprintln!(
                    "k {}, dt {dt}: {} substeps, frequency {freq:.4} against {wd:.4} ({:.2} %), decay {decay:.5} against {rate} ({:.2} %)",
                    s.stiffness,
                    s.substeps(dt),
                    100.0 * ef,
                    100.0 * ed
                );
                assert!(ef < 0.02 && ed < 0.02, "dt {dt}");
            }
        }
    }

    #[test]
    fn energy_never_grows_without_forcing() {
        let mut seed = 0x5eedu64;
        let mut next = || crate::rng::splitmix64(&mut seed) as f64 / u64::MAX as f64 - 0.5;
        for (k, c) in [(400.0, 2.0), (400.0, 0.0), (1e6, 0.5), (1.0, 1e3)] {
            let s = Spring::new(k, c).unwrap();
            for dt in DTS {
                let mut tip = TipState {
                    offset: DVec3::new(next(), next(), next()),
                    velocity: DVec3::new(next(), next(), next()) * 10.0,
                };
                let mut e = s.energy(&tip);
                for i in 0..10_000 {
                    // Stop where the tip is at rest to f64's range (rounding there is
                    // relative to subnormals).
                    if e < 1e-250 {
                        break;
                    }
                    s.step(&mut tip, DVec3::ZERO, dt);
                    let now = s.energy(&tip);
                    // Undamped, the rule keeps E exactly but for rounding.
                    let slack = if c == 0.0 { 1e-12 * e } else { 0.0 };
                    assert!(
                        now <= e + slack,
                        "k {k}, c {c}, dt {dt}, step {i}: {now} > {e}"
                    );
                    e = now;
                }
            }
        }
    }

    #[test]
    fn a_surface_accelerating_along_x_trails_its_fur_toward_minus_x() {
        let s = spring();
        let accel = DVec3::new(3.0, 0.0, 0.0);
        // Positions of a point under that acceleration: the second difference recovers it.
        let p = |t: f64| DVec3::new(1.0, 2.0, 0.0) + DVec3::X * (0.5 * t + 1.5 * t * t);
        let a = surface_acceleration([p(0.0), p(0.016), p(0.05)], 0.016, 0.034);
        assert!((a - accel).length() < 1e-9, "{a}");
        let mut tip = TipState::default();
        for _ in 0..3000 {
            s.step(&mut tip, -a, 0.016);
        }
        assert!(tip.offset.x < 0.0);
        assert!((tip.offset.x + 3.0 / 400.0).abs() < 1e-4 * 3.0 / 400.0);
    }

    #[test]
    fn no_force_and_no_motion_stay_exactly_at_rest() {
        let s = spring();
        let mut tip = TipState::default();
        for dt in [0.001, 0.016, 0.1, 0.0, -1.0] {
            s.step(&mut tip, DVec3::ZERO, dt);
        }
        assert_eq!(tip, TipState::default());
        assert!(!teleported(DVec3::ZERO, DVec3::X, 1.0));
        assert!(teleported(DVec3::ZERO, DVec3::X * 1.5, 1.0));
        assert!(teleported(DVec3::ZERO, DVec3::splat(f64::NAN), 1.0));
    }

    #[test]
    fn bad_springs_are_refused_naming_the_field() {
        for (k, c, field) in [
            (0.0, 1.0, "stiffness"),
            (f64::NAN, 1.0, "stiffness"),
            (1.0, -1.0, "damping"),
            (1.0, f64::INFINITY, "damping"),
        ] {
            let e = Spring::new(k, c).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
