//! How far a frame of the patch is from its footprint's average, at 0.5 to 8 texels per pixel
//! (docs/filtering.md): top-down, near-orthographic frames in texture and fragment mode against
//! a CPU compositing of the volume written here (f64), each pixel the mean of 8×8 rays through
//! it, each ray compositing every shell's bilinearly sampled opacity and light innermost first,
//! as the shells blend. Where a pixel covers under a texel the frame is the reference to f16
//! noise, which checks this test's own geometry; where it covers several, each pixel samples one
//! point of its footprint and the frame is noise around it. This is the measurement the
//! prefiltered shells are to bring within 3 %; today's unfiltered frame must show the noise.

mod common;

use std::f64::consts::PI;

use common::with_gpu;
use furprt::fur::DensityVolume;
use furprt::render::{Mode, Offscreen, SceneView};
use furprt::scene::{Scene, Storage};
use furprt::transfer::Transfer;

const SIZE: u32 = 64;
const SUB: usize = 8;

/// The default scene's volume at 32×32 texels (the default's layers, a quarter of the hairs),
/// white fur over black skin.
fn scene() -> Scene {
    let mut s = common::small_fur(32, 32, 16, 4);
    s.render.fur_colour = [1.0; 3];
    s.render.skin_colour = [0.0; 3];
    s
}

/// Per voxel, the colour each shell shows: rising with height from 0.3 to 1, and varying across
/// the tile, so light and opacity both matter.
fn colour(vol: &DensityVolume, v: usize) -> f64 {
    let plane = vol.width * vol.height;
    let (s, t) = (v / plane, v % plane);
    0.3 + 0.6 * s as f64 / (vol.shells - 1) as f64 + 0.1 * ((t % 7) as f64 / 6.0)
}

