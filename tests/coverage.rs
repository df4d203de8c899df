//! Texel coverage against the supersampled reference, closed forms and area conservation.

use std::collections::HashMap;
use std::f64::consts::PI;

use furprt::fur::coverage::*;
use furprt::fur::hairs::Hair;
use furprt::fur::DensityVolume;
use furprt::scene::{CoverageMode, Scene};

fn splat_map(mode: CoverageMode, cx: f64, cy: f64, r: f64) -> HashMap<(i64, i64), f64> {
    let mut m = HashMap::new();
    splat(mode, cx, cy, r, |x, y, a| {
        *m.entry((x, y)).or_insert(0.0) += a;
    });
    m
}

/// Supersampling tolerance: the band of half-width √2/(2n) around the circle, plus slack.
fn ss_tol(r: f64, n: u32) -> f64 {
    2.0 * PI * r * (2f64.sqrt() / n as f64) + 1e-12
}

/// Compares a mode with the n×n supersampled reference on the 3×3 texels around (0,0).
fn compare_with_supersampled(mode: CoverageMode, cx: f64, cy: f64, r: f64, extra: f64) {
    let n = 512;
    let got = splat_map(mode, cx, cy, r);
    let span = r.ceil() as i64 + 1;
    for y in -span..=span {
        for x in -span..=span {
            let want = supersampled_texel_area(cx, cy, r, x, y, n);
            let g = got.get(&(x, y)).copied().unwrap_or(0.0);
            let tol = ss_tol(r, n) + extra;
            assert!(
                (g - want).abs() <= tol,
                "{mode:?} c=({cx},{cy}) r={r} texel ({x},{y}): {g} vs supersampled {want} (tol {tol})"
            );
        }
    }
}

/// The paper's four cases (and their mirror images), centred in texel (0, 0).
const CASES: [(&str, f64, f64, f64); 9] = [
    ("case 1: inside", 0.5, 0.5, 0.3),
    ("case 2: right chord", 0.8, 0.5, 0.3),
    ("case 2: left chord", 0.15, 0.5, 0.3),
    ("case 4: lower chord", 0.5, 0.85, 0.3),
    ("case 4: upper chord", 0.5, 0.1, 0.4),
    ("case 3: corner inside", 0.8, 0.85, 0.3),
    ("case 3: other corner", 0.2, 0.15, 0.45),
    ("case 3: both lines, corner outside", 0.75, 0.75, 0.3),
    ("case 3: full width, near corner", 0.95, 0.97, 0.5),
];

#[test]
fn approximate_matches_supersampled_in_all_four_cases() {
    for (name, cx, cy, r) in CASES {
        // The approximations' own error: eq. 1 is ≤ 0.8 % of a segment, eq. 2 is unbounded in
        // relative terms but small in area (see `furprt coverage-error`): allow 0.02 texel.
        eprintln!("{name}");
        compare_with_supersampled(CoverageMode::Approximate, cx, cy, r, 0.02);
    }
}

#[test]
fn exact_matches_supersampled_in_all_four_cases_and_beyond() {
    for (name, cx, cy, r) in CASES {
        eprintln!("{name}");
        compare_with_supersampled(CoverageMode::Exact, cx, cy, r, 0.0);
    }
    // Wider than a texel: the exact mode has no width limit.
    compare_with_supersampled(CoverageMode::Exact, 0.3, 0.7, 1.6, 0.0);
    compare_with_supersampled(CoverageMode::Exact, 0.0, 0.0, 2.5, 0.0);
}

#[test]
fn centres_on_texel_edges_and_corners() {
    let edge_cases = [
        (0.0, 0.5),
        (1.0, 0.5),
        (0.5, 0.0),
        (0.0, 0.0),
        (1.0, 1.0),
        (0.0, 1.0),
    ];
    for (cx, cy) in edge_cases {
        for r in [0.1, 0.25, 0.5] {
            compare_with_supersampled(CoverageMode::Exact, cx, cy, r, 0.0);
            compare_with_supersampled(CoverageMode::Approximate, cx, cy, r, 0.02);
        }
    }
    // Closed forms: a centre on an edge puts half the disc on each side, on a corner a quarter
    // in each of four texels. The approximate mode's eq. 1 at d = r is 1.5833 r² (0.8 % off);
    // its wedge at the corner is exact (s1 = s2 = r).
    let r = 0.4;
    let m = splat_map(CoverageMode::Exact, 1.0, 0.5, r);
    assert!((m[&(0, 0)] - PI * r * r / 2.0).abs() < 1e-14);
    assert!((m[&(1, 0)] - PI * r * r / 2.0).abs() < 1e-14);
    let m = splat_map(CoverageMode::Exact, 1.0, 1.0, r);
    for t in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        assert!((m[&t] - PI * r * r / 4.0).abs() < 1e-14, "{t:?}: {}", m[&t]);
    }
    let m = splat_map(CoverageMode::Approximate, 1.0, 1.0, r);
    for t in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        assert!(
            (m[&t] - PI * r * r / 4.0).abs() < 0.02 * PI * r * r,
            "{t:?}: {}",
            m[&t]
        );
    }
}

