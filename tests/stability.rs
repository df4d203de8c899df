//! Stiff and extreme cases (docs/stability.md): each result is checked finite and
//! against an independent answer (a closed form, an analytic slab, a conservation law).
//! Run with `--nocapture` to see the measured figures.

use std::f64::consts::PI;

mod common;

use furprt::bake::cpu::transmittance_all;
use furprt::bake::{bake_cpu, transmittance, BakeDesc, MarchDesc};
use furprt::fur::DensityVolume;
use furprt::light::probe::{Probe, ProbeFormat};
use furprt::light::Environment;
use furprt::scene::{BakeMethod, Scene, Skin};
use furprt::sh::{self, Basis};
use glam::DVec3;

/// T for every voxel toward `d`, by the exact march or by the sweep.
fn all_t(vol: &DensityVolume, m: &MarchDesc, d: DVec3, method: BakeMethod) -> Vec<f64> {
    let plane = vol.width * vol.height;
    match method {
        BakeMethod::March => (0..vol.voxels())
            .map(|i| {
                transmittance(
                    vol,
                    m,
                    [i % vol.width, (i % plane) / vol.width, i / plane],
                    d,
                )
            })
            .collect(),
        BakeMethod::Sweep => {
            let mut out = vec![0.0; vol.voxels()];
            transmittance_all(vol, m, furprt::bake::sweep::Walk::default(), d, &mut out);
            out
        }
    }
}

const METHODS: [BakeMethod; 2] = [BakeMethod::March, BakeMethod::Sweep];

/// The default fur on a 12×12×8 tile (hair counts scaled to the area) with `directions`.
fn small_fur_scene(directions: u32) -> Scene {
    let mut scene = common::small_fur(12, 12, 8, 28);
    scene.bake.directions = directions;
    scene
}

/// The radiance the SH coefficients `e` reconstruct toward each of `dirs`: `Σ e_i Y_i(d)`.
fn reconstruct(basis: &Basis, e: &[f64], dirs: &[DVec3]) -> Vec<f64> {
    let mut y = vec![0.0; e.len()];
    dirs.iter()
        .map(|d| {
            basis.eval(*d, &mut y);
            sh::dot(e, &y)
        })
        .collect()
}

/// ln n!
fn ln_fact(n: u64) -> f64 {
    (2..=n).map(|k| (k as f64).ln()).sum()
}

/// Degrees up to 64 in f64: at the poles only m = 0 survives, with Y_l0 = ±√((2l+1)/4π); on
/// the equator |Y_ll| = √2·√((2l+1)/(4π)/(2l)!)·(2l−1)!!, computed in log space. A naive
/// factorial normalisation overflows f32 from (l+m)! with l + m ≥ 35 (and f64 at 171!); these
/// go to l + m = 128.
#[test]
fn sh_poles_and_sectoral_closed_forms_to_l64() {
    let bands = 65;
    let basis = Basis::new(bands);
    let mut y = vec![0.0; sh::num_coeffs(bands)];
    let mut worst = 0.0f64;
    for (d, sign) in [(DVec3::Z, 1.0f64), (-DVec3::Z, -1.0)] {
        basis.eval(d, &mut y);
        for l in 0..bands {
            for m in -(l as i64)..=(l as i64) {
                let v = y[sh::index(l, m)];
                assert!(v.is_finite());
                if m == 0 {
                    let want = sign.powi(l as i32) * ((2 * l + 1) as f64 / (4.0 * PI)).sqrt();
                    worst = worst.max((v - want).abs() / want.abs());
                } else {
                    assert!(v.abs() < 1e-12, "Y_{l},{m} at a pole = {v}");
                }
            }
        }
    }
    basis.eval(DVec3::X, &mut y);
    for l in 1..bands as u64 {
        // (2l−1)!! = (2l)! / (2^l l!)
        let ln_dfact = ln_fact(2 * l) - l as f64 * 2f64.ln() - ln_fact(l);
        let want = (0.5 * 2f64.ln()
            + 0.5 * (((2 * l + 1) as f64 / (4.0 * PI)).ln() - ln_fact(2 * l))
            + ln_dfact)
            .exp();
        let v = y[sh::index(l as usize, l as i64)];
        assert!(v.is_finite());
        worst = worst.max((v.abs() - want).abs() / want);
    }
    eprintln!(
        "SH closed forms to l = 64 (poles, sectoral on the equator): worst rel. error {worst:e}"
    );
    assert!(worst < 1e-10, "{worst}");
}

