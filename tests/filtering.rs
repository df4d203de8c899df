//! How far a frame of the patch is from its footprint's average (docs/filtering.md):
//! near-orthographic frames in texture and fragment mode, under each filter, against a CPU
//! compositing of the volume written here (f64). Each pixel is the mean of at least 8 × 8 rays
//! through it, and 4 × 4 a texel, each ray (unprojected through the frame's own matrices)
//! compositing every shell where it crosses the shell's plane, opacity and light sampled
//! bilinearly, innermost first, as the shells blend. Top-down at 0.5 to 8 texels per pixel the
//! prefiltered shells must be within 1.5 % bias and 3 % mean abs. difference, `none` shows the
//! noise and `mip` the overstated cover; at 30°, 60° and 80° from the normal the residual is
//! measured; and over an orbit the frame-to-frame change is held to the truth's own.

mod common;

use std::f64::consts::PI;

use common::with_gpu;
use furprt::fur::DensityVolume;
use furprt::render::{Filter, Mode, Offscreen, OffscreenOptions, SceneView, Surface};
use furprt::scene::{Scene, Storage};
use furprt::transfer::Transfer;
use glam::DVec3;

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

/// The volume as the reference composites it: per shell its opacity and the colour it shows.
struct Truth {
    vol: DensityVolume,
    alpha: Vec<Vec<f64>>,
    shown: Vec<Vec<f64>>,
}

impl Truth {
    fn new(vol: DensityVolume, light: &[f64]) -> Truth {
        let plane = vol.width * vol.height;
        let layer = |f: &dyn Fn(usize) -> f64| -> Vec<Vec<f64>> {
            (0..vol.shells)
                .map(|s| (0..plane).map(|t| f(s * plane + t)).collect())
                .collect()
        };
        let alpha = layer(&|v| vol.data[v] as f64);
        let shown = layer(&|v| (light[v] / (4.0 * PI)).max(0.0));
        Truth { vol, alpha, shown }
    }

    /// The reference image of `frame`: each pixel the mean of its rays (at least `SUB` a side
    /// and 4 a texel, from the footprint's extent on the skin), each ray the shells blended
    /// innermost first over black skin where it crosses their planes.
    fn reference(&self, cam: &furprt::scene::CameraDesc) -> Vec<f64> {
        let vol = &self.vol;
        // The camera's rays in f64 (`Camera::view`: look-at with z up; `Camera::proj`: the
        // vertical field of view, Vulkan's y down): the f32 matrices, inverted, would tilt
        // them at this distance.
        let (eye, target) = (DVec3::from(cam.position), DVec3::from(cam.target));
        let f = (target - eye).normalize();
        let r = f.cross(DVec3::Z).normalize();
        let u = r.cross(f);
        let t = (0.5 * cam.fov_deg.to_radians()).tan();
        let ray = |x: f64, y: f64| {
            let ndc = |px: f64| 2.0 * px / SIZE as f64 - 1.0;
            (eye, f + r * (ndc(x) * t) - u * (ndc(y) * t))
        };
        let on_skin = |x: f64, y: f64| {
            let (a, d) = ray(x, y);
            a - d * (a.z / d.z)
        };
        let c = 0.5 * SIZE as f64;
        let texels = |p: DVec3| p.length() / vol.texel_size;
        let centre = on_skin(c, c);
        let sub = |d: DVec3| SUB.max((4.0 * texels(d)).ceil() as usize);
        let (sx, sy) = (
            sub(on_skin(c + 1.0, c) - centre),
            sub(on_skin(c, c + 1.0) - centre),
        );
        let (tw, th) = (
            vol.texel_size * vol.width as f64,
            vol.texel_size * vol.height as f64,
        );
        let heights: Vec<f64> = (0..vol.shells)
            .map(|s| (s as f64 + 0.5) * vol.shell_spacing)
            .collect();
        let mut out = vec![0.0; (SIZE * SIZE) as usize];
        for j in 0..SIZE as usize {
            for i in 0..SIZE as usize {
                let mut sum = 0.0;
                for b in 0..sy {
                    for a in 0..sx {
                        let x = i as f64 + (a as f64 + 0.5) / sx as f64;
                        let y = j as f64 + (b as f64 + 0.5) / sy as f64;
                        let (o, d) = ray(x, y);
                        let mut col = 0.0;
                        for (s, z) in heights.iter().enumerate() {
                            let p = o + d * ((z - o.z) / d.z);
                            let (u, v) = (p.x / tw, p.y / th);
                            let al = bilinear(vol, &self.alpha[s], u, v);
                            col = col * (1.0 - al) + al * bilinear(vol, &self.shown[s], u, v);
                        }
                        sum += col;
                    }
                }
                out[j * SIZE as usize + i] = sum / (sx * sy) as f64;
            }
        }
        out
    }
}

