//! SH basis against independent answers: quadrature orthonormality, closed forms, and the
//! addition theorem (Legendre polynomials by Bonnet's recurrence, not the SH recurrence).

use furprt::rng::Rng;
use furprt::sh::{self, quadrature, Basis};
use glam::DVec3;
use std::f64::consts::PI;

fn random_dir(rng: &mut Rng) -> DVec3 {
    let z = rng.range(-1.0, 1.0);
    let phi = rng.range(0.0, 2.0 * PI);
    let s = (1.0 - z * z).sqrt();
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

#[test]
fn index_round_trips() {
    for l in 0..65usize {
        for m in -(l as i64)..=(l as i64) {
            assert_eq!(sh::lm(sh::index(l, m)), (l, m));
        }
    }
    assert_eq!(sh::index(4, 4), 24);
    assert_eq!(sh::num_coeffs(5), 25);
}

/// Gauss–Legendre × uniform azimuth with 65 × 130 nodes is exact for degree ≤ 129, so the
/// Gram matrix of degree-64 functions must be the identity to rounding. All diagonal entries,
/// all pairs of equal m (where only the Legendre part keeps them apart), all pairs up to l = 16
/// and 200k random pairs are checked.
#[test]
fn orthonormal_to_1e12_up_to_l64() {
    let bands = 65;
    let k = sh::num_coeffs(bands);
    let rule = quadrature::sphere_product_rule(65);
    let basis = Basis::new(bands);
    let p = rule.len();
    // Column-major: values of function i at every node, contiguous; weights folded in as √w.
    let mut cols = vec![0.0f64; k * p];
    let mut y = vec![0.0; k];
    for (j, (d, w)) in rule.iter().enumerate() {
        basis.eval(*d, &mut y);
        let sw = w.sqrt();
        for i in 0..k {
            cols[i * p + j] = y[i] * sw;
        }
    }
    let gram = |a: usize, b: usize| -> f64 {
        cols[a * p..(a + 1) * p]
            .iter()
            .zip(&cols[b * p..(b + 1) * p])
            .map(|(x, y)| x * y)
            .sum()
    };
    let mut worst = 0.0f64;
    let mut check = |a: usize, b: usize| {
        let g = gram(a, b);
        let want = if a == b { 1.0 } else { 0.0 };
        let err = (g - want).abs();
        assert!(
            err < 1e-12,
            "<Y{:?}, Y{:?}> = {g}, want {want}",
            sh::lm(a),
            sh::lm(b)
        );
        worst = worst.max(err);
    };
    for a in 0..k {
        check(a, a);
    }
    for m in -64i64..=64 {
        let ls: Vec<usize> = (m.unsigned_abs() as usize..65).collect();
        for &l1 in &ls {
            for &l2 in &ls {
                if l1 < l2 {
                    check(sh::index(l1, m), sh::index(l2, m));
                }
            }
        }
    }
    let k16 = sh::num_coeffs(17);
    for a in 0..k16 {
        for b in 0..a {
            check(a, b);
        }
    }
    let mut rng = Rng::new(7, 0);
    for _ in 0..200_000 {
        let a = (rng.next_u64() % k as u64) as usize;
        let b = (rng.next_u64() % k as u64) as usize;
        check(a, b);
    }
    eprintln!("worst Gram error up to l = 64: {worst:e}");
}

/// Closed forms with the Condon–Shortley phase (Green 2003; Sloan, "Stupid SH tricks").
#[test]
fn closed_forms_up_to_l2() {
    let basis = Basis::new(3);
    let mut rng = Rng::new(3, 1);
    let c0 = 0.5 / PI.sqrt();
    let c1 = (3.0 / (4.0 * PI)).sqrt();
    let c2 = 0.5 * (15.0 / PI).sqrt();
    let c20 = 0.25 * (5.0 / PI).sqrt();
    for _ in 0..1000 {
        let d = random_dir(&mut rng);
        let (x, y, z) = (d.x, d.y, d.z);
        let want = [
            c0,
            -c1 * y,
            c1 * z,
            -c1 * x,
            c2 * x * y,
            -c2 * y * z,
            c20 * (3.0 * z * z - 1.0),
            -c2 * x * z,
            0.5 * c2 * (x * x - y * y),
        ];
        let got = basis.eval_vec(d);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() < 1e-14,
                "Y_{:?}({d:?}) = {g}, want {w}",
                sh::lm(i)
            );
        }
    }
}