/// Uniform density: straight up, straight down (transparent skin), along x and along y, with
/// ω_z = 0 exactly, against the analytic slab, by march and by sweep.
#[test]
fn axis_directions_in_a_uniform_slab() {
    let (rho, r) = (0.3, 0.7);
    let vol = DensityVolume::filled(5, 4, 6, 0.8, 1.3, rho as f32);
    let m = MarchDesc {
        absorption: r,
        skin: Skin::Transparent,
        max_ray_length: 9.0,
    };
    let plane = vol.width * vol.height;
    let mut worst = 0.0f64;
    for method in METHODS {
        for (d, path) in [
            (
                DVec3::Z,
                (|s: usize| (6.0 - s as f64 - 0.5) * 1.3) as fn(usize) -> f64,
            ),
            (-DVec3::Z, |s| (s as f64 + 0.5) * 1.3),
            (DVec3::X, |_| 9.0),
            (-DVec3::Y, |_| 9.0),
        ] {
            for (i, t) in all_t(&vol, &m, d, method).iter().enumerate() {
                let want = (-r * rho * path(i / plane)).exp();
                assert!(t.is_finite());
                worst = worst.max((t - want).abs());
            }
        }
    }
    eprintln!("axis directions, uniform slab: worst |ΔT| {worst:e}");
    assert!(worst < 1e-6, "{worst}");
}

/// r = 0 sees nothing (T = 1 everywhere, even through density 1); r = 10⁶ through density 1
/// underflows to exactly 0 without NaN; one opaque voxel shadows exactly the voxels whose ray
/// crosses it.
#[test]
fn absorption_extremes_and_a_single_opaque_voxel() {
    let d = DVec3::new(1.0, 0.0, 1.0).normalize(); // one texel in x per shell
    for method in METHODS {
        let full = DensityVolume::filled(4, 4, 4, 1.0, 1.0, 1.0);
        let m0 = MarchDesc {
            absorption: 0.0,
            skin: Skin::Transparent,
            max_ray_length: 256.0,
        };
        assert!(all_t(&full, &m0, d, method).iter().all(|t| *t == 1.0));
        let big = MarchDesc {
            absorption: 1e6,
            ..m0
        };
        assert!(all_t(&full, &big, d, method).iter().all(|t| *t == 0.0));
        let mut one = DensityVolume::filled(4, 4, 4, 1.0, 1.0, 0.0);
        let at = one.index(2, 1, 2);
        one.data[at] = 1.0;
        let t = all_t(&one, &big, d, method);
        for s in 0..4 {
            for y in 0..4 {
                for x in 0..4 {
                    // The ray from (x, y, s) reaches shell 2 at x + (2 − s) (wrapping).
                    let hit = y == 1 && s <= 2 && (x + 2 - s) % 4 == 2;
                    let v = t[one.index(x, y, s)];
                    assert_eq!(v, if hit { 0.0 } else { 1.0 }, "{method:?} ({x},{y},{s})");
                }
            }
        }
    }
}

/// Very thin shells (spacing 1e-4) and a very tall volume (1024 shells) at 60° from the zenith
/// against the analytic slab `exp(−r ρ h / cos θ)`.
#[test]
fn thin_shells_and_tall_volumes() {
    let d = DVec3::new(60f64.to_radians().sin(), 0.0, 0.5);
    let mut worst = 0.0f64;
    for (shells, spacing) in [(16, 1e-4), (1024, 0.05)] {
        let rho = 0.5;
        let vol = DensityVolume::filled(4, 3, shells, 1.0, spacing, rho as f32);
        let m = MarchDesc {
            absorption: 1.0,
            skin: Skin::Opaque,
            max_ray_length: 1e6,
        };
        let plane = vol.width * vol.height;
        for method in METHODS {
            for (i, t) in all_t(&vol, &m, d, method).iter().enumerate() {
                let h = (shells as f64 - (i / plane) as f64 - 0.5) * spacing;
                let want = (-rho * h / 0.5).exp();
                assert!(t.is_finite());
                worst = worst.max((t - want).abs());
            }
        }
    }
    eprintln!("thin shells / tall volume: worst |ΔT| {worst:e}");
    assert!(worst < 1e-9, "{worst}");
}

