//! Opacity-preserving prefiltering of the shells (docs/filtering.md, "The prefiltered
//! shells"): the arrays whose mip chains let a minified frame equal its footprint's average,
//! and the blend a shell takes from their filtered values. CPU, f64: the reference the GPU
//! arrays are made from and tested against.
//!
//! # The identity
//! Shell `s` (of `S`, innermost 0) has opacity `α_s` and shows light `L_s`. Seen along the
//! normal, shells blended innermost first over the skin `k` give
//! `C = Σ_s L_s α_s T_{s+1} + k T_0` with the cumulative transmittance from the top down
//! `T_s = Π_{k ≥ s} (1 − α_k)`, `T_S = 1`. Every term is linear in per-texel quantities, so the
//! footprint average of `C` is `Σ_s W̄_s + k T̄_0` with `W_s = L_s α_s T_{s+1}` and bars the
//! footprint's means (a mip level's texel: the box filter of the level below). A shell blended
//! with `α′_s = 1 − T̄_s / T̄_{s+1}` and light `L′_s = W̄_s / (T̄_{s+1} − T̄_s)` reproduces it: the
//! transmittance above shell `s` is `Π_{k > s} (1 − α′_k) = Π T̄_k / T̄_{k+1} = T̄_{s+1}` (the
//! product telescopes to `T̄_{s+1} / T̄_S`), so shell `s` adds `L′_s α′_s T̄_{s+1} = W̄_s` and
//! the skin shows through `T̄_0`. Exact for any footprint where all of a pixel's shells share
//! it (views along the normal); `T_s ≤ T_{s+1}` texel by texel, so `T̄_s ≤ T̄_{s+1}` and
//! `α′_s ∈ [0, 1]`.

/// One level of a shell array: `layers` planes of `width × height` values, layer-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub layers: usize,
    pub data: Vec<f64>,
}

impl Level {
    pub fn at(&self, layer: usize, x: usize, y: usize) -> f64 {
        self.data[(layer * self.height + y) * self.width + x]
    }
}

/// A mip chain of a shell array as Vulkan sizes it: level 0 as given, each next level
/// `max(1, size / 2)` (rounding down) and each texel the area-weighted mean of the texels of
/// the level below that its square covers, down to 1×1. For even sizes that is the mean of
/// the 2×2 block below (so for power-of-two sizes level `k`'s texel is the mean of a
/// `2^k × 2^k` block); an odd row's texels are shared between two texels above by area.
#[derive(Clone, Debug, PartialEq)]
pub struct MipChain {
    pub levels: Vec<Level>,
}

/// Per texel of a row of `to` texels over one of `from`: the texels below it and their
/// weights (the fractions of its span each covers, summing to 1).
fn spans(from: usize, to: usize) -> Vec<Vec<(usize, f64)>> {
    let r = from as f64 / to as f64;
    (0..to)
        .map(|x| {
            let (a, b) = (x as f64 * r, (x + 1) as f64 * r);
            (a.floor() as usize..(b.ceil() as usize).min(from))
                .map(|i| {
                    let cover = (b.min(i as f64 + 1.0) - a.max(i as f64)) / r;
                    (i, cover)
                })
                .filter(|(_, c)| *c > 0.0)
                .collect()
        })
        .collect()
}

impl MipChain {
    pub fn new(width: usize, height: usize, layers: usize, data: Vec<f64>) -> MipChain {
        assert_eq!(data.len(), width * height * layers, "one value per texel");
        let mut levels = vec![Level {
            width,
            height,
            layers,
            data,
        }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h) = ((last.width / 2).max(1), (last.height / 2).max(1));
            let (sx, sy) = (spans(last.width, w), spans(last.height, h));
            let mut data = Vec::with_capacity(w * h * layers);
            for s in 0..layers {
                for ys in &sy {
                    for xs in &sx {
                        let mut sum = 0.0;
                        for &(j, wy) in ys {
                            for &(i, wx) in xs {
                                sum += wx * wy * last.at(s, i, j);
                            }
                        }
                        data.push(sum);
                    }
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                layers,
                data,
            });
        }
        MipChain { levels }
    }

    /// Every level's values one after another (each layer-major, then rows): the layout of
    /// an upload of the whole chain (`gpu::memory::record_levels_to_image`).
    pub fn flat(&self) -> impl Iterator<Item = f64> + '_ {
        self.levels.iter().flat_map(|l| l.data.iter().copied())
    }
}