/// The scene seen from `tilt` degrees off the normal (the camera toward −y at azimuth 0,
/// turned `azimuth` degrees about the normal), 20 views away, `texels_per_pixel` across the
/// image; the patch reaches past the view.
fn camera(
    mut s: Scene,
    vol: &DensityVolume,
    texels_per_pixel: f64,
    [tilt, azimuth]: [f64; 2],
) -> Scene {
    let view = texels_per_pixel * SIZE as f64 * vol.texel_size;
    // Far enough to be near-orthographic (the reference traces the same perspective), near
    // enough for the D32F depth test to keep the lowest shell above the skin.
    let distance = 20.0 * view;
    let tile = vol.texel_size * vol.width as f64;
    let (t, a) = (tilt.to_radians(), azimuth.to_radians());
    // Straight down, a hair off (the camera's up is +z).
    let sin_t = t.sin().max(1e-12);
    let along = view / t.cos() + 2.0 * vol.shell_spacing * vol.shells as f64 * t.tan();
    s.render.repeat = (along / tile).ceil() + 2.0;
    s.camera.position = [
        distance * sin_t * a.sin(),
        -distance * sin_t * a.cos(),
        distance * t.cos(),
    ];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.fov_deg = 2.0 * (0.5 * view / distance).atan().to_degrees();
    s
}

/// Prints one table row: `case`, the filter and mode, and the (bias, abs. difference).
fn row(case: &str, filter: Filter, mode: Mode, (bias, abs): (f64, f64)) {
    println!(
        "{case} | {filter:?} | {mode:?} | {:+.2} % | {:.2} %",
        100.0 * bias,
        100.0 * abs
    );
}

/// Two frames' 8-bit RGB against each other: the mean absolute difference (of 255) and the
/// fraction of channels more than 8 apart, as `common::golden` measures them.
fn byte_difference(a: &[f32], b: &[f32]) -> (f64, f64) {
    let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as i32;
    let diffs: Vec<i32> = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .flat_map(|(p, q)| (0..3).map(move |c| (byte(p[c]) - byte(q[c])).abs()))
        .collect();
    let n = diffs.len() as f64;
    let mean = diffs.iter().sum::<i32>() as f64 / n;
    let over = diffs.iter().filter(|d| **d > 8).count() as f64 / n;
    (mean, over)
}

