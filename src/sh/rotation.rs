//! Rotation of SH coefficient vectors: the Rust reference (the mesh path's per-vertex light
//! frames rotate the environment with it; a GLSL twin will be held to it).
//!
//! # Method
//! Ivanic and Ruedenberg's recurrence (J. Phys. Chem. 1996, 100, 6342; corrections 1998, 102,
//! 9099), as in Green's "Spherical Harmonic Lighting: The Gritty Details" and Google's
//! `spherical-harmonics` library. A rotation acts on each band `l` alone, as a
//! `(2l+1)×(2l+1)` orthogonal matrix `M^l`. Band 0 is `[1]`. Band 1 is the rotation matrix
//! itself, with its rows and columns reordered to the basis' `(y, z, x)` order of
//! `m = −1, 0, 1`. Band `l` follows from band 1 and band `l − 1`:
//!
//! `M^l_{mn} = u_{mn}·U_{mn} + v_{mn}·V_{mn} + w_{mn}·W_{mn}`,
//!
//! with the scalars `u, v, w` of the paper's Table 1 and `U, V, W` built from products
//! `P(i, a, b)` of band-1 and band-`(l − 1)` entries (Table 2). Nothing is evaluated on the
//! sphere, no Euler angles are taken, and the cost is `O(l³)` per band.
//!
//! # Convention
//! The recurrence is stated for real harmonics without the Condon–Shortley phase. furprt's
//! basis carries it (`Y_l^m` is `(−1)^m` times the phase-free one, `crate::sh`), so each
//! band's matrix is conjugated by `diag((−1)^m)`: `M_furprt = D·M·D`.
//!
//! [`Rotation::apply`] turns the coefficients `c` of a function `f` into those of `f∘Rᵀ`, the
//! function rotated by `R`: `Σ c'_i Y_i(ω) = Σ c_i Y_i(Rᵀ ω)`. A light that shone from `d`
//! shines from `R d` after the rotation.
//!
//! # Reflections
//! A mirrored surface frame (handedness −1) is orthogonal with determinant −1: `R = −Q` with
//! `Q` a rotation. Since `Y_l(−ω) = (−1)^l Y_l(ω)`, its matrices are `Q`'s with odd bands
//! negated.
//!
//! The GLSL twin is `shaders/include/sh_rotate.glsl` (same recurrence, same order of
//! operations in f32), held to this file by `tests/mesh_render.rs`.

use glam::DMat3;

/// The per-band matrices of one rotation, for `bands` bands.
#[derive(Clone, Debug, PartialEq)]
pub struct Rotation {
    /// `bands[l]` is `M^l`, row-major, `(2l+1)²` entries, in furprt's basis.
    bands: Vec<Vec<f64>>,
}

/// Entry `(m, n)` of a band-`l` matrix stored row-major (`m, n ∈ −l..=l`).
fn at(mat: &[f64], l: i64, m: i64, n: i64) -> f64 {
    let size = 2 * l + 1;
    mat[((m + l) * size + (n + l)) as usize]
}

impl Rotation {
    /// The orthogonal map `r` (a rotation, or with determinant −1 a reflection; see the module
    /// note) for `bands` bands.
    pub fn new(r: DMat3, bands: usize) -> Rotation {
        let improper = r.determinant() < 0.0;
        let r = if improper { -r } else { r };
        // Band 1 in the phase-free basis ordered (y, z, x): r1[i][j] = R[axis(i)][axis(j)].
        let axis = [1usize, 2, 0];
        let entry = |row: usize, col: usize| r.col(col)[row];
        let mut r1 = vec![0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                r1[i * 3 + j] = entry(axis[i], axis[j]);
            }
        }
        let mut phase_free: Vec<Vec<f64>> = vec![vec![1.0]];
        if bands > 1 {
            phase_free.push(r1.clone());
        }
        for l in 2..bands as i64 {
            let prev = &phase_free[l as usize - 1];
            let size = (2 * l + 1) as usize;
            let mut m_l = vec![0.0; size * size];
            for m in -l..=l {
                for n in -l..=l {
                    m_l[((m + l) as usize) * size + (n + l) as usize] =
                        recurrence(&r1, prev, l, m, n);
                }
            }
            phase_free.push(m_l);
        }
        // Conjugate by diag((−1)^m) into furprt's Condon–Shortley basis.
        let bands = phase_free
            .into_iter()
            .enumerate()
            .map(|(l, mut mat)| {
                let l = l as i64;
                let size = 2 * l + 1;
                for m in -l..=l {
                    for n in -l..=l {
                        let flip = (m + n).rem_euclid(2) == 1;
                        if flip != (improper && l % 2 == 1) {
                            let i = ((m + l) * size + (n + l)) as usize;
                            mat[i] = -mat[i];
                        }
                    }
                }
                mat
            })
            .collect();
        Rotation { bands }
    }

    /// Bands this rotation covers.
    pub fn bands(&self) -> usize {
        self.bands.len()
    }

    /// Band `l`'s matrix, row-major, `(2l+1)²` entries.
    pub fn band(&self, l: usize) -> &[f64] {
        &self.bands[l]
    }

    /// The coefficients of `f` rotated. `coeffs` holds whole bands (`b²` values); bands past
    /// this rotation's are returned as 0.
    pub fn apply(&self, coeffs: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; coeffs.len()];
        for (l, mat) in self.bands.iter().enumerate() {
            let (start, size) = (l * l, 2 * l + 1);
            if start + size > coeffs.len() {
                break;
            }
            for (row, o) in out[start..start + size].iter_mut().enumerate() {
                *o = (0..size)
                    .map(|col| mat[row * size + col] * coeffs[start + col])
                    .sum();
            }
        }
        out
    }
}