#[test]
fn widths_going_to_zero_stay_finite_and_correct() {
    for r in [1e-3, 1e-6, 1e-9, 1e-12, 1e-15, 1e-300, 0.0] {
        for (cx, cy) in [(0.5, 0.5), (1.0 - r / 2.0, 0.5), (1.0, 1.0), (0.0, 0.3)] {
            for mode in [CoverageMode::Exact, CoverageMode::Approximate] {
                let m = splat_map(mode, cx, cy, r);
                let total: f64 = m.values().sum();
                assert!(m.values().all(|a| a.is_finite() && *a >= 0.0));
                let area = PI * r * r;
                assert!(
                    (total - area).abs() <= 0.01 * area + 1e-300,
                    "{mode:?} r={r}: total {total} vs πr² {area}"
                );
            }
        }
    }
}

#[test]
fn chord_formula_is_finite_at_its_singular_limits() {
    for r in [1e-12, 0.01, 0.5, 1.0, 1e6] {
        for f in [0.0, 1e-300, 1e-16, 1e-8, 0.5, 1.0, 2.0 - 1e-12, 2.0, 2.5] {
            let d = f * r;
            let a = chord_approx(r, d);
            let e = exact_chord(r, d);
            assert!(a.is_finite() && e.is_finite(), "r={r} d={d}: {a} {e}");
            // Within 0.8 % of the exact segment (relative), and of the circle (absolute).
            assert!(
                (a - e).abs() <= 0.008 * e + 1e-15 * r * r,
                "r={r} d/r={f}: {a} vs {e}"
            );
        }
    }
    // d → 0: both vanish like d^{3/2}.
    assert_eq!(chord_approx(1.0, 0.0), 0.0);
    assert_eq!(chord_approx(0.0, 0.0), 0.0);
    // d = 2r: the whole circle.
    assert!((chord_approx(1.0, 2.0) - PI).abs() < 1e-15);
}

#[test]
fn harris_stocker_bound_holds() {
    // Harris & Stocker quote 0.8 % maximum error, reached at the half disc.
    let mut worst = 0.0f64;
    for i in 1..10_000 {
        let d = 2.0 * i as f64 / 10_000.0;
        let rel = (chord_approx(1.0, d) - exact_chord(1.0, d)).abs() / exact_chord(1.0, d);
        worst = worst.max(rel);
    }
    assert!(worst < 0.008, "{worst}");
    assert!(worst > 0.0079, "{worst}");
}

#[test]
fn exact_area_closed_forms() {
    // Disc fully inside a large rectangle, half-planes and a sliver.
    assert!((exact_rect_area(0.0, 0.0, 1.0, -2.0, -2.0, 2.0, 2.0) - PI).abs() < 1e-15);
    assert!((exact_rect_area(0.0, 0.0, 1.0, 0.0, -2.0, 2.0, 2.0) - PI / 2.0).abs() < 1e-15);
    assert!((exact_rect_area(0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 2.0) - PI / 4.0).abs() < 1e-15);
    for d in [0.01, 0.3, 1.0, 1.7] {
        let seg = exact_rect_area(0.0, 0.0, 1.0, 1.0 - d, -2.0, 2.0, 2.0);
        let want = (1.0f64 - d).acos() - (1.0 - d) * (d * (2.0 - d)).sqrt();
        assert!((seg - want).abs() < 1e-14, "d={d}: {seg} vs {want}");
        assert!((exact_chord(1.0, d) - want).abs() < 1e-14);
    }
    // Square inscribed in the unit circle: area 2.
    let h = 1.0 / 2f64.sqrt();
    assert!((exact_rect_area(0.0, 0.0, 1.0, -h, -h, h, h) - 2.0).abs() < 1e-14);
}

