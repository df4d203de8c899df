//! SH rotation (`sh::rotation`, Ivanic–Ruedenberg) against independent answers, bands 1–8:
//! rotating the coefficients equals evaluating at the rotated direction, rotations compose,
//! the identity is the identity, and every band's matrix is orthogonal.

use furprt::rng::Rng;
use furprt::sh::rotation::Rotation;
use furprt::sh::Basis;
use glam::{DMat3, DVec3};

fn random_rotation(rng: &mut Rng) -> DMat3 {
    let axis = DVec3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    )
    .normalize();
    DMat3::from_axis_angle(axis, rng.range(-3.1, 3.1))
}

fn random_direction(rng: &mut Rng) -> DVec3 {
    DVec3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    )
    .normalize()
}

fn eval(basis: &Basis, coeffs: &[f64], dir: DVec3) -> f64 {
    let y = basis.eval_vec(dir);
    coeffs.iter().zip(&y).map(|(c, y)| c * y).sum()
}

#[test]
fn rotating_the_coefficients_equals_evaluating_at_the_rotated_direction() {
    let mut rng = Rng::new(7, 1);
    let mut worst = 0.0f64;
    for bands in 1..=8 {
        let basis = Basis::new(bands);
        for _ in 0..20 {
            let r = random_rotation(&mut rng);
            let c: Vec<f64> = (0..bands * bands).map(|_| rng.range(-1.0, 1.0)).collect();
            let rotated = Rotation::new(r, bands).apply(&c);
            for _ in 0..10 {
                let w = random_direction(&mut rng);
                // f rotated by R at ω is f at Rᵀω.
                let want = eval(&basis, &c, r.transpose() * w);
                let got = eval(&basis, &rotated, w);
                worst = worst.max((want - got).abs());
            }
        }
    }
    eprintln!("rotate-then-evaluate against evaluate-at-Rᵀω, bands 1–8: worst {worst:e}");
    assert!(worst < 1e-10, "worst difference {worst:e}");
}

#[test]
fn a_light_from_z_turned_to_x_shines_from_x() {
    // A lobe around +z (only m = 0 terms), turned by 90° about y, peaks at +x.
    let bands = 5;
    let basis = Basis::new(bands);
    let c = basis.eval_vec(DVec3::Z); // the delta function at +z, band-limited
    let r = DMat3::from_rotation_y(std::f64::consts::FRAC_PI_2);
    assert!((r * DVec3::Z - DVec3::X).length() < 1e-15);
    let turned = Rotation::new(r, bands).apply(&c);
    let at = |d: DVec3| eval(&basis, &turned, d);
    let peak = at(DVec3::X);
    for d in [DVec3::Z, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Z] {
        assert!(at(d) < peak - 0.5, "{d}: {} against the peak {peak}", at(d));
    }
    assert!((peak - eval(&basis, &c, DVec3::Z)).abs() < 1e-12);
}

#[test]
fn rotations_compose() {
    let mut rng = Rng::new(7, 2);
    for bands in 1..=8 {
        let (a, b) = (random_rotation(&mut rng), random_rotation(&mut rng));
        let c: Vec<f64> = (0..bands * bands).map(|_| rng.range(-1.0, 1.0)).collect();
        let one = Rotation::new(a * b, bands).apply(&c);
        let two = Rotation::new(a, bands).apply(&Rotation::new(b, bands).apply(&c));
        for (x, y) in one.iter().zip(&two) {
            assert!((x - y).abs() < 1e-11, "bands {bands}: {x} vs {y}");
        }
    }
}

#[test]
fn the_identity_is_the_identity_and_every_band_is_orthogonal() {
    let mut rng = Rng::new(7, 3);
    let id = Rotation::new(DMat3::IDENTITY, 8);
    let r = Rotation::new(random_rotation(&mut rng), 8);
    assert_eq!(r.bands(), 8);
    for l in 0..8 {
        let size = 2 * l + 1;
        for i in 0..size {
            for j in 0..size {
                let want = f64::from(u8::from(i == j));
                assert!((id.band(l)[i * size + j] - want).abs() < 1e-15);
                let mmt: f64 = (0..size)
                    .map(|k| r.band(l)[i * size + k] * r.band(l)[j * size + k])
                    .sum();
                assert!((mmt - want).abs() < 1e-12, "band {l} ({i}, {j}): {mmt}");
            }
        }
    }
}

#[test]
fn a_reflection_evaluates_at_the_reflected_direction() {
    // Mirrored frames (handedness −1) give orthogonal maps of determinant −1.
    let mut rng = Rng::new(11, 1);
    let mut worst = 0.0f64;
    for bands in 1..=8 {
        let basis = Basis::new(bands);
        for _ in 0..10 {
            let mirror = DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0));
            let r = random_rotation(&mut rng) * mirror;
            assert!(r.determinant() < 0.0);
            let c: Vec<f64> = (0..bands * bands).map(|_| rng.range(-1.0, 1.0)).collect();
            let rotated = Rotation::new(r, bands).apply(&c);
            for _ in 0..10 {
                let w = random_direction(&mut rng);
                let want = eval(&basis, &c, r.transpose() * w);
                worst = worst.max((eval(&basis, &rotated, w) - want).abs());
            }
        }
    }
    assert!(worst < 1e-10, "worst {worst:e}");
}
