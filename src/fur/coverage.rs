//! Coverage of one texel by a hair's circular cross-section (paper §2.1).
//!
//! All lengths here are in texels; a texel `(ix, iy)` is the unit square
//! `[ix, ix+1) × [iy, iy+1)`, so an area in texel² is also the covered fraction.
//!
//! Three ways, one interface ([`splat`]):
//! * [`CoverageMode::Exact`]: the circle–rectangle intersection in closed form, any radius.
//!   The disc ∩ quadrant area `F(a, b) = |disc ∩ {x ≤ a, y ≤ b}|` is integrated analytically
//!   (chords in `y` integrated over `x`); a rectangle is `F(x1,y1) − F(x0,y1) − F(x1,y0) + F(x0,y0)`.
//! * [`CoverageMode::Approximate`]: the paper's four cases, diameter ≤ 1 texel, with the
//!   Harris–Stocker chord (eq. 1) and the quarter-circle wedge (eq. 2).
//! * [`supersampled_texel_area`]: an `n × n` point count, the independent reference for tests.
//!
//! # The paper's cases, generalised to every side
//! Pixel 1 holds the centre. With diameter ≤ 1 the circle can cross at most the nearest
//! vertical texel line and the nearest horizontal one. Crossing one gives case 2 (a chord
//! moves to the neighbour), crossing both gives case 3 (two chords, and the wedge beyond the
//! corner moves to the diagonal texel). When the circle crosses both lines but does not
//! contain the corner, the two chords do not overlap and the diagonal texel gets nothing;
//! the paper's figure does not show that sub-case, and furprt handles it so. Eq. 2 can
//! overshoot the smaller chord (neither formula is exact), so the wedge is clamped to the
//! smaller chord that contains it; every piece is then ≥ 0 and the four pieces sum to πr².
//!
//! # Singular limits
//! Eq. 1 as printed, `A = 4/3·d·m + d³/(4m)` with `m = √(d(2r−d))`, divides by zero at
//! `d → 0` and `d → 2r`. furprt writes the second term as `d^{5/2} / (4√(2r−d))`, which is
//! finite and → 0 as `d → 0`, and uses the complement `πr² − A(2r − d)` for `d > r`, so the
//! formula is only ever used on the half `d ≤ r` where `2r − d ≥ r`. `r = 0` gives 0.
//!
//! # Beyond one texel
//! The four cases assume the circle touches at most four texels. furprt refuses an
//! approximate-coverage scene whose widths exceed 1 texel (scene validation names the field);
//! [`splat`] with a wider hair in approximate mode falls back to the exact area, so the API
//! never produces a wrong answer silently.

use crate::scene::CoverageMode;
use std::f64::consts::PI;

/// `∫_{−r}^{x} √(r² − t²) dt` for `x ∈ [−r, r]` (clamped).
#[inline]
fn half_disc_primitive(r: f64, x: f64) -> f64 {
    let x = x.clamp(-r, r);
    let s = (r * r - x * x).max(0.0).sqrt();
    let u = (x / r).clamp(-1.0, 1.0);
    0.5 * (x * s + r * r * u.asin()) + 0.25 * PI * r * r
}

/// `|disc(0, r) ∩ {x ≤ a, y ≤ b}|`.
fn quadrant_area(r: f64, a: f64, b: f64) -> f64 {
    if r <= 0.0 || a <= -r || b <= -r {
        return 0.0;
    }
    let a = a.min(r);
    let s = |x: f64| half_disc_primitive(r, x);
    if b >= r {
        return 2.0 * s(a);
    }
    // For |x| < t the chord [−h, h] is cut at y = b; outside, it lies wholly below b (b > 0)
    // or wholly above it (b < 0).
    let t = (r * r - b * b).max(0.0).sqrt();
    let mut area = 0.0;
    if b > 0.0 {
        area += 2.0 * s(a.min(-t));
    }
    if a > -t {
        let hi = a.min(t);
        area += b * (hi + t) + (s(hi) - s(-t));
    }
    if a > t && b > 0.0 {
        area += 2.0 * (s(a) - s(t));
    }
    area
}

/// Exact area of the disc of radius `r` centred at `(cx, cy)` inside `[x0,x1] × [y0,y1]`.
pub fn exact_rect_area(cx: f64, cy: f64, r: f64, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
    if r <= 0.0 || x1 <= x0 || y1 <= y0 {
        return 0.0;
    }
    let (x0, x1, y0, y1) = (x0 - cx, x1 - cx, y0 - cy, y1 - cy);
    if x0 >= r || x1 <= -r || y0 >= r || y1 <= -r {
        return 0.0;
    }
    let a = quadrant_area(r, x1, y1) - quadrant_area(r, x0, y1) - quadrant_area(r, x1, y0)
        + quadrant_area(r, x0, y0);
    a.clamp(0.0, PI * r * r)
}

/// Exact area of the circular segment of height (sagitta) `d` in a circle of radius `r`:
/// `r²(θ − sin θ)/2` with the central angle `θ = 2·atan2(√(d(2r−d)), r−d)`, and a series
/// for `θ − sin θ` at small angles so thin slivers keep their relative precision.
pub fn exact_chord(r: f64, d: f64) -> f64 {
    if r <= 0.0 || d <= 0.0 {
        return 0.0;
    }
    if d >= 2.0 * r {
        return PI * r * r;
    }
    if d > r {
        return PI * r * r - exact_chord(r, 2.0 * r - d);
    }
    let m = (d * (2.0 * r - d)).sqrt();
    let th = 2.0 * m.atan2(r - d);
    let t2 = th * th;
    let th_minus_sin = if th < 1e-2 {
        th * t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
    } else {
        th - th.sin()
    };
    0.5 * r * r * th_minus_sin
}