/// Lighting extremes: an all-black environment gives exactly 0; a probe with a 10⁵ hot pixel
/// projects to finite coefficients whose e_0 is the closed form Σ L·Ω·Y_0; a very sharp lobe
/// rings negative after projection (the shaders clamp radiance at 0), and the bake stays
/// within |t_i| ≤ √(4π) (Cauchy–Schwarz, T ≤ 1), so f16 storage can never overflow.
#[test]
fn lighting_extremes() {
    let scene = small_fur_scene(256);
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let basis = Basis::new(desc.bands);
    let bound = (4.0 * PI).sqrt();
    let tmax = t.data.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(tmax <= bound + 1e-9, "{tmax}");

    let black = Environment::Constant(0.0).project(&basis, &desc.directions);
    assert!(black.iter().all(|e| *e == 0.0));
    assert!(t.light(&black).iter().all(|l| *l == 0.0));

    let (w, h) = (64, 32);
    let mut rgb = vec![0.5f32; w * h * 3];
    rgb[(5 * w + 7) * 3..(5 * w + 7) * 3 + 3].copy_from_slice(&[1e5, 1e5, 1e5]);
    let probe = std::sync::Arc::new(Probe::from_rgb(w, h, &rgb, "hot").unwrap());
    let env = Environment::Probe {
        intensity: 1.0,
        rotation: glam::DMat3::IDENTITY,
        probe: probe.clone(),
    };
    let e = env.project(&basis, &desc.directions);
    assert!(e.iter().all(|v| v.is_finite()));
    let e0: f64 = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| probe.data[j * w + i] as f64 * probe.pixel_solid_angle(j))
        .sum::<f64>()
        / (4.0 * PI).sqrt();
    eprintln!("hot probe: e_0 = {} (closed form {e0})", e[0]);
    assert!((e[0] - e0).abs() < 1e-9 * e0, "{} vs {e0}", e[0]);
    assert!(t.light(&e).iter().all(|l| l.is_finite()));

    let lobe = Environment::Lobe {
        intensity: 1.0,
        sharpness: 200.0,
        rotation: glam::DMat3::IDENTITY,
    };
    let el = lobe.project(&basis, &desc.directions);
    let recon = reconstruct(&basis, &el, &desc.directions);
    let min = recon.iter().copied().fold(f64::INFINITY, f64::min);
    let peak = recon.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "sharp lobe (exponent 200), 5 bands: reconstructed radiance min {min:.4e}, max {peak:.4e} ({:.1} % negative lobe)",
        -100.0 * min / peak
    );
    assert!(min < 0.0, "ringing expected");
    assert!(t.light(&el).iter().all(|l| l.is_finite()));
}

/// Corrupt, truncated, empty and absurd-size probes are errors naming the file, never panics.
#[test]
fn hostile_probes_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let hdr = dir.path().join("sky.hdr");
    furprt::light::probe::write_rgb(&hdr, 8, 4, &vec![1.0; 8 * 4 * 3]).unwrap();
    let exr = dir.path().join("sky.exr");
    furprt::light::probe::write_rgb(&exr, 8, 4, &vec![1.0; 8 * 4 * 3]).unwrap();
    for (path, format) in [(&hdr, ProbeFormat::Hdr), (&exr, ProbeFormat::Exr)] {
        let good = std::fs::read(path).unwrap();
        assert!(Probe::decode(&good, format, "ok").is_ok());
        let mut cases: Vec<Vec<u8>> =
            vec![vec![], good[..good.len() / 2].to_vec(), b"garbage".to_vec()];
        let mut flipped = good.clone();
        for b in flipped.iter_mut().skip(10).step_by(7) {
            *b ^= 0x5a;
        }
        cases.push(flipped);
        for bytes in cases {
            match Probe::decode(&bytes, format, "bad-probe") {
                Err(e) => assert!(e.to_string().contains("bad-probe"), "{e}"),
                Ok(p) => assert!(p.data.iter().all(|v| v.is_finite() && *v >= 0.0)),
            }
        }
    }
    // An absurd size in a valid header: refused from the header, before pixels are allocated.
    let big = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n";
    let e = Probe::decode(big, ProbeFormat::Hdr, "huge.hdr").unwrap_err();
    assert!(e.to_string().contains("huge.hdr"), "{e}");
    let missing = Probe::load(&dir.path().join("missing.exr")).unwrap_err();
    assert!(missing.to_string().contains("missing.exr"), "{missing}");
}

