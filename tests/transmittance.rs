//! Eq. 4's march against analytic slabs, conservation of path length, and a brute-force
//! fine-step integral of the density along the ray.

use furprt::bake::{optical_path, transmittance, MarchDesc, RayEnd};
use furprt::fur::DensityVolume;
use furprt::rng::Rng;
use furprt::scene::Skin;
use glam::DVec3;

fn desc(r: f64, skin: Skin) -> MarchDesc {
    MarchDesc {
        absorption: r,
        skin,
        max_ray_length: 1e6,
    }
}

fn dir(theta: f64, phi: f64) -> DVec3 {
    DVec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// A uniform slab: T = exp(−r·ρ·L/|cos θ|), L the vertical distance to the top (or bottom).
#[test]
fn uniform_slab_matches_the_analytic_answer() {
    let (texel, spacing) = (0.7, 1.3);
    let rho = 0.37;
    let vol = DensityVolume::filled(5, 3, 9, texel, spacing, rho as f32);
    let rho = rho as f32 as f64;
    let r = 0.8;
    for skin in [Skin::Opaque, Skin::Transparent] {
        let d = desc(r, skin);
        for s in [0usize, 4, 8] {
            for theta in [0.0, 0.2, 0.7, 1.2, 1.5, 2.0, 2.9, std::f64::consts::PI] {
                for phi in [0.0, 0.3, 1.0, 2.5, 4.0] {
                    let w = dir(theta, phi);
                    let z = (s as f64 + 0.5) * spacing;
                    let top = 9.0 * spacing;
                    let want = if w.z > 0.0 {
                        (-r * rho * (top - z) / w.z).exp()
                    } else if skin == Skin::Opaque {
                        0.0
                    } else {
                        (-r * rho * z / -w.z).exp()
                    };
                    let got = transmittance(&vol, &d, [2, 1, s], w);
                    assert!(
                        (got - want).abs() <= 1e-12 * want.max(1e-300),
                        "{skin:?} shell {s} θ={theta} φ={phi}: {got} vs {want}"
                    );
                }
            }
        }
    }
}

#[test]
fn empty_volume_gives_one_and_dense_volume_underflows_without_nan() {
    let empty = DensityVolume::filled(4, 4, 4, 1.0, 1.0, 0.0);
    let full = DensityVolume::filled(4, 4, 4, 1.0, 1.0, 1.0);
    let mut rng = Rng::new(1, 1);
    for _ in 0..500 {
        let z = rng.range(0.0, 1.0); // upward
        let phi = rng.range(0.0, 6.3);
        let s = (1.0 - z * z).sqrt();
        let w = DVec3::new(s * phi.cos(), s * phi.sin(), z);
        for skin in [Skin::Opaque, Skin::Transparent] {
            assert_eq!(transmittance(&empty, &desc(1.0, skin), [1, 2, 0], w), 1.0);
            assert_eq!(
                transmittance(&empty, &desc(1e6, skin), [1, 2, 3], -w),
                if skin == Skin::Opaque { 0.0 } else { 1.0 }
            );
            let t = transmittance(&full, &desc(1e6, skin), [1, 2, 1], w);
            assert!(t == 0.0, "dense volume: T = {t}");
            let t = transmittance(&full, &desc(0.0, skin), [1, 2, 1], w);
            assert_eq!(t, 1.0, "r = 0 sees no fur");
        }
    }
    // Horizontal rays: truncated at the bound, finite, and T = 1 in an empty volume.
    let d = MarchDesc {
        absorption: 1.0,
        skin: Skin::Opaque,
        max_ray_length: 100.0,
    };
    for w in [DVec3::X, DVec3::Y, -DVec3::X, DVec3::new(0.6, 0.8, 0.0)] {
        let (sum, end) = optical_path(&full, &d, [0, 0, 0], w);
        assert_eq!(end, RayEnd::Truncated);
        assert!((sum - 100.0).abs() < 1e-9, "{sum}");
        assert_eq!(transmittance(&empty, &d, [0, 0, 0], w), 1.0);
    }
    // Straight up and straight down, exactly along the axes.
    let (sum, end) = optical_path(&full, &desc(1.0, Skin::Transparent), [0, 0, 1], DVec3::Z);
    assert_eq!(end, RayEnd::Escaped);
    assert!((sum - 2.5).abs() < 1e-15);
    let (sum, end) = optical_path(&full, &desc(1.0, Skin::Transparent), [0, 0, 1], -DVec3::Z);
    assert_eq!(end, RayEnd::Escaped);
    assert!((sum - 1.5).abs() < 1e-15);
}

/// With density 1 everywhere, Σ ρℓ is the geometric length of the ray inside the volume:
/// every segment of the traversal is counted once, none twice.
#[test]
fn traversal_conserves_path_length() {
    let (texel, spacing) = (0.45, 2.1);
    let vol = DensityVolume::filled(3, 7, 6, texel, spacing, 1.0);
    let d = desc(1.0, Skin::Transparent);
    let mut rng = Rng::new(2, 2);
    for _ in 0..5000 {
        let z = rng.range(-1.0, 1.0);
        if z.abs() < 1e-3 {
            continue;
        }
        let phi = rng.range(0.0, 6.3);
        let s = (1.0 - z * z).sqrt();
        let w = DVec3::new(s * phi.cos(), s * phi.sin(), z);
        let k = (rng.next_u64() % 6) as usize;
        let zc = (k as f64 + 0.5) * spacing;
        let want = if z > 0.0 {
            (6.0 * spacing - zc) / z
        } else {
            zc / -z
        };
        let (sum, _) = optical_path(&vol, &d, [1, 3, k], w);
        assert!((sum - want).abs() < 1e-11 * want, "{sum} vs {want}");
    }
}

/// Brute force: integrate ρ along the ray in 200 000 tiny steps (midpoint rule, periodic
/// lookups) and compare with the exact traversal, on a random, non-cubic volume.
#[test]
fn exact_traversal_matches_a_fine_step_integral() {
    let (w, h, n) = (5usize, 4usize, 6usize);
    let (texel, spacing) = (0.8, 1.7);
    let mut rng = Rng::new(9, 3);
    let mut vol = DensityVolume::filled(w, h, n, texel, spacing, 0.0);
    for v in vol.data.iter_mut() {
        *v = rng.unit() as f32;
    }
    let d = desc(1.0, Skin::Transparent);
    for _ in 0..40 {
        let z = rng.range(0.15, 1.0) * if rng.unit() < 0.5 { 1.0 } else { -1.0 };
        let phi = rng.range(0.0, 6.3);
        let s = (1.0 - z * z).sqrt();
        let dir = DVec3::new(s * phi.cos(), s * phi.sin(), z);
        let voxel = [
            (rng.next_u64() % w as u64) as usize,
            (rng.next_u64() % h as u64) as usize,
            (rng.next_u64() % n as u64) as usize,
        ];
        let (exact, _) = optical_path(&vol, &d, voxel, dir);
        let start = DVec3::new(
            (voxel[0] as f64 + 0.5) * texel,
            (voxel[1] as f64 + 0.5) * texel,
            (voxel[2] as f64 + 0.5) * spacing,
        );
        let length = if z > 0.0 {
            (n as f64 * spacing - start.z) / z
        } else {
            start.z / -z
        };
        let steps = 200_000;
        let dt = length / steps as f64;
        let mut brute = 0.0;
        for i in 0..steps {
            let p = start + dir * ((i as f64 + 0.5) * dt);
            let x = ((p.x / texel).floor() as i64).rem_euclid(w as i64) as usize;
            let y = ((p.y / texel).floor() as i64).rem_euclid(h as i64) as usize;
            let k = ((p.z / spacing).floor() as i64).clamp(0, n as i64 - 1) as usize;
            brute += vol.get(x, y, k) as f64 * dt;
        }
        // Each voxel boundary costs the midpoint rule at most one step of error.
        let crossings =
            length * (dir.x.abs() / texel + dir.y.abs() / texel + dir.z.abs() / spacing) + 3.0;
        assert!(
            (exact - brute).abs() <= crossings * dt,
            "{exact} vs brute {brute} ({crossings} crossings)"
        );
    }
}