/// Eq. 1 (Harris & Stocker): segment area `4/3·d·m + d³/(4m)`, `m = √(d(2r−d))`, in its
/// finite form (see the module note). Exact at `d = 0`, `d = 2r`; ≤ 0.8 % off at `d = r`.
pub fn chord_approx(r: f64, d: f64) -> f64 {
    if r <= 0.0 || d <= 0.0 {
        return 0.0;
    }
    if d >= 2.0 * r {
        return PI * r * r;
    }
    if d > r {
        return PI * r * r - chord_approx(r, 2.0 * r - d);
    }
    let rest = (2.0 * r - d).sqrt(); // ≥ √r > 0 here
    let m = d.sqrt() * rest;
    4.0 / 3.0 * d * m + d * d * d.sqrt() / (4.0 * rest)
}

/// Eq. 2: the wedge beyond a corner, `¼·π·((s1 + s2)/2)²` for side lengths `s1, s2`.
pub fn wedge_approx(s1: f64, s2: f64) -> f64 {
    let s = 0.5 * (s1.max(0.0) + s2.max(0.0));
    0.25 * PI * s * s
}

/// Exact area beyond a corner at offsets `(dx, dy) ≥ 0` from the centre:
/// `|disc ∩ {x > dx, y > dy}|`.
pub fn exact_wedge(r: f64, dx: f64, dy: f64) -> f64 {
    exact_rect_area(0.0, 0.0, r, dx, dy, r.max(dx), r.max(dy))
}

/// Calls `f(ix, iy, area)` for every (unwrapped) texel the disc covers with a non-zero area.
/// Indices may be negative or beyond the tile; callers wrap them.
pub fn splat(mode: CoverageMode, cx: f64, cy: f64, r: f64, mut f: impl FnMut(i64, i64, f64)) {
    if r.is_nan() || r <= 0.0 || !cx.is_finite() || !cy.is_finite() || !r.is_finite() {
        return;
    }
    match mode {
        CoverageMode::Approximate if r <= 0.5 => splat_paper(cx, cy, r, f),
        _ => {
            let (x0, x1) = ((cx - r).floor() as i64, (cx + r).floor() as i64);
            let (y0, y1) = ((cy - r).floor() as i64, (cy + r).floor() as i64);
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let (fx, fy) = (ix as f64, iy as f64);
                    let a = exact_rect_area(cx, cy, r, fx, fy, fx + 1.0, fy + 1.0);
                    if a > 0.0 {
                        f(ix, iy, a);
                    }
                }
            }
        }
    }
}

/// The paper's four cases for `r ≤ 0.5`.
fn splat_paper(cx: f64, cy: f64, r: f64, mut f: impl FnMut(i64, i64, f64)) {
    let (ix, iy) = (cx.floor(), cy.floor());
    let (fx, fy) = (cx - ix, cy - iy);
    let (ix, iy) = (ix as i64, iy as i64);
    // The nearest vertical and horizontal texel lines, their distance and the neighbour.
    let (dx, nx) = if fx < 0.5 {
        (fx, ix - 1)
    } else {
        (1.0 - fx, ix + 1)
    };
    let (dy, ny) = if fy < 0.5 {
        (fy, iy - 1)
    } else {
        (1.0 - fy, iy + 1)
    };
    let circle = PI * r * r;
    let chord_x = if dx < r { chord_approx(r, r - dx) } else { 0.0 };
    let chord_y = if dy < r { chord_approx(r, r - dy) } else { 0.0 };
    // The wedge lies inside both chords; eq. 2 can overshoot the smaller one (eq. 1 is not
    // exact either), so it is clamped to it. That keeps every piece ≥ 0 and the pieces
    // summing to πr² exactly.
    let wedge = if dx * dx + dy * dy < r * r {
        let s1 = (r * r - dx * dx).sqrt() - dy;
        let s2 = (r * r - dy * dy).sqrt() - dx;
        wedge_approx(s1, s2).min(chord_x).min(chord_y)
    } else {
        0.0
    };
    // Each chord is at most half the circle (d ≤ r) and the wedge is subtracted back, so
    // pixel 1 stays ≥ 0; the guard only catches rounding.
    f(ix, iy, (circle - (chord_x + chord_y - wedge)).max(0.0));
    if chord_x > 0.0 {
        f(nx, iy, chord_x - wedge);
    }
    if chord_y > 0.0 {
        f(ix, ny, chord_y - wedge);
    }
    if wedge > 0.0 {
        f(nx, ny, wedge);
    }
}

/// Reference: the fraction of an `n × n` grid of points (cell centres) of texel `(ix, iy)`
/// that lie inside the disc. Its error is at most the area of the band of half-width
/// `√2/(2n)` around the circle inside the texel.
pub fn supersampled_texel_area(cx: f64, cy: f64, r: f64, ix: i64, iy: i64, n: u32) -> f64 {
    let inv = 1.0 / n as f64;
    let mut inside = 0u64;
    for j in 0..n {
        let y = iy as f64 + (j as f64 + 0.5) * inv - cy;
        for i in 0..n {
            let x = ix as f64 + (i as f64 + 0.5) * inv - cx;
            if x * x + y * y < r * r {
                inside += 1;
            }
        }
    }
    inside as f64 * inv * inv
}
