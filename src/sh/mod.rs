//! Real spherical harmonics (paper eq. 5–7), defined once for the Rust side.
//!
//! # Convention
//! * Index `i = l(l+1) + m`, `0 ≤ l < bands`, `−l ≤ m ≤ l`; `bands` bands give `bands²` functions.
//! * Orthonormal over the unit sphere: `∫ Y_i Y_j dω = δ_ij`.
//! * Eq. 6 of the paper, with the associated Legendre functions `P_l^m` carrying the
//!   **Condon–Shortley phase** `(−1)^m`, exactly as in Green 2003 (the paper's reference):
//!   `Y_1^{-1} = −√(3/4π)·y`, `Y_1^0 = √(3/4π)·z`, `Y_1^1 = −√(3/4π)·x`.
//! * Directions are unit vectors `(x, y, z)`, `z = cos θ` along the skin normal, `φ = atan2(y, x)`.
//!
//! # Evaluation
//! No factorial appears anywhere: `K_l^m·P_l^m` is built by the normalised three-term
//! recurrence, which never leaves the range of f64 (the factorial form overflows f32 at
//! `l + m ≥ 35` and loses every digit in f64 well before `l = 64`). Writing
//! `sin^m θ·cos mφ = Re (x + iy)^m` and `sin^m θ·sin mφ = Im (x + iy)^m` keeps everything
//! polynomial in `x, y, z`, so the poles and the axes need no special cases.
//!
//! With `P̃_l^m = K_l^m P_l^m / sin^m θ` (the normalised Legendre function with its
//! `sin^m θ` factor removed):
//! * `P̃_0^0 = 1/√(4π)`
//! * `P̃_m^m = −√((2m+1)/(2m)) · P̃_{m−1}^{m−1}`  (the minus sign is the Condon–Shortley phase)
//! * `P̃_{m+1}^m = √(2m+3) · z · P̃_m^m`
//! * `P̃_l^m = a_lm (z P̃_{l−1}^m − b_lm P̃_{l−2}^m)`, with
//!   `a_lm = √((4l²−1)/(l²−m²))`, `b_lm = √(((l−1)²−m²)/(4(l−1)²−1))`
//!
//! and `Y_l^m = √2·P̃_l^m·Re(x+iy)^m` (m > 0), `√2·P̃_l^|m|·Im(x+iy)^|m|` (m < 0), `P̃_l^0` (m = 0).
//!
//! The GLSL twin of this module (arriving with the GPU bake) is tested against it.

pub mod directions;
pub mod dominant;
pub mod quadrature;
pub mod rotation;

use glam::DVec3;

/// The largest band count the basis is specified and tested for (l = 0..=64).
pub const MAX_BANDS: usize = 65;

/// Number of functions in `bands` bands.
#[inline]
pub const fn num_coeffs(bands: usize) -> usize {
    bands * bands
}

/// The index `i = l(l+1) + m`.
///
/// ```
/// assert_eq!(furprt::sh::index(0, 0), 0);
/// assert_eq!(furprt::sh::index(1, -1), 1);
/// assert_eq!(furprt::sh::index(4, 4), 24);
/// ```
#[inline]
pub const fn index(l: usize, m: i64) -> usize {
    ((l * (l + 1)) as i64 + m) as usize
}

/// Inverse of [`index`]: `(l, m)` for a flat index.
pub fn lm(i: usize) -> (usize, i64) {
    let mut l = 0usize;
    while (l + 1) * (l + 1) <= i {
        l += 1;
    }
    (l, i as i64 - (l * (l + 1)) as i64)
}

/// Precomputed recurrence coefficients for a fixed number of bands.
///
/// Build once, then evaluate as many directions as needed with [`Basis::eval`].
#[derive(Clone, Debug)]
pub struct Basis {
    bands: usize,
    /// `a_lm` indexed like `index(l, m)` for m ≥ 0.
    a: Vec<f64>,
    /// `b_lm` likewise.
    b: Vec<f64>,
    /// `P̃_m^m` for m = 0..bands.
    pmm: Vec<f64>,
}

impl Basis {
    /// A basis of `bands` bands (`bands²` functions). `bands` is clamped to `1..=MAX_BANDS`
    /// by the callers' validation; this constructor accepts any positive count.
    pub fn new(bands: usize) -> Self {
        let bands = bands.max(1);
        let n = num_coeffs(bands);
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        for l in 2..bands {
            for m in 0..(l - 1) {
                let (lf, mf) = (l as f64, m as f64);
                a[index(l, m as i64)] = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
                let l1 = lf - 1.0;
                b[index(l, m as i64)] = ((l1 * l1 - mf * mf) / (4.0 * l1 * l1 - 1.0)).sqrt();
            }
        }
        let mut pmm = vec![0.0; bands];
        pmm[0] = 0.5 / std::f64::consts::PI.sqrt();
        for m in 1..bands {
            let mf = m as f64;
            pmm[m] = -((2.0 * mf + 1.0) / (2.0 * mf)).sqrt() * pmm[m - 1];
        }
        Basis { bands, a, b, pmm }
    }

    pub fn bands(&self) -> usize {
        self.bands
    }

    pub fn num_coeffs(&self) -> usize {
        num_coeffs(self.bands)
    }

    /// Writes `Y_i(dir)` for every `i < bands²` into `out`.
    ///
    /// `dir` must be a unit vector (callers normalise); `out.len()` must be at least
    /// `bands²` (extra entries are left untouched).
    pub fn eval(&self, dir: DVec3, out: &mut [f64]) {
        let n = self.bands;
        let (x, y, z) = (dir.x, dir.y, dir.z);
        let sqrt2 = std::f64::consts::SQRT_2;
        // (c, s) = Re, Im of (x + iy)^m, advanced by one complex multiply per m.
        let (mut c, mut s) = (1.0f64, 0.0f64);
        for m in 0..n {
            if m > 0 {
                let (c1, s1) = (c * x - s * y, c * y + s * x);
                c = c1;
                s = s1;
            }
            // Walk l = m, m+1, … with the three-term recurrence in l.
            let mut p_lm2 = 0.0; // P̃_{l-2}^m
            let mut p_lm1 = self.pmm[m]; // P̃_{l-1}^m, starts as P̃_m^m
            for l in m..n {
                let p = if l == m {
                    p_lm1
                } else if l == m + 1 {
                    (2.0 * m as f64 + 3.0).sqrt() * z * self.pmm[m]
                } else {
                    let k = index(l, m as i64);
                    self.a[k] * (z * p_lm1 - self.b[k] * p_lm2)
                };
                if l > m {
                    p_lm2 = p_lm1;
                    p_lm1 = p;
                }
                if m == 0 {
                    out[index(l, 0)] = p;
                } else {
                    out[index(l, m as i64)] = sqrt2 * p * c;
                    out[index(l, -(m as i64))] = sqrt2 * p * s;
                }
            }
        }
    }

    /// Convenience: `Y_i(dir)` for all `i` as a new vector.
    pub fn eval_vec(&self, dir: DVec3) -> Vec<f64> {
        let mut out = vec![0.0; self.num_coeffs()];
        self.eval(dir, &mut out);
        out
    }
}

/// `Σ_i e_i t_i`: reconstructs `∫ env·T dω` from environment coefficients `e` and transfer `t`.
#[inline]
pub fn dot(e: &[f64], t: &[f64]) -> f64 {
    e.iter().zip(t).map(|(a, b)| a * b).sum()
}