/// The cumulative transmittance `T_s = Π_{k ≥ s} (1 − α_k)` of `opacity` (`shells` layers of
/// `plane` texels, innermost first): `shells + 1` layers, the last `T_S = 1`.
pub fn transmittance(opacity: &[f64], plane: usize, shells: usize) -> Vec<f64> {
    let mut t = vec![1.0; plane * (shells + 1)];
    for s in (0..shells).rev() {
        for p in 0..plane {
            t[s * plane + p] = t[(s + 1) * plane + p] * (1.0 - opacity[s * plane + p]);
        }
    }
    t
}

/// The cumulative transmittance of the volume as the shells show it magnified, each texel's
/// mean over its square: the opacity of each of `shells` layers of `width × height` texels
/// (innermost first) sampled bilinearly (texel centres at half-integers, wrapping: the GPU's
/// sampler), `T_s(p) = Π_{k ≥ s} (1 − α_k(p))` composed at `n × n` points of each texel and
/// averaged: `shells + 1` layers, the last 1. The level 0 of the prefiltered mip chains, so a
/// minified frame keeps the magnified frame's mean cover; the plain texel values
/// ([`transmittance`]) would be the mean of columns of constant texels, which the
/// bilinear look, blending shells across texel edges, covers more than (docs/filtering.md).
pub fn bilinear_transmittance(
    opacity: &[f64],
    [width, height, shells]: [usize; 3],
    n: usize,
) -> Vec<f64> {
    let plane = width * height;
    assert_eq!(opacity.len(), plane * shells, "one opacity per texel");
    // Per sub-point offset f in a texel: the two texels it blends (as offsets -1, 0 or 0, 1
    // from the texel) and the weight of the second.
    let taps: Vec<(isize, f64)> = (0..n)
        .map(|i| {
            let f = (i as f64 + 0.5) / n as f64 - 0.5;
            let lo = f.floor();
            (lo as isize, f - lo)
        })
        .collect();
    let wrap = |v: isize, size: usize| v.rem_euclid(size as isize) as usize;
    let mut out = vec![0.0; plane * (shells + 1)];
    let inv = 1.0 / (n * n) as f64;
    for y in 0..height {
        for x in 0..width {
            for &(oy, fy) in &taps {
                let (y0, y1) = (
                    wrap(y as isize + oy, height),
                    wrap(y as isize + oy + 1, height),
                );
                for &(ox, fx) in &taps {
                    let (x0, x1) = (
                        wrap(x as isize + ox, width),
                        wrap(x as isize + ox + 1, width),
                    );
                    let weights = [
                        (y0 * width + x0, (1.0 - fx) * (1.0 - fy)),
                        (y0 * width + x1, fx * (1.0 - fy)),
                        (y1 * width + x0, (1.0 - fx) * fy),
                        (y1 * width + x1, fx * fy),
                    ];
                    let mut t = 1.0;
                    out[shells * plane + y * width + x] += inv;
                    for s in (0..shells).rev() {
                        let a: f64 = weights
                            .iter()
                            .map(|(i, w)| w * opacity[s * plane + i])
                            .sum();
                        t *= 1.0 - a;
                        out[s * plane + y * width + x] += t * inv;
                    }
                }
            }
        }
    }
    out
}

/// The light each shell adds to the column, `W_s = L_s α_s T_{s+1}`, for `light` per voxel
/// and `t` from [`transmittance`].
pub fn weighted_light(opacity: &[f64], light: &[f64], t: &[f64], plane: usize) -> Vec<f64> {
    opacity
        .iter()
        .zip(light)
        .enumerate()
        .map(|(v, (a, l))| l * a * t[v + plane])
        .collect()
}

