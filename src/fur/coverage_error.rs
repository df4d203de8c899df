//! How far the paper's coverage approximations (eq. 1's chord, eq. 2's wedge, and the
//! four-case texel coverage built from them) are from the exact areas, and what each costs
//! (`furprt coverage-error`).

use std::collections::HashMap;

use super::coverage::{
    chord_approx, exact_chord, exact_rect_area, exact_wedge, splat, wedge_approx,
};
use crate::rng::Rng;
use crate::scene::CoverageMode;

/// The largest errors over a sweep of `steps` samples per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproximationErrors {
    pub steps: usize,
    /// Eq. 1 over `d/r ∈ (0, 2]`: the largest relative error, where it is, and the largest
    /// absolute error in units of `r²`.
    pub chord_rel: f64,
    pub chord_at: f64,
    pub chord_abs: f64,
    /// Eq. 2 over the corners `(dx, dy)` inside the unit circle, side lengths from the exact
    /// circle: the largest absolute error (`r²`), the largest relative error and its corner.
    pub wedge_abs: f64,
    pub wedge_rel: f64,
    pub wedge_at: (f64, f64),
    /// Whole-texel coverage (centres over a texel, diameters 0.1 … 1 texel): the largest
    /// absolute error in a texel's area, at centre `(x, y)` and diameter `d`.
    pub texel_abs: f64,
    pub texel_worst: (f64, f64, f64),
    /// Centres per axis of the texel sweep (`steps`, at most 120).
    pub texel_centres: usize,
}

/// Measures eq. 1, eq. 2 and the four-case coverage against the exact areas.
pub fn approximation_errors(steps: usize) -> ApproximationErrors {
    let steps = steps.max(2);
    let (mut chord_abs, mut chord_rel, mut chord_at) = (0.0f64, 0.0f64, 0.0);
    for i in 1..=steps {
        let d = 2.0 * i as f64 / steps as f64;
        let (a, e) = (chord_approx(1.0, d), exact_chord(1.0, d));
        let err = (a - e).abs();
        if err / e > chord_rel {
            chord_rel = err / e;
            chord_at = d;
        }
        chord_abs = chord_abs.max(err);
    }
    let (mut wedge_abs, mut wedge_rel, mut wedge_at) = (0.0f64, 0.0f64, (0.0, 0.0));
    for i in 0..steps {
        for j in 0..steps {
            let (dx, dy) = (i as f64 / steps as f64, j as f64 / steps as f64);
            if dx * dx + dy * dy >= 1.0 {
                continue;
            }
            let s1 = (1.0 - dx * dx).sqrt() - dy;
            let s2 = (1.0 - dy * dy).sqrt() - dx;
            let (a, e) = (wedge_approx(s1, s2), exact_wedge(1.0, dx, dy));
            let err = (a - e).abs();
            wedge_abs = wedge_abs.max(err);
            if e > 1e-9 && err / e > wedge_rel {
                wedge_rel = err / e;
                wedge_at = (dx, dy);
            }
        }
    }
    let mut texel_abs = 0.0f64;
    let mut texel_worst = (0.0, 0.0, 0.0);
    let n = steps.min(120);
    for wi in 1..=10 {
        let r = 0.05 * wi as f64;
        for i in 0..n {
            for j in 0..n {
                let (cx, cy) = (i as f64 / n as f64, j as f64 / n as f64);
                let mut approx = HashMap::new();
                splat(CoverageMode::Approximate, cx, cy, r, |x, y, a| {
                    approx.insert((x, y), a);
                });
                for y in -1..=1 {
                    for x in -1..=1 {
                        let (x0, y0) = (x as f64, y as f64);
                        let e = exact_rect_area(cx, cy, r, x0, y0, x0 + 1.0, y0 + 1.0);
                        let a = approx.get(&(x, y)).copied().unwrap_or(0.0);
                        if (a - e).abs() > texel_abs {
                            texel_abs = (a - e).abs();
                            texel_worst = (cx, cy, 2.0 * r);
                        }
                    }
                }
            }
        }
    }
    ApproximationErrors {
        steps,
        chord_rel,
        chord_at,
        chord_abs,
        wedge_abs,
        wedge_rel,
        wedge_at,
        texel_abs,
        texel_worst,
        texel_centres: n,
    }
}

/// `count` random hairs `(x, y, radius)` over a 64×64 tile, diameters 0.1 … 1 texel (seeded).
pub fn random_hairs(count: usize) -> Vec<(f64, f64, f64)> {
    let mut rng = Rng::new(9, 9);
    (0..count)
        .map(|_| {
            (
                rng.range(0.0, 64.0),
                rng.range(0.0, 64.0),
                rng.range(0.05, 0.5),
            )
        })
        .collect()
}

/// The cost of splatting `hairs` by `mode`: the best of `rounds` timings, in nanoseconds per
/// hair-texel touched, and the texels touched.
pub fn splat_cost(mode: CoverageMode, hairs: &[(f64, f64, f64)], rounds: usize) -> (f64, u64) {
    let mut best = f64::INFINITY;
    let mut texels = 0u64;
    for _ in 0..rounds.max(1) {
        let mut sum = 0.0;
        texels = 0;
        let t = std::time::Instant::now();
        for &(cx, cy, r) in hairs {
            splat(mode, cx, cy, r, |_, _, a| {
                sum += a;
                texels += 1;
            });
        }
        std::hint::black_box(sum);
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best * 1e9 / texels.max(1) as f64, texels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harris and Stocker state eq. 1's maximum error as 0.8 %; the half-disc (d = r) is its
    /// worst case, and the approximation is exact at d → 0 and d = 2r.
    #[test]
    fn the_chord_error_is_the_published_bound() {
        let e = approximation_errors(400);
        assert!(e.chord_rel > 0.007 && e.chord_rel < 0.008, "{e:?}");
        assert!((e.chord_at - 1.0).abs() < 0.02, "{e:?}");
        // The wedge is a quarter circle of the mean side: off by at most a few % of πr².
        assert!(e.wedge_abs > 0.0 && e.wedge_abs < 0.05 * std::f64::consts::PI);
        assert!(e.texel_abs > 0.0 && e.texel_abs < 0.05, "{e:?}");
        assert_eq!(e.texel_centres, 120);
    }

    #[test]
    fn a_hair_of_at_most_one_texel_touches_one_to_four_texels() {
        let hairs = random_hairs(500);
        for mode in [CoverageMode::Approximate, CoverageMode::Exact] {
            let (_, n) = splat_cost(mode, &hairs, 1);
            assert!((500..=2000).contains(&n), "{mode:?}: {n}");
        }
    }
}