/// One patch renderer of the test's volume per filter of `filters`, building `modes`, with
/// the hair tangents `tangents` where given.
fn renderers(
    ctx: &furprt::gpu::Context,
    (vol, t): (&DensityVolume, &Transfer),
    filters: &[Filter],
    modes: &[Mode],
    tangents: Option<&furprt::fur::TangentVolume>,
) -> Vec<(Filter, Offscreen)> {
    filters
        .iter()
        .map(|&filter| {
            let options = OffscreenOptions {
                filter,
                tangents,
                ..Default::default()
            };
            let size = [SIZE, SIZE];
            let off = Offscreen::new_surface(
                ctx,
                vol,
                t,
                Storage::F32,
                size,
                modes,
                Surface::Patch,
                options,
            );
            (filter, off.unwrap())
        })
        .collect()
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

/// The volume, its transfer (light per voxel from `colour`) and the reference's view of it.
fn setup() -> (Scene, Truth, Transfer) {
    let base = scene();
    let vol = DensityVolume::from_scene(&base);
    let light: Vec<f64> = (0..vol.voxels())
        .map(|v| 4.0 * PI * colour(&vol, v))
        .collect();
    let t = Transfer::from_light(&vol, light.clone());
    (base, Truth::new(vol, &light), t)
}

/// One scene's reference, and per (filter, mode) its frame (RGBA).
type Shot = (Vec<f64>, Vec<(Filter, Mode, Vec<f32>)>);

/// Each frame of `scenes` rendered under every filter of `filters` in `modes`, with its
/// reference: per scene, the reference and per (filter, mode) the frame's red channel.
fn frames(filters: &[Filter], modes: &[Mode], scenes: &[Scene]) -> Vec<Shot> {
    let (_, truth, t) = setup();
    let vol = &truth.vol;
    let mut out = vec![];
    with_gpu(|ctx| {
        let mut offs = renderers(ctx, (vol, &t), filters, modes, None);
        for s in scenes {
            let sv = SceneView::from_scene(s);
            let want = truth.reference(&s.camera);
            let mut got = vec![];
            for (filter, off) in &mut offs {
                for &mode in modes {
                    let f = sv.frame(&[1.0], mode, SIZE, SIZE);
                    let frame = off.render(ctx, &f, true).unwrap().1.unwrap();
                    got.push((*filter, mode, frame.rgba));
                }
            }
            out.push((want, got));
        }
        for (_, mut off) in offs {
            off.destroy(ctx).unwrap();
        }
    });
    out
}

/// The scene seen straight down at each of `scales` texels per pixel.
fn top_down(scales: &[f64]) -> Vec<Scene> {
    let (base, truth, _) = setup();
    scales
        .iter()
        .map(|&k| camera(base.clone(), &truth.vol, k, [0.0, 0.0]))
        .collect()
}

/// Prints each top-down frame's row (`label` before its scale) and names each that misses:
/// magnified, every filter within 1.5 % bias and 3 % difference (f16 noise); minified,
/// `prefiltered` within them, `none` noisy and `mip` too bright at 4 texels per pixel and more.
fn scale_failures(label: &str, scales: &[f64], results: &[Shot]) -> Vec<String> {
    let mut failed = vec![];
    for (k, (want, got)) in scales.iter().zip(results) {
        for (filter, mode, frame) in got {
            let (bias, abs) = compare(frame, want);
            row(&format!("{label}{k}"), *filter, *mode, (bias, abs));
            let ok = match filter {
                // Magnified: the geometry and the compositing are the GPU's; f16 noise only.
                _ if *k < 1.0 => bias.abs() < 0.015 && abs < 0.03,
                Filter::Prefiltered => bias.abs() < 0.015 && abs < 0.03,
                // One sample per pixel of a footprint of 16 texels or more.
                Filter::None if *k >= 4.0 => abs > 0.08,
                // White fur over black skin: plain mips overstate the cover, too bright.
                Filter::Mip if *k >= 4.0 => bias > 0.05,
                _ => true,
            };
            if !ok {
                failed.push(format!(
                    "{label}{k} texels per pixel, {filter:?}, {mode:?}: bias {bias:+.4}, abs {abs:.4}"
                ));
            }
        }
    }
    failed
}

/// Top-down frames of the patch against the supersampled compositing: `prefiltered` within
/// 1.5 % bias and 3 % mean abs. difference at every scale; `none` shows the noise and `mip`
/// the overstated cover (so the test can fail); magnified, every filter is the reference.
#[test]
fn prefiltered_frames_are_the_footprints_mean_at_every_scale() {
    let scales = [0.5, 2.0, 4.0, 8.0];
    let scenes = top_down(&scales);
    let modes = [Mode::Texture, Mode::Fragment];
    let results = frames(&Filter::ALL, &modes, &scenes);
    println!("texels per pixel | filter | mode | mean bias | mean abs. difference (of the reference's mean)");
    let failed = scale_failures("", &scales, &results);
    assert!(failed.is_empty(), "{failed:#?}");
}

/// At a texel per pixel and below the prefiltered frame is the unfiltered one (its level-0
/// look, `shell.frag`), within the golden tolerance (`common::golden`) on 8-bit channels.
#[test]
fn at_a_texel_per_pixel_and_below_the_prefiltered_frame_is_the_unfiltered_one() {
    let (base, truth, _) = setup();
    // At 0.5 texels per pixel the renderer draws its level-zero pipelines (the bound of
    // `shells::pipelines` is under LEVEL_ZERO_BOUND); at 0.9 and 1 the prefiltered shader,
    // whose trilinear samples read level 0 there.
    let scales = [0.5, 0.9, 1.0];
    let scenes: Vec<Scene> = scales
        .iter()
        .map(|&k| camera(base.clone(), &truth.vol, k, [0.0, 0.0]))
        .collect();
    use furprt::render::shells::pipelines::{texels_per_pixel, LEVEL_ZERO_BOUND};
    for (k, s) in scales.iter().zip(&scenes) {
        let f = SceneView::from_scene(s).frame(&[1.0], Mode::Floor, SIZE, SIZE);
        let vol = &truth.vol;
        let texel = glam::Vec2::splat(vol.texel_size as f32);
        let height = (vol.shells as f64 * vol.shell_spacing) as f32;
        let pixels = glam::Vec2::splat(SIZE as f32);
        let bound = texels_per_pixel(f.proj * f.view, pixels, f.half_extent, texel, height);
        println!("{k} texels per pixel: the bound reads {bound:.3}");
        assert_eq!(bound <= LEVEL_ZERO_BOUND, *k == 0.5, "{k}: {bound}");
    }
    let modes = [Mode::Texture, Mode::Fragment, Mode::Floor];
    let results = frames(&[Filter::None, Filter::Prefiltered], &modes, &scenes);
    for (k, (_, got)) in scales.iter().zip(&results) {
        for mode in modes {
            let of = |f: Filter| &got.iter().find(|g| g.0 == f && g.1 == mode).unwrap().2;
            let (mean, over) = byte_difference(of(Filter::None), of(Filter::Prefiltered));
            println!(
                "{k} texels per pixel, {mode:?}: mean {mean:.3} of 255, {:.3} % over 8",
                100.0 * over
            );
            assert!(
                common::golden::within_tolerance(mean, over),
                "{k} {mode:?}: {mean} {over}"
            );
        }
    }
}

/// The oblique cases, (angle, texels per pixel) at 30°, 60° and 80° and 2 and 4 texels per
/// pixel, and their scenes.
fn oblique_scenes() -> (Vec<(f64, f64)>, Vec<Scene>) {
    let (base, truth, _) = setup();
    let cases: Vec<(f64, f64)> = [30.0, 60.0, 80.0]
        .iter()
        .flat_map(|&a| [(a, 2.0), (a, 4.0)])
        .collect();
    let scenes = cases
        .iter()
        .map(|&(a, k)| camera(base.clone(), &truth.vol, k, [a, 0.0]))
        .collect();
    (cases, scenes)
}

/// Prints each oblique frame's row (`label` before its angle) and asserts that the prefiltered
/// frame is as close to the truth as the unfiltered one or closer, its bias within 1.5 %.
fn check_oblique(label: &str, cases: &[(f64, f64)], modes: &[Mode], results: &[Shot]) {
    for ((angle, k), (want, got)) in cases.iter().zip(results) {
        let mut by = std::collections::HashMap::new();
        for (filter, mode, frame) in got {
            let (bias, abs) = compare(frame, want);
            row(
                &format!("{label}{angle}° | {k}"),
                *filter,
                *mode,
                (bias, abs),
            );
            by.insert((*filter, *mode), (bias, abs));
        }
        for mode in modes {
            let (pre, none) = (
                by[&(Filter::Prefiltered, *mode)],
                by[&(Filter::None, *mode)],
            );
            let at =
                format!("{label}{angle}° at {k}, {mode:?}: prefiltered {pre:?}, none {none:?}");
            assert!(pre.1 <= none.1 && pre.0.abs() < 0.015, "{at}");
        }
    }
}

/// At 30°, 60° and 80° from the normal each shell's footprint slides by its height times
/// tan θ, so the prefiltered column is no longer exact: the residual, measured at 2 and 4
/// texels per pixel across the image (the footprint stretches by 1 / cos θ along the tilt).
/// Past a slide of one footprint the shells' alpha leans toward their own filtered opacity
/// (`shell.frag`'s decorrelation). The prefiltered frame must stay as close to the truth as
/// the unfiltered one or closer, and its bias within 1.5 %.
#[test]
fn oblique_views_keep_the_prefiltered_shells_closest() {
    let (cases, scenes) = oblique_scenes();
    let modes = [Mode::Texture, Mode::Fragment];
    let results = frames(&Filter::ALL, &modes, &scenes);
    println!("angle | texels per pixel | filter | mode | mean bias | mean abs. difference");
    check_oblique("", &cases, &modes, &results);
}

/// An orbit of 16 frames at 4 texels per pixel, 20° off the normal: the mean change of a
/// pixel from frame to frame, against the reference's own. Prefiltered, within 1.5 × the
/// truth's; unfiltered, the shimmer, well over it.
#[test]
fn an_orbit_changes_the_prefiltered_frame_as_little_as_the_truth() {
    let (base, truth, _) = setup();
    let scenes: Vec<Scene> = (0..16)
        .map(|i| camera(base.clone(), &truth.vol, 4.0, [20.0, 1.5 * i as f64]))
        .collect();
    let modes = [Mode::Texture];
    let filters = [Filter::None, Filter::Prefiltered];
    let results = frames(&filters, &modes, &scenes);
    let mean = results[0].0.iter().sum::<f64>() / results[0].0.len() as f64;
    let change = |a: &dyn Fn(usize) -> f64, b: &dyn Fn(usize) -> f64| {
        (0..(SIZE * SIZE) as usize)
            .map(|p| (a(p) - b(p)).abs())
            .sum::<f64>()
            / (SIZE * SIZE) as f64
            / mean
    };
    let pairs = results.len() - 1;
    let truth_change: f64 = results
        .windows(2)
        .map(|w| change(&|p| w[1].0[p], &|p| w[0].0[p]))
        .sum::<f64>()
        / pairs as f64;
    let of = |filter: Filter| {
        results
            .windows(2)
            .map(|w| {
                let pick = |r: &Shot| r.1.iter().find(|g| g.0 == filter).unwrap().2.clone();
                let (a, b) = (pick(&w[1]), pick(&w[0]));
                change(&|p| a[4 * p] as f64, &|p| b[4 * p] as f64)
            })
            .sum::<f64>()
            / pairs as f64
    };
    let (none, pre) = (of(Filter::None), of(Filter::Prefiltered));
    println!(
        "mean change a frame (of the mean): truth {:.2} %, none {:.2} % ({:.2}×), prefiltered {:.2} % ({:.2}×)",
        100.0 * truth_change,
        100.0 * none,
        none / truth_change,
        100.0 * pre,
        pre / truth_change
    );
    assert!(
        pre <= 1.5 * truth_change,
        "prefiltered {pre} against {truth_change}"
    );
    assert!(
        none > 1.5 * truth_change,
        "unfiltered {none}, yet as steady as {truth_change}"
    );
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

/// With the highlight, a prefiltered renderer's frame at 0.5 texels per pixel (under
/// LEVEL_ZERO_BOUND) is drawn by its level-zero pipelines over its own unfiltered lit array:
/// the unfiltered frame bit for bit. At 0.9 (above the bound, as
/// `at_a_texel_per_pixel_and_below_the_prefiltered_frame_is_the_unfiltered_one` asserts) the
/// prefiltered shader draws, the highlight's light from its lit array's level 0, which holds
/// the shell's own light unweighted: within the golden tolerance of the unfiltered frame.
#[test]
fn with_the_highlight_a_level_zero_frame_is_the_unfiltered_one() {
    use furprt::fur::TangentVolume;
    use furprt::render::Specular;
    let (base, truth, t) = setup();
    let vol = &truth.vol;
    let tangents = TangentVolume::filled(vol.width, vol.height, vol.shells, [0.8, 0.0, 0.6]);
    let spec = Specular {
        colour: [1.0, 0.5, 0.25],
        exponent: 40.0,
        shift: 0.1,
    };
    let modes = [Mode::Texture, Mode::Fragment, Mode::Floor];
    with_gpu(|ctx| {
        let filters = [Filter::None, Filter::Prefiltered];
        let mut offs = renderers(ctx, (vol, &t), &filters, &modes, Some(&tangents));
        for (k, equal) in [(0.5, true), (0.9, false)] {
            // `equal`: bit for bit; otherwise within the golden tolerance.
            let mut sv = SceneView::from_scene(&camera(base.clone(), vol, k, [0.0, 0.0]));
            sv.specular = Some(spec);
            for mode in modes {
                let f = sv.frame(&[1.0], mode, SIZE, SIZE);
                let [none, pre] =
                    [0, 1].map(|i| offs[i].1.render(ctx, &f, true).unwrap().1.unwrap().rgba);
                let (mean, over) = byte_difference(&none, &pre);
                println!("{k} texels per pixel, {mode:?}, the highlight: mean {mean:.3} of 255, bit for bit {}", none == pre);
                if equal {
                    assert!(none == pre, "{k} {mode:?}: {mean} of 255, {over} over 8");
                }
                assert!(
                    common::golden::within_tolerance(mean, over),
                    "{k} {mode:?}: {mean} of 255, {over} over 8"
                );
            }
        }
        for (_, mut off) in offs {
            off.destroy(ctx).unwrap();
        }
    });
}

/// Each frame of `scenes` on the mesh of the patch's plane (`Mesh::patch_plane`, the patch's
/// tile at UV × repeat; an even repeat, so the lit atlas is UV0 itself), drawn by the mesh
/// renderer under every filter of `filters` in `modes`, with its reference: per scene, the
/// reference and per (filter, mode) the frame.
fn mesh_frames(filters: &[Filter], modes: &[Mode], scenes: &[Scene]) -> Vec<Shot> {
    mesh_frames_with(filters, modes, scenes, false)
}

/// [`mesh_frames`], with `every` every frame drawn by the filter's shells
/// (`OffscreenOptions::filter_every_frame`).
fn mesh_frames_with(
    filters: &[Filter],
    modes: &[Mode],
    scenes: &[Scene],
    every: bool,
) -> Vec<Shot> {
    use furprt::mesh::Mesh;
    use furprt::render::{MeshFrameDesc, MeshSurface};
    let (_, truth, t) = setup();
    let vol = &truth.vol;
    let mut out = vec![];
    with_gpu(|ctx| {
        for s in scenes {
            let mut s = s.clone();
            s.render.repeat += s.render.repeat % 2.0;
            let sv = SceneView::from_scene(&s);
            let r = s.render.repeat as f32;
            let plane = Mesh::patch_plane(sv.half_extent, 8, r).unwrap();
            let want = truth.reference(&s.camera);
            let mut got = vec![];
            for &filter in filters {
                let surface = Surface::Mesh(MeshSurface {
                    mesh: &plane,
                    uv_repeat: [r, r],
                    fins: false,
                    smooth_extrusion: true,
                    maps: Default::default(),
                    dynamics: None,
                });
                let options = OffscreenOptions {
                    filter,
                    filter_every_frame: every,
                    ..Default::default()
                };
                let size = [SIZE, SIZE];
                let mut off = Offscreen::new_surface(
                    ctx,
                    vol,
                    &t,
                    Storage::F32,
                    size,
                    modes,
                    surface,
                    options,
                )
                .unwrap();
                for &mode in modes {
                    let frame = MeshFrameDesc {
                        model: glam::Mat4::IDENTITY,
                        view: sv.camera.view(),
                        proj: sv.camera.proj(1.0),
                        viewport: None,
                        mesh: off.mesh_buffers().unwrap(),
                        fur_height: s.fur_height() as f32,
                        env: &[1.0],
                        fur_colour: sv.fur_colour,
                        skin_colour: sv.skin_colour,
                        mode,
                        lod: 0,
                        fins: None,
                        specular: None,
                        frame_slot: 0,
                        dynamics: None,
                    };
                    let mut f = off.render_mesh(ctx, &frame, true).unwrap().1.unwrap();
                    // Whether the renderer drew its level-zero shells, in the frame's last
                    // texel's alpha (the frames are opaque: the skin is).
                    let zero = off
                        .surface()
                        .and_then(|s| s.mesh())
                        .unwrap()
                        .0
                        .level_zero(0);
                    let last = f.rgba.len() - 1;
                    f.rgba[last] = if zero { 2.0 } else { 1.0 };
                    got.push((filter, mode, f.rgba));
                }
                off.destroy(ctx).unwrap();
            }
            out.push((want, got));
        }
    });
    out
}

/// The mesh renderer on the plane, top-down, against the same supersampled compositing as
/// the patch: the prefiltered mesh shells within the patch's bounds at every scale, `none`
/// the noise and `mip` the overstated cover.
#[test]
fn on_a_plane_mesh_prefiltered_frames_are_the_footprints_mean_at_every_scale() {
    let scales = [0.5, 2.0, 4.0, 8.0];
    let scenes = top_down(&scales);
    let modes = [Mode::Texture, Mode::Fragment];
    let results = mesh_frames(&Filter::ALL, &modes, &scenes);
    println!("mesh: texels per pixel | filter | mode | mean bias | mean abs. difference");
    let failed = scale_failures("mesh ", &scales, &results);
    assert!(failed.is_empty(), "{failed:#?}");
}

/// The mesh renderer on the plane at 30°, 60° and 80° from the normal: its lean
/// (`mesh_shade.glsl`, from the pixel's width and the angle to the interpolated normal)
/// keeps the prefiltered frame as close to the truth as the unfiltered one or closer, bias
/// within 1.5 %, as the patch's does.
#[test]
fn on_a_plane_mesh_oblique_views_keep_the_prefiltered_shells_closest() {
    let (cases, scenes) = oblique_scenes();
    let modes = [Mode::Texture, Mode::Fragment];
    let results = mesh_frames(&Filter::ALL, &modes, &scenes);
    println!("mesh: angle | texels per pixel | filter | mode | mean bias | mean abs. difference");
    check_oblique("mesh ", &cases, &modes, &results);
}

/// On the plane mesh at a texel per pixel and below, the prefiltered frame is the unfiltered
/// one: at 0.5 texels per pixel the mesh's bound (`MeshFootprint`) is under
/// `LEVEL_ZERO_BOUND` and the level-zero shells draw the `none` frame bit for bit; at 0.9 and
/// 1 the prefiltered shells draw, within the golden tolerance of it.
#[test]
fn on_a_plane_mesh_at_a_texel_per_pixel_and_below_the_prefiltered_frame_is_the_unfiltered_one() {
    let scales = [0.5, 0.9, 1.0];
    let scenes = top_down(&scales);
    let modes = [Mode::Texture, Mode::Fragment, Mode::Floor];
    let results = mesh_frames(&[Filter::None, Filter::Prefiltered], &modes, &scenes);
    // Asked to, the renderer draws even the magnified frame with its prefiltered shells.
    let forced = mesh_frames_with(&[Filter::Prefiltered], &modes, &scenes[..1], true);
    for (_, _, f) in &forced[0].1 {
        assert_eq!(
            f[f.len() - 1],
            1.0,
            "filter_every_frame drew a level-zero frame"
        );
    }
    for (k, (_, got)) in scales.iter().zip(&results) {
        for mode in modes {
            let of = |f: Filter| &got.iter().find(|g| g.0 == f && g.1 == mode).unwrap().2;
            let (none, pre) = (of(Filter::None), of(Filter::Prefiltered));
            let zero = pre[pre.len() - 1] == 2.0;
            let rgb = |f: &[f32]| f[..f.len() - 4].to_vec();
            let (mean, over) = byte_difference(&rgb(none), &rgb(pre));
            let same = rgb(none) == rgb(pre);
            println!(
                "mesh, {k} texels per pixel, {mode:?}: level zero {zero}, bit for bit {same}, mean {mean:.3} of 255, {:.3} % over 8",
                100.0 * over
            );
            assert_eq!(zero, *k == 0.5, "{k} {mode:?}");
            assert!(
                same || !zero,
                "{k} {mode:?}: the level-zero frame is the none frame"
            );
            assert!(
                common::golden::within_tolerance(mean, over),
                "{k} {mode:?}: {mean} {over}"
            );
        }
    }
}

/// At 0.5 texels per pixel the patch's renderer draws its level-zero pipelines; asked to
/// (`OffscreenOptions::filter_every_frame`), it draws the prefiltered ones, whose frame is the
/// unfiltered one within the golden tolerance, in every mode.
#[test]
fn asked_to_the_patch_draws_a_magnified_frame_with_its_prefiltered_shells() {
    let (_, truth, t) = setup();
    let s = &top_down(&[0.5])[0];
    let sv = SceneView::from_scene(s);
    with_gpu(|ctx| {
        for mode in Mode::ALL {
            let mut got = vec![];
            for every in [false, true] {
                let options = OffscreenOptions {
                    filter_every_frame: every,
                    ..Default::default()
                };
                let size = [SIZE, SIZE];
                let mut off = Offscreen::new_surface(
                    ctx,
                    &truth.vol,
                    &t,
                    Storage::F32,
                    size,
                    &[mode],
                    Surface::Patch,
                    options,
                )
                .unwrap();
                let f = sv.frame(&[1.0], mode, SIZE, SIZE);
                let frame = off.render(ctx, &f, true).unwrap().1.unwrap();
                let zero = off.surface().and_then(|s| s.patch()).unwrap().level_zero(0);
                assert_eq!(zero, !every, "{mode:?}, filter_every_frame {every}");
                got.push(frame.rgba);
                off.destroy(ctx).unwrap();
            }
            let (mean, over) = byte_difference(&got[0], &got[1]);
            println!("{mode:?}: level zero against prefiltered at 0.5 texels per pixel: mean {mean:.3} of 255");
            assert!(
                common::golden::within_tolerance(mean, over),
                "{mode:?}: {mean} {over}"
            );
        }
    });
}