/// The bilinear sample (texel centres at half-integers, wrapping) of `layer` at tile
/// coordinates `(u, v)` in tiles, as the GPU's sampler reads it.
fn bilinear(vol: &DensityVolume, layer: &[f64], u: f64, v: f64) -> f64 {
    let (w, h) = (vol.width as f64, vol.height as f64);
    let (x, y) = (u * w - 0.5, v * h - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |i: f64, j: f64| {
        let i = i.rem_euclid(w) as usize;
        let j = j.rem_euclid(h) as usize;
        layer[j * vol.width + i]
    };
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
    let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// The reference image: each pixel the mean of `SUB`² vertical rays through it, each the shells
/// blended innermost first over the skin. The view is `view` world units high, centred on the
/// origin, x to the right and y up (the camera of `top_down`).
fn reference(vol: &DensityVolume, light: &[f64], view: f64) -> Vec<f64> {
    let plane = vol.width * vol.height;
    let alpha: Vec<Vec<f64>> = (0..vol.shells)
        .map(|s| (0..plane).map(|t| vol.data[s * plane + t] as f64).collect())
        .collect();
    let shown: Vec<Vec<f64>> = (0..vol.shells)
        .map(|s| {
            (0..plane)
                .map(|t| light[s * plane + t] / (4.0 * PI))
                .collect()
        })
        .collect();
    let tile = vol.texel_size * vol.width as f64;
    let px = view / SIZE as f64;
    let mut out = vec![0.0; (SIZE * SIZE) as usize];
    for j in 0..SIZE as usize {
        for i in 0..SIZE as usize {
            let mut sum = 0.0;
            for sj in 0..SUB {
                for si in 0..SUB {
                    let x = (i as f64 + (si as f64 + 0.5) / SUB as f64) * px - 0.5 * view;
                    let y = 0.5 * view - (j as f64 + (sj as f64 + 0.5) / SUB as f64) * px;
                    let (u, v) = (x / tile, y / tile);
                    let mut c = 0.0;
                    for s in 0..vol.shells {
                        let a = bilinear(vol, &alpha[s], u, v);
                        c = c * (1.0 - a) + a * bilinear(vol, &shown[s], u, v).max(0.0);
                    }
                    sum += c;
                }
            }
            out[j * SIZE as usize + i] = sum / (SUB * SUB) as f64;
        }
    }
    out
}

/// The scene seen from straight above, `view` world units high (as tests/lod.rs's `top_down`).
fn top_down(mut s: Scene, view: f64, repeat: f64) -> Scene {
    let distance = 1e6;
    s.render.repeat = repeat;
    s.camera.position = [0.0, -1e-6 * distance, distance];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.fov_deg = 2.0 * (0.5 * view / distance).atan().to_degrees();
    s
}

/// (mean bias, mean absolute difference), relative to the reference's mean.
fn compare(frame: &[f32], reference: &[f64]) -> (f64, f64) {
    let n = reference.len() as f64;
    let mean = reference.iter().sum::<f64>() / n;
    let (mut bias, mut abs) = (0.0, 0.0);
    for (p, r) in frame.iter().step_by(4).zip(reference) {
        let d = *p as f64 - r;
        bias += d;
        abs += d.abs();
    }
    (bias / n / mean, abs / n / mean)
}

#[test]
fn unfiltered_frames_match_the_footprint_when_magnified_and_are_noise_when_minified() {
    let base = scene();
    let vol = DensityVolume::from_scene(&base);
    let light: Vec<f64> = (0..vol.voxels())
        .map(|v| 4.0 * PI * colour(&vol, v))
        .collect();
    let t = Transfer::from_light(&vol, light.clone());
    let e = [1.0];
    let tile = vol.texel_size * vol.width as f64;
    let mut rows = vec![];
    with_gpu(|ctx| {
        let modes = [Mode::Texture, Mode::Fragment];
        for texels_per_pixel in [0.5, 2.0, 4.0, 8.0] {
            let view = texels_per_pixel * SIZE as f64 * vol.texel_size;
            // The patch reaches past the view.
            let repeat = (view / tile).ceil() + 2.0;
            let s = top_down(base.clone(), view, repeat);
            let sv = SceneView::from_scene(&s);
            let want = reference(&vol, &light, view);
            let mut off = Offscreen::new(ctx, &vol, &t, Storage::F32, SIZE, SIZE, &modes).unwrap();
            for mode in modes {
                let f = sv.frame(&e, mode, SIZE, SIZE);
                let frame = off.render(ctx, &f, true).unwrap().1.unwrap();
                let (bias, abs) = compare(&frame.rgba, &want);
                rows.push((texels_per_pixel, mode, bias, abs));
            }
            off.destroy(ctx).unwrap();
        }
    });
    println!(
        "texels per pixel | mode | mean bias | mean abs. difference (of the reference's mean)"
    );
    for (k, mode, bias, abs) in &rows {
        println!(
            "{k} | {mode:?} | {:+.2} % | {:.2} %",
            100.0 * bias,
            100.0 * abs
        );
    }
    for (k, mode, bias, abs) in rows {
        if k < 1.0 {
            // The geometry and the compositing are the GPU's: f16 noise only.
            assert!(
                bias.abs() < 0.015 && abs < 0.03,
                "{k} {mode:?}: {bias} {abs}"
            );
        } else if k >= 4.0 {
            // One sample per pixel of a footprint of 16 texels or more.
            assert!(abs > 0.08, "{k} {mode:?}: unfiltered, yet within {abs}");
        }
    }
}

/// The same volume on the CPU, a pixel on each texel of a mip level (footprints of 2^k × 2^k
/// texels, k = 1, 2, 3): the prefiltered shells (`fur::prefilter`) compose each footprint's
/// mean column exactly; plain mips of the opacity and light do not. Nearest texels, no
/// bilinear: this checks the identity on the real fur, not the GPU.
#[test]
fn on_the_volume_the_prefiltered_shells_are_the_footprints_mean_and_plain_mips_are_not() {
    use furprt::fur::prefilter::{composite, shell_blend, transmittance, weighted_light, MipChain};
    let vol = DensityVolume::from_scene(&scene());
    let (w, h, shells) = (vol.width, vol.height, vol.shells);
    let plane = w * h;
    let alpha: Vec<f64> = vol.data.iter().map(|a| *a as f64).collect();
    let light: Vec<f64> = (0..vol.voxels()).map(|v| colour(&vol, v)).collect();
    let t = transmittance(&alpha, plane, shells);
    let wl = weighted_light(&alpha, &light, &t, plane);
    let (tc, wc) = (
        MipChain::new(w, h, shells + 1, t),
        MipChain::new(w, h, shells, wl),
    );
    let (ac, lc) = (
        MipChain::new(w, h, shells, alpha.clone()),
        MipChain::new(w, h, shells, light.clone()),
    );
    let column = |x: usize, y: usize| {
        let col = |v: &[f64]| {
            (0..shells)
                .map(|s| v[s * plane + y * w + x])
                .collect::<Vec<_>>()
        };
        composite(&col(&alpha), &col(&light), 0.0)
    };
    for k in 1..=3 {
        let side = 1usize << k;
        let (lt, lw, la, ll) = (&tc.levels[k], &wc.levels[k], &ac.levels[k], &lc.levels[k]);
        let (mut n, mut sum, mut pre_err, mut mip_bias, mut mip_abs) = (0.0, 0.0, 0.0f64, 0.0, 0.0);
        for y in 0..lt.height {
            for x in 0..lt.width {
                let mut mean = 0.0;
                for j in 0..side {
                    for i in 0..side {
                        mean += column(x * side + i, y * side + j);
                    }
                }
                mean /= (side * side) as f64;
                let (mut a, mut l) = (vec![], vec![]);
                for s in 0..shells {
                    let (ap, lp) = shell_blend(lt.at(s, x, y), lt.at(s + 1, x, y), lw.at(s, x, y));
                    a.push(ap);
                    l.push(lp);
                }
                let pre = composite(&a, &l, 0.0);
                let (ma, ml): (Vec<f64>, Vec<f64>) = (0..shells)
                    .map(|s| (la.at(s, x, y), ll.at(s, x, y)))
                    .unzip();
                let mip = composite(&ma, &ml, 0.0);
                pre_err = pre_err.max((pre - mean).abs());
                mip_bias += mip - mean;
                mip_abs += (mip - mean).abs();
                sum += mean;
                n += 1.0;
            }
        }
        let mean = sum / n;
        println!(
            "{side}×{side} texels: prefiltered worst {pre_err:.1e}; plain mips bias {:+.2} %, mean abs. {:.2} % (of {mean:.4})",
            100.0 * mip_bias / n / mean,
            100.0 * mip_abs / n / mean
        );
        assert!(pre_err < 1e-12, "{side}: {pre_err}");
        assert!(
            (mip_bias / n / mean).abs() > 0.02,
            "{side}: plain mips are unbiased"
        );
    }
}