#[test]
fn pieces_of_one_disc_sum_to_its_area() {
    let mut rng = furprt::rng::Rng::new(5, 5);
    for _ in 0..2000 {
        let (cx, cy) = (rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let r = rng.range(0.0, 0.5);
        let exact: f64 = splat_map(CoverageMode::Exact, cx, cy, r).values().sum();
        assert!(
            (exact - PI * r * r).abs() < 1e-13,
            "exact: {exact} vs {}",
            PI * r * r
        );
        let approx: f64 = splat_map(CoverageMode::Approximate, cx, cy, r)
            .values()
            .sum();
        // Pixel 1 takes the remainder after the chords and the wedge, so the approximate
        // pieces also sum to the circle.
        assert!(
            (approx - PI * r * r).abs() < 1e-12,
            "approximate: {approx} vs {}",
            PI * r * r
        );
        let wide = rng.range(0.5, 3.0);
        let exact: f64 = splat_map(CoverageMode::Exact, cx, cy, wide).values().sum();
        assert!((exact - PI * wide * wide).abs() < 1e-12);
    }
}

fn one_layer_scene(width: u32, shells: u32, mode: CoverageMode) -> Scene {
    let mut s = Scene::default();
    s.volume.width = width;
    s.volume.height = width;
    s.volume.shells = shells;
    s.volume.coverage = mode;
    s.layers.clear();
    s
}

/// A lone straight, untapered hair covers πr² on every shell (density sums to its area).
#[test]
fn lone_straight_hair_conserves_area_on_each_shell() {
    for (mode, r, tol) in [
        (CoverageMode::Exact, 0.37, 1e-6),
        (CoverageMode::Approximate, 0.37, 1e-6),
        (CoverageMode::Exact, 2.3, 1e-5),
    ] {
        let scene = one_layer_scene(16, 8, mode);
        let hair = Hair {
            root: [15.8, 0.1], // straddles the tile's corner: wraps onto all four corners
            base_width: 2.0 * r,
            length: 8.0,
            tip: 1.0,
            curl_dir: [1.0, 0.0],
            curvature: 0.0,
        };
        let vol = DensityVolume::from_hairs(&scene, &[hair]);
        for s in 0..vol.shells {
            let total: f64 = vol.shell(s).iter().map(|v| *v as f64).sum();
            assert!(
                (total - PI * r * r).abs() < tol,
                "{mode:?} shell {s}: Σρ = {total}, πr² = {}",
                PI * r * r
            );
        }
    }
}

/// Taper and curl: the width falls linearly and the centre follows the parabola.
#[test]
fn taper_and_curl_follow_the_model() {
    let hair = Hair {
        root: [10.0, 10.0],
        base_width: 1.0,
        length: 20.0,
        tip: 0.25,
        curl_dir: [0.6, 0.8],
        curvature: 0.02,
    };
    let (cx, cy, r) = hair.section(10.0, 0.5).unwrap();
    // offset = κ z²/2 / texel = 0.02·100/2/0.5 = 2 texels along (0.6, 0.8).
    assert!((cx - 11.2).abs() < 1e-12 && (cy - 11.6).abs() < 1e-12);
    // diameter at half length = 1·(1 − 0.75·0.5) = 0.625.
    assert!((r - 0.3125).abs() < 1e-12);
    assert!(hair.section(20.0001, 0.5).is_none());
    let (_, _, rt) = hair.section(20.0, 0.5).unwrap();
    assert!((rt - 0.125).abs() < 1e-12);
}

/// Overlapping hairs combine as 1 − Π(1 − a), in any order.
#[test]
fn overlapping_hairs_combine_by_probabilistic_union() {
    let scene = one_layer_scene(8, 1, CoverageMode::Exact);
    let mk = |x: f64, y: f64, w: f64| Hair {
        root: [x, y],
        base_width: w,
        length: 1.0,
        tip: 1.0,
        curl_dir: [1.0, 0.0],
        curvature: 0.0,
    };
    let a = mk(3.5, 3.5, 0.6);
    let b = mk(3.45, 3.6, 0.8);
    let c = mk(6.5, 6.5, 1.1); // wider than a texel and away from the others
    let va = DensityVolume::from_hairs(&scene, &[a]);
    let vb = DensityVolume::from_hairs(&scene, &[b]);
    let vab = DensityVolume::from_hairs(&scene, &[a, b, c]);
    let vba = DensityVolume::from_hairs(&scene, &[c, b, a]);
    assert_eq!(vab, vba, "order must not matter");
    let i = vab.index(3, 3, 0);
    let (pa, pb) = (va.data[i] as f64, vb.data[i] as f64);
    let want = 1.0 - (1.0 - pa) * (1.0 - pb);
    assert!(
        (vab.data[i] as f64 - want).abs() < 1e-6,
        "{} vs {want}",
        vab.data[i]
    );
    assert!(vab.data.iter().all(|v| (0.0..=1.0).contains(v)));
    // Many hairs on one texel saturate at 1, not beyond.
    let many: Vec<Hair> = (0..200).map(|_| mk(1.5, 1.5, 1.0)).collect();
    let v = DensityVolume::from_hairs(&scene, &many);
    assert!((v.get(1, 1, 0) - 1.0).abs() < 1e-6);
}
