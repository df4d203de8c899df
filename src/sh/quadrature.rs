//! Product Gauss–Legendre × uniform-azimuth quadrature on the sphere.
//!
//! With `n` Gauss–Legendre nodes in `z = cos θ` and `2n` equally spaced azimuths, the rule
//! integrates every spherical polynomial of degree `≤ 2n − 1` exactly (up to rounding). It is
//! independent of the bake's direction set and of the SH recurrence, which is why tests use
//! it to check orthonormality and why ground-truth integrals may use it.

use glam::DVec3;

/// Gauss–Legendre nodes and weights on `[−1, 1]`, by Newton iteration on `P_n`
/// (Bonnet's recurrence), accurate to about 1e-15 for `n ≤ 1000`.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess for the i-th root (descending).
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, z);
            dp = d;
            let dz = p / d;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(n, z);
        dp = if d.is_finite() { d } else { dp };
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        x[i] = z;
        x[n - 1 - i] = -z;
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// `(P_n(x), P_n'(x))` by Bonnet's recurrence `(k+1)P_{k+1} = (2k+1)xP_k − kP_{k−1}`.
pub fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let p = legendre(n, x);
    let pm1 = if n == 0 { 0.0 } else { legendre(n - 1, x) };
    let d = n as f64 * (x * p - pm1) / (x * x - 1.0);
    (p, d)
}

/// The Legendre polynomial `P_n(x)` by Bonnet's recurrence.
pub fn legendre(n: usize, x: f64) -> f64 {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return 1.0;
    }
    for k in 1..n {
        let k = k as f64;
        let p2 = ((2.0 * k + 1.0) * x * p1 - k * p0) / (k + 1.0);
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// A product rule of `n × 2n` points: `(direction, weight)`, weights summing to 4π.
pub fn sphere_product_rule(n: usize) -> Vec<(DVec3, f64)> {
    let (zs, ws) = gauss_legendre(n);
    let naz = 2 * n;
    let dphi = 2.0 * std::f64::consts::PI / naz as f64;
    let mut out = Vec::with_capacity(n * naz);
    for (z, w) in zs.iter().zip(&ws) {
        let s = (1.0 - z * z).max(0.0).sqrt();
        for j in 0..naz {
            let phi = (j as f64 + 0.5) * dphi;
            out.push((DVec3::new(s * phi.cos(), s * phi.sin(), *z), w * dphi));
        }
    }
    out
}