/// The blend of a shell from its filtered values: `(α′, L′)` for `T̄_s`, `T̄_{s+1}` and `W̄_s`.
/// A shell that lets everything through (`T̄_s = T̄_{s+1}`, within rounding) or that nothing
/// reaches (`T̄_{s+1} = 0`) draws nothing.
pub fn shell_blend(t_s: f64, t_above: f64, w_s: f64) -> (f64, f64) {
    let absorbed = t_above - t_s;
    if t_above <= 0.0 || absorbed <= 1e-12 * t_above {
        return (0.0, 0.0);
    }
    ((absorbed / t_above).clamp(0.0, 1.0), w_s / absorbed)
}

/// A column blended innermost first over `skin`: shell `s` with opacity `alpha[s]` and light
/// `light[s]`.
pub fn composite(alpha: &[f64], light: &[f64], skin: f64) -> f64 {
    alpha
        .iter()
        .zip(light)
        .fold(skin, |c, (a, l)| c * (1.0 - a) + a * l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic value in [0, 1) (an LCG), with exact 0s and 1s mixed in.
    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                match i % 11 {
                    0 => 0.0,
                    5 => 1.0,
                    _ => (s >> 11) as f64 / (1u64 << 53) as f64,
                }
            })
            .collect()
    }

    /// At every level of a power-of-two tile, the prefiltered shells' column equals the mean of
    /// the exact columns over the texel's footprint.
    #[test]
    fn the_prefiltered_column_is_the_footprints_mean_at_every_level() {
        let (w, h, shells) = (16, 8, 6);
        let plane = w * h;
        let alpha = values(plane * shells, 1);
        let light = values(plane * shells, 2)
            .iter()
            .map(|v| 3.0 * v)
            .collect::<Vec<_>>();
        let skin = 0.2;
        let t = transmittance(&alpha, plane, shells);
        let wl = weighted_light(&alpha, &light, &t, plane);
        let tc = MipChain::new(w, h, shells + 1, t);
        let wc = MipChain::new(w, h, shells, wl);
        assert_eq!(tc.levels.len(), 5); // 16×8, 8×4, 4×2, 2×1, 1×1
        let exact = |x: usize, y: usize| {
            let col = |v: &[f64]| {
                (0..shells)
                    .map(|s| v[s * plane + y * w + x])
                    .collect::<Vec<_>>()
            };
            composite(&col(&alpha), &col(&light), skin)
        };
        let mut worst = 0.0f64;
        for (k, (lt, lw)) in tc.levels.iter().zip(&wc.levels).enumerate() {
            let side = 1 << k;
            for y in 0..lt.height {
                for x in 0..lt.width {
                    let (mut a, mut l) = (vec![], vec![]);
                    for s in 0..shells {
                        let (ap, lp) =
                            shell_blend(lt.at(s, x, y), lt.at(s + 1, x, y), lw.at(s, x, y));
                        a.push(ap);
                        l.push(lp);
                    }
                    let got = composite(&a, &l, skin);
                    let (bw, bh) = (side.min(w), side.min(h));
                    let mut mean = 0.0;
                    for j in 0..bh {
                        for i in 0..bw {
                            mean += exact(x * bw + i, y * bh + j);
                        }
                    }
                    mean /= (bw * bh) as f64;
                    worst = worst.max((got - mean).abs());
                }
            }
        }
        assert!(worst < 1e-12, "worst {worst}");
    }

    /// Plain mipmapping of the opacity composes `Π (1 − ᾱ_s)`, which is not the footprint's
    /// transmittance: on columns whose hairs stand in the same texels through many shells it is
    /// far darker; the prefiltered `T̄_0` is the mean exactly.
    #[test]
    fn plain_mips_of_the_opacity_darken_where_hairs_are_columns() {
        let (w, h, shells) = (8, 8, 10);
        let plane = w * h;
        // A hair in every other texel, through every shell.
        let alpha: Vec<f64> = (0..plane * shells)
            .map(|v| if (v % plane) % 2 == 0 { 0.5 } else { 0.0 })
            .collect();
        let t = transmittance(&alpha, plane, shells);
        let mean_t0 = t[..plane].iter().sum::<f64>() / plane as f64;
        let top = MipChain::new(w, h, shells, alpha).levels.pop().unwrap();
        let plain: f64 = (0..shells).map(|s| 1.0 - top.at(s, 0, 0)).product();
        let pre = MipChain::new(w, h, shells + 1, t)
            .levels
            .pop()
            .unwrap()
            .at(0, 0, 0);
        assert!((pre - mean_t0).abs() < 1e-15);
        // Half the texels bare: the mean transmittance is above a half; 0.75^10 is not.
        assert!(mean_t0 > 0.5 && plain < 0.06, "{mean_t0} {plain}");
    }

    /// Odd sizes: each level keeps the mean of the level below (area weights sum to 1 and
    /// cover every texel equally), and a constant stays constant.
    #[test]
    fn odd_levels_share_texels_by_area_and_keep_the_mean() {
        let (w, h) = (5, 3);
        let v = values(w * h, 3);
        let mean = v.iter().sum::<f64>() / (w * h) as f64;
        let c = MipChain::new(w, h, 1, v);
        let sizes: Vec<_> = c.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(5, 3), (2, 1), (1, 1)]);
        for l in &c.levels {
            let m = l.data.iter().sum::<f64>() / l.data.len() as f64;
            assert!((m - mean).abs() < 1e-15, "{m} {mean}");
        }
        let flat = MipChain::new(w, h, 2, vec![0.25; 2 * w * h]);
        assert!(flat.flat().all(|x| (x - 0.25).abs() < 1e-15));
        assert_eq!(flat.flat().count(), 2 * (15 + 2 + 1));
    }

    /// On a volume constant across the tile the bilinear look is the texel's own column; and
    /// where opacity varies the texel means lie between the columns and never rise with depth.
    #[test]
    fn the_bilinear_transmittance_is_the_columns_where_constant_and_monotone() {
        let (w, h, shells) = (4, 4, 3);
        let flat = vec![0.25; w * h * shells];
        let t = bilinear_transmittance(&flat, [w, h, shells], 4);
        let exact = transmittance(&flat, w * h, shells);
        assert!(t.iter().zip(&exact).all(|(a, b)| (a - b).abs() < 1e-15));
        let v = values(w * h * shells, 4);
        let t = bilinear_transmittance(&v, [w, h, shells], 4);
        for s in 0..shells {
            for p in 0..w * h {
                assert!(t[s * w * h + p] <= t[(s + 1) * w * h + p] + 1e-15);
            }
        }
        // A hair in one texel: its bilinear spread covers more of the tile than the texel.
        let mut one = vec![0.0; w * h * shells];
        for s in 0..shells {
            one[s * w * h + 5] = 0.9;
        }
        let mean = |t: &[f64]| t[..w * h].iter().sum::<f64>() / (w * h) as f64;
        let columns = mean(&transmittance(&one, w * h, shells));
        let bilinear = mean(&bilinear_transmittance(&one, [w, h, shells], 8));
        assert!(bilinear < columns, "{bilinear} {columns}");
    }

    #[test]
    fn shells_that_absorb_nothing_or_that_nothing_reaches_draw_nothing() {
        assert_eq!(shell_blend(0.5, 0.5, 0.0), (0.0, 0.0));
        assert_eq!(shell_blend(0.0, 0.0, 0.0), (0.0, 0.0));
        let (a, l) = shell_blend(0.25, 1.0, 0.3);
        assert!((a - 0.75).abs() < 1e-15 && (l - 0.4).abs() < 1e-15);
        // An opaque shell: everything below is hidden.
        let (a, _) = shell_blend(0.0, 0.8, 0.4);
        assert_eq!(a, 1.0);
    }
}