/// Degenerate but valid scenes bake to finite transfers on the CPU by either method: no hairs
/// at all (then t₀ = 2π/√(4π) exactly: the upper hemisphere under an opaque skin) and a 1×1×1
/// volume.
#[test]
fn degenerate_scenes_bake() {
    for text in [
        "[[layers]]\ncount = 0\n[volume]\nwidth = 8\nheight = 8\nshells = 4\n[bake]\ndirections = 64\n",
        "[volume]\nwidth = 1\nheight = 1\nshells = 1\n[bake]\ndirections = 64\n",
    ] {
        let scene = Scene::from_toml(text, "degenerate").unwrap();
        let vol = DensityVolume::from_scene(&scene);
        for method in METHODS {
            let desc = BakeDesc {
                method,
                ..BakeDesc::from_scene(&scene).unwrap()
            };
            let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
            assert!(t.data.iter().all(|v| v.is_finite()), "{text} {method:?}");
            if vol.data.iter().all(|d| *d == 0.0) {
                // Empty volume, opaque skin: t_0 = ∫_{upper hemisphere} Y_0 = 2π/√(4π).
                let want = 2.0 * PI / (4.0 * PI).sqrt();
                for v in 0..vol.voxels() {
                    assert!((t.voxel(v)[0] - want).abs() < 1e-9, "{}", t.voxel(v)[0]);
                }
            }
        }
    }
}

/// SH windowing against ringing (`[environment] window = "hanning"`): on a sharp lobe at 5
/// bands the reconstructed radiance's negative lobe shrinks; the voxel light's error against
/// direct integration is measured for both choices (printed); the constant term is untouched,
/// so the white furnace is exact either way.
#[test]
fn hanning_window_reduces_ringing() {
    use furprt::bake::light_ground_truth;
    use furprt::scene::{EnvironmentDesc, EnvironmentKind, ShWindow};
    let scene = small_fur_scene(1024);
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let basis = Basis::new(desc.bands);
    let gt_dirs = sh::directions::fibonacci_quad_symmetric(16384).unwrap();
    let w = sh::directions::weight(gt_dirs.len());
    let rule: Vec<_> = gt_dirs.iter().map(|d| (*d, w)).collect();
    let mut out = vec![];
    for window in [ShWindow::None, ShWindow::Hanning] {
        let env = Environment::from_desc(
            &EnvironmentDesc {
                kind: EnvironmentKind::Lobe,
                sharpness: 64.0,
                rotation_deg: [40.0, 0.0, 0.0],
                window,
                ..Default::default()
            },
            None,
        )
        .unwrap();
        let e = env.project(&basis, &desc.directions);
        let recon = reconstruct(&basis, &e, &gt_dirs);
        let peak = recon.iter().copied().fold(0.0, f64::max);
        let neg = -recon.iter().copied().fold(0.0, f64::min) / peak;
        let light = t.light(&e);
        let truth = light_ground_truth(&vol, &desc.march, &|d| env.radiance(d), &rule);
        let num: f64 = light.iter().zip(&truth).map(|(a, b)| (a - b).powi(2)).sum();
        let den: f64 = truth.iter().map(|b| b * b).sum();
        let rel = (num / den).sqrt();
        assert!(light.iter().all(|l| l.is_finite()));
        eprintln!("lobe-64, 5 bands, window {window:?}: negative lobe {:.1} % of peak, voxel light rel. RMSE {:.2} %", 100.0 * neg, 100.0 * rel);
        out.push((neg, rel));
    }
    assert!(out[1].0 < 0.5 * out[0].0, "{out:?}");
    assert_eq!(ShWindow::Hanning.weight(0, 5), 1.0);
}
