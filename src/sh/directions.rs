//! The bake's direction set: a deterministic, near-uniform set of unit vectors with equal
//! weights `4π/N`.
//!
//! # Construction
//! A spherical Fibonacci lattice of `N/4` points is laid out in the azimuth quadrant
//! `φ ∈ [0, π/2)` (equal-area bands in `z`, golden-ratio spacing in `φ`), and then copied
//! by the rotations of 0°, 90°, 180° and 270° about `z`. The rotations are exact in floating
//! point (`(x, y) → (−y, x)` is a swap and a negation), so the set is *exactly* invariant under
//! a quarter turn about the skin normal. That is what removes the paper's "slightly brighter
//! from one side" bias by construction: a 90°-symmetric volume, lit by a light turned by 90°,
//! gives the turned result to rounding (tested in `tests/symmetry.rs`).
//!
//! `z_k = 1 − (2k+1)/M` never equals 0 for even `M`, and never ±1, so no direction is exactly
//! horizontal or exactly vertical unless a caller asks for one explicitly.

use glam::DVec3;

/// The golden ratio φ = (1 + √5)/2.
const GOLDEN: f64 = 1.618_033_988_749_895;

/// `n` directions (`n` must be a positive multiple of 4; scene validation guarantees it).
/// Returns `None` otherwise.
pub fn fibonacci_quad_symmetric(n: usize) -> Option<Vec<DVec3>> {
    if n == 0 || n % 4 != 0 {
        return None;
    }
    let m = n / 4;
    let mut base = Vec::with_capacity(m);
    for k in 0..m {
        let z = 1.0 - (2.0 * k as f64 + 1.0) / m as f64;
        let frac = (k as f64 / GOLDEN).fract();
        let phi = frac * std::f64::consts::FRAC_PI_2;
        let s = (1.0 - z * z).max(0.0).sqrt();
        base.push(DVec3::new(s * phi.cos(), s * phi.sin(), z));
    }
    let mut out = Vec::with_capacity(n);
    for quarter in 0..4 {
        for d in &base {
            out.push(rotate_quarter(*d, quarter));
        }
    }
    Some(out)
}

/// Exact rotation by `quarter`·90° about +z (counter-clockwise seen from +z).
#[inline]
pub fn rotate_quarter(d: DVec3, quarter: u32) -> DVec3 {
    match quarter % 4 {
        0 => d,
        1 => DVec3::new(-d.y, d.x, d.z),
        2 => DVec3::new(-d.x, -d.y, d.z),
        _ => DVec3::new(d.y, -d.x, d.z),
    }
}

/// The equal quadrature weight of each of `n` directions.
#[inline]
pub fn weight(n: usize) -> f64 {
    4.0 * std::f64::consts::PI / n as f64
}