/// Σ_m Y_lm(a) Y_lm(b) = (2l+1)/(4π) P_l(a·b) at random pairs, l ≤ 64, and at pole/axis/
/// antipodal pairs.
#[test]
fn addition_theorem_up_to_l64() {
    let bands = 65;
    let basis = Basis::new(bands);
    let mut rng = Rng::new(11, 2);
    let mut pairs: Vec<(DVec3, DVec3)> = (0..400)
        .map(|_| (random_dir(&mut rng), random_dir(&mut rng)))
        .collect();
    let axes = [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
    ];
    for a in axes {
        for b in axes {
            pairs.push((a, b));
        }
        let r = random_dir(&mut rng);
        pairs.push((a, r));
        pairs.push((r, -r)); // antipodal
    }
    for (a, b) in pairs {
        let ya = basis.eval_vec(a);
        let yb = basis.eval_vec(b);
        let cos = a.dot(b).clamp(-1.0, 1.0);
        for l in 0..bands {
            let sum: f64 = (-(l as i64)..=(l as i64))
                .map(|m| ya[sh::index(l, m)] * yb[sh::index(l, m)])
                .sum();
            let want = (2 * l + 1) as f64 / (4.0 * PI) * quadrature::legendre(l, cos);
            let scale = (2 * l + 1) as f64 / (4.0 * PI);
            assert!(
                (sum - want).abs() <= 1e-12 * scale,
                "l = {l}: Σ = {sum}, want {want} (a = {a:?}, b = {b:?})"
            );
        }
    }
}

/// Gauss–Legendre itself: exact on monomials, weights sum to 2.
#[test]
fn gauss_legendre_is_exact_on_polynomials() {
    let (x, w) = quadrature::gauss_legendre(20);
    assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    for p in 0..40 {
        let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(p)).sum();
        let want = if p % 2 == 1 {
            0.0
        } else {
            2.0 / (p as f64 + 1.0)
        };
        assert!((got - want).abs() < 1e-14, "∫x^{p} = {got}, want {want}");
    }
}

/// The bake's direction set: unit vectors, exactly 90°-symmetric, uniform enough that the
/// low-order moments vanish, and no direction exactly horizontal.
#[test]
fn direction_set_is_symmetric_and_uniform() {
    use furprt::sh::directions::{fibonacci_quad_symmetric, rotate_quarter};
    assert!(fibonacci_quad_symmetric(0).is_none());
    assert!(fibonacci_quad_symmetric(6).is_none());
    let dirs = fibonacci_quad_symmetric(1024).unwrap();
    assert_eq!(dirs.len(), 1024);
    let set: std::collections::HashSet<[u64; 3]> = dirs
        .iter()
        .map(|d| [d.x.to_bits(), d.y.to_bits(), d.z.to_bits()])
        .collect();
    for d in &dirs {
        assert!((d.length() - 1.0).abs() < 1e-15);
        assert!(d.z != 0.0);
        let r = rotate_quarter(*d, 1);
        assert!(set.contains(&[r.x.to_bits(), r.y.to_bits(), r.z.to_bits()]));
    }
    // Projections of Y_i, i ≥ 1, are small for a uniform set.
    let basis = Basis::new(5);
    let w = sh::directions::weight(dirs.len());
    let mut m = [0.0; 25];
    for d in &dirs {
        for (mi, yi) in m.iter_mut().zip(basis.eval_vec(*d)) {
            *mi += w * yi;
        }
    }
    assert!((m[0] - (4.0 * PI).sqrt()).abs() < 1e-12);
    for (i, v) in m.iter().enumerate().skip(1) {
        assert!(v.abs() < 5e-3, "∫Y_{:?} ≈ {v}", sh::lm(i));
    }
}