/// `M^l_{mn}` from band 1 (`r1`) and band `l − 1` (`prev`), phase-free basis.
fn recurrence(r1: &[f64], prev: &[f64], l: i64, m: i64, n: i64) -> f64 {
    let d = i64::from(m == 0) as f64;
    let denom = if n.abs() == l {
        (2 * l * (2 * l - 1)) as f64
    } else {
        ((l + n) * (l - n)) as f64
    };
    let am = m.abs();
    let u = (((l + m) * (l - m)) as f64 / denom).sqrt();
    let v = 0.5 * ((1.0 + d) * ((l + am - 1) * (l + am)) as f64 / denom).sqrt() * (1.0 - 2.0 * d);
    let w = -0.5 * (((l - am - 1) * (l - am)) as f64 / denom).sqrt() * (1.0 - d);
    let mut sum = 0.0;
    if u != 0.0 {
        sum += u * p(r1, prev, 0, l, m, n);
    }
    if v != 0.0 {
        sum += v * big_v(r1, prev, l, m, n);
    }
    if w != 0.0 {
        sum += w * big_w(r1, prev, l, m, n);
    }
    sum
}

/// Band 1's entry `(i, j)`, `i, j ∈ −1..=1`.
fn r(r1: &[f64], i: i64, j: i64) -> f64 {
    r1[((i + 1) * 3 + (j + 1)) as usize]
}

/// The paper's `P(i, l, a, b)`.
fn p(r1: &[f64], prev: &[f64], i: i64, l: i64, a: i64, b: i64) -> f64 {
    let lp = l - 1;
    if b == l {
        r(r1, i, 1) * at(prev, lp, a, l - 1) - r(r1, i, -1) * at(prev, lp, a, -l + 1)
    } else if b == -l {
        r(r1, i, 1) * at(prev, lp, a, -l + 1) + r(r1, i, -1) * at(prev, lp, a, l - 1)
    } else {
        r(r1, i, 0) * at(prev, lp, a, b)
    }
}

fn big_v(r1: &[f64], prev: &[f64], l: i64, m: i64, n: i64) -> f64 {
    if m == 0 {
        p(r1, prev, 1, l, 1, n) + p(r1, prev, -1, l, -1, n)
    } else if m > 0 {
        let d = f64::from(u8::from(m == 1));
        p(r1, prev, 1, l, m - 1, n) * (1.0 + d).sqrt() - p(r1, prev, -1, l, -m + 1, n) * (1.0 - d)
    } else {
        let d = f64::from(u8::from(m == -1));
        p(r1, prev, 1, l, m + 1, n) * (1.0 - d) + p(r1, prev, -1, l, -m - 1, n) * (1.0 + d).sqrt()
    }
}

fn big_w(r1: &[f64], prev: &[f64], l: i64, m: i64, n: i64) -> f64 {
    if m > 0 {
        p(r1, prev, 1, l, m + 1, n) + p(r1, prev, -1, l, -m - 1, n)
    } else {
        // m < 0 (w is 0 at m = 0, so this is never called there).
        p(r1, prev, 1, l, m - 1, n) - p(r1, prev, -1, l, -m + 1, n)
    }
}
