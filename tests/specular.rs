//! The strand highlight on the machine's Vulkan device (lavapipe in CI), validation on, on the
//! patch and on a plane mesh: a synthetic volume of straight hairs lying along x under a single
//! lobe light, every pixel against the CPU's `render::specular::strand` at the point its ray
//! meets the shell; the highlight shadowed to 0 by a transfer that is 0 toward the light; and
//! a renderer built for the highlight drawing today's image without one.

mod common;

use common::with_gpu;
use furprt::fur::{DensityVolume, TangentVolume};
use furprt::light::Environment;
use furprt::mesh::Mesh;
use furprt::render::camera::Camera;
use furprt::render::specular::strand;
use furprt::render::{
    Filter, Frame, MeshFrameDesc, MeshSurface, Mode, Offscreen, OffscreenOptions, SceneView,
    Specular, Surface,
};
use furprt::scene::{Scene, Storage};
use furprt::sh::dominant::dominant;
use furprt::sh::{directions, Basis};
use furprt::transfer::Transfer;
use glam::{DMat3, DVec3, Mat4, Vec3, Vec4};

const SIZE: u32 = 48;
const ALBEDO: [f32; 3] = [0.85, 0.6, 0.36];
/// Density of the one shell (exact in f16).
const ALPHA: f32 = 0.5;
/// The patch and the plane reach far past the view.
const EXTENT: f32 = 200.0;
const SPEC: Specular = Specular {
    colour: [1.0, 0.5, 0.25],
    exponent: 200.0,
    shift: 0.1,
};
/// Straight hairs lying along x.
const TANGENT: [f32; 3] = [1.0, 0.0, 0.0];
/// The lobe light's tilt from the normal (radians, about y).
const TILT: f64 = 0.3;

fn volume() -> DensityVolume {
    DensityVolume::filled(8, 8, 1, 1.0, 1.0, ALPHA)
}

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, -20.0, 25.0),
        target: Vec3::ZERO,
        fov_deg: 60.0,
    }
}

/// A lobe `max(0, ω·a)^8` around `a` tilted 0.3 rad from the normal toward −x (so the ridge
/// where `H ⊥ T` crosses the view), projected onto two bands (4096 directions).
fn lobe_env() -> Vec<f64> {
    let env = Environment::Lobe {
        intensity: 1.0,
        sharpness: 8.0,
        rotation: DMat3::from_rotation_y(-TILT),
    };
    let dirs = directions::fibonacci_quad_symmetric(4096).unwrap();
    env.project(&Basis::new(2), &dirs)
}

/// A 2-band transfer with the same coefficients in every voxel.
fn transfer(vol: &DensityVolume, t: [f64; 4]) -> Transfer {
    Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands: 2,
        data: t.repeat(vol.voxels()),
    }
}

/// Visibility 1 in every direction: `∫ 1 · Y_00 = √(4π)`.
fn open() -> [f64; 4] {
    [(4.0 * std::f64::consts::PI).sqrt(), 0.0, 0.0, 0.0]
}

/// Visibility `(1 − ω·d)/2`: 0 toward `d`, 1 away from it. `t_00 = √(4π)/2` and
/// `t_1m = −(2π/3) Y_1m(d)` (from `ω·d = (4π/3) Σ_m Y_1m(ω) Y_1m(d)`).
fn shadowed_toward(d: DVec3) -> [f64; 4] {
    let y = Basis::new(2).eval_vec(d);
    let k = -2.0 * std::f64::consts::PI / 3.0;
    [0.5 * open()[0], k * y[1], k * y[2], k * y[3]]
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum On {
    Patch,
    Plane,
}

/// The highlight's own tests draw unfiltered (docs/filtering.md measures the filters).
const NONE: Filter = Filter::None;

/// One frame of the synthetic volume, built with `tangents` (or without), drawing `spec`, its
/// arrays filtered by `filter`.
fn shoot(
    on: On,
    mode: Mode,
    t: &Transfer,
    env: &[f64],
    tangents: Option<&TangentVolume>,
    spec: Option<Specular>,
    filter: Filter,
) -> Frame {
    let vol = volume();
    let plane = Mesh::plane(EXTENT, 4).unwrap();
    let options = OffscreenOptions {
        lod_levels: 0,
        tint: None,
        tangents,
        compressed: None,
        filter,
        ..Default::default()
    };
    let cam = camera();
    with_gpu(|ctx| {
        let surface = match on {
            On::Patch => Surface::Patch,
            // The patch's tiles: 2·EXTENT / 8 of them across the plane's UV square.
            On::Plane => Surface::Mesh(MeshSurface {
                mesh: &plane,
                uv_repeat: [2.0 * EXTENT / 8.0; 2],
                fins: false,
                smooth_extrusion: true,
                maps: Default::default(),
                dynamics: None,
            }),
        };
        let size = [SIZE, SIZE];
        let mut off =
            Offscreen::new_surface(ctx, &vol, t, Storage::F32, size, &[mode], surface, options)
                .unwrap();
        let frame = match on {
            On::Patch => {
                let mut sv = SceneView::from_scene(&Scene::default());
                sv.camera = cam;
                sv.half_extent = EXTENT;
                sv.fur_colour = ALBEDO;
                sv.skin_colour = [0.0; 3];
                sv.specular = spec;
                off.render(ctx, &sv.frame(env, mode, SIZE, SIZE), true)
            }
            On::Plane => {
                let f = MeshFrameDesc {
                    model: Mat4::IDENTITY,
                    view: cam.view(),
                    proj: cam.proj(1.0),
                    viewport: None,
                    mesh: off.mesh_buffers().unwrap(),
                    fur_height: 1.0,
                    env,
                    fur_colour: ALBEDO,
                    skin_colour: [0.0; 3],
                    mode,
                    lod: 0,
                    fins: None,
                    specular: spec,
                    frame_slot: 0,
                    dynamics: None,
                };
                off.render_mesh(ctx, &f, true)
            }
        };
        off.destroy(ctx).unwrap();
        frame.unwrap().1.unwrap()
    })
}

fn tangents() -> TangentVolume {
    let v = volume();
    TangentVolume::filled(v.width, v.height, v.shells, TANGENT)
}

/// Where pixel `(x, y)`'s ray meets the shell plane z = 1/2 (the patch's shell 0 at
/// `(0 + ½)·spacing`, the plane's at `fur_height · ½`).
fn shell_point(x: u32, y: u32) -> Vec3 {
    let cam = camera();
    let inv = cam.view_proj(1.0).inverse();
    let ndc = |p: u32| (p as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0;
    let (nx, ny) = (ndc(x), ndc(y));
    let a = inv * Vec4::new(nx, ny, 0.0, 1.0);
    let b = inv * Vec4::new(nx, ny, 1.0, 1.0);
    let (a, b) = (a.truncate() / a.w, b.truncate() / b.w);
    let s = (0.5 - a.z) / (b.z - a.z);
    a + (b - a) * s
}

/// The CPU's lobe at every pixel, for the dominant light of `env`.
fn lobes(env: &[f64]) -> Vec<f32> {
    let d = dominant(env).unwrap().direction.as_vec3();
    let eye = camera().position;
    (0..SIZE * SIZE)
        .map(|i| {
            let p = shell_point(i % SIZE, i / SIZE);
            let v = (eye - p).normalize();
            strand(Vec3::from(TANGENT), d, v, SPEC.shift, SPEC.exponent)
        })
        .collect()
}

/// The highlight's light `S = E V(d) / 4π` and the diffuse radiance `Σ e t / 4π`, for a
/// 2-band transfer `t`, in `mode` (the floor: radiance 1, `S = E / 4π` unshadowed).
fn light(env: &[f64], t: [f64; 4], mode: Mode) -> (f32, f32) {
    let l = dominant(env).unwrap();
    let inv_4pi = 1.0 / (4.0 * std::f64::consts::PI);
    if mode == Mode::Floor {
        return (1.0, (l.irradiance * inv_4pi) as f32);
    }
    let y = Basis::new(2).eval_vec(l.direction);
    let vis: f64 = y.iter().zip(t).map(|(y, t)| y * t).sum();
    let rad: f64 = env.iter().zip(t).map(|(e, t)| e * t).sum();
    (
        (rad * inv_4pi) as f32,
        (l.irradiance * vis * inv_4pi) as f32,
    )
}

/// The lobe's closed form for the dominant light: `I max(0, ω·a)^n` has `∫ env ω dω =
/// I 2π/(n + 2) a`.
#[test]
fn a_lobe_lights_the_highlight_from_its_axis() {
    let l = dominant(&lobe_env()).unwrap();
    let a = DVec3::new(-TILT.sin(), 0.0, TILT.cos());
    let e = 2.0 * std::f64::consts::PI / 10.0;
    println!(
        "lobe n = 8: E = {:.6} (closed form {e:.6}), direction off by {:.2e}",
        l.irradiance,
        (l.direction - a).length()
    );
    assert!((l.irradiance - e).abs() < 1e-3 * e, "{l:?}");
    assert!((l.direction - a).length() < 1e-3, "{l:?}");
}

/// Every pixel against `α (albedo · radiance + colour · S · strand(T, d, V))` with `V` toward
/// the eye from where the pixel's ray meets the shell: the highlight peaks where the half
/// vector is perpendicular to the strand, and sits there on the GPU.
#[test]
fn the_highlight_sits_where_the_half_vector_is_across_the_strand() {
    let env = lobe_env();
    let vol = volume();
    let t = transfer(&vol, open());
    let tv = tangents();
    let want = lobes(&env);
    let (lo, hi) = want
        .iter()
        .fold((f32::MAX, 0.0f32), |(l, h), v| (l.min(*v), h.max(*v)));
    assert!(
        hi > 0.95 && lo < 0.05,
        "the view spans the lobe: {lo}..{hi}"
    );
    // Per row: the column of the highest highlight (the ridge H ⊥ T crosses every row once).
    let peak = |v: &[f32], row: usize| {
        let r = &v[row * SIZE as usize..(row + 1) * SIZE as usize];
        (0..r.len()).max_by(|a, b| r[*a].total_cmp(&r[*b])).unwrap()
    };
    for on in [On::Patch, On::Plane] {
        for mode in Mode::ALL {
            let (rad, s) = light(&env, open(), mode);
            let img = shoot(on, mode, &t, &env, Some(&tv), Some(SPEC), NONE);
            let mut worst = 0.0f32;
            let mut seen = vec![0.0f32; want.len()];
            for (i, lobe) in want.iter().enumerate() {
                let pixel = &img.rgba[i * 4..i * 4 + 3];
                for ((g, a), c) in pixel.iter().zip(ALBEDO).zip(SPEC.colour) {
                    let e = ALPHA * (a * rad + c * s * lobe);
                    worst = worst.max((g - e).abs() / e.abs().max(1e-3));
                }
                // The highlight alone, from the red channel.
                seen[i] = (img.rgba[i * 4] / ALPHA - ALBEDO[0] * rad) / (SPEC.colour[0] * s);
            }
            let mut rows = 0;
            for row in 0..SIZE as usize {
                let (p, q) = (peak(&want, row), peak(&seen, row));
                if p == 0 || p + 1 == SIZE as usize {
                    continue; // the ridge leaves the image in this row
                }
                rows += 1;
                assert!(
                    p.abs_diff(q) <= 1,
                    "{mode:?} row {row}: the peak at {q}, the CPU's at {p}"
                );
            }
            println!(
                "{}, {mode:?}: worst relative {worst:.2e}; the highlight's peak within 1 pixel of the CPU's in {rows} rows",
                if on == On::Patch { "patch" } else { "plane" },
            );
            assert!(rows >= SIZE as usize / 2, "the ridge crosses the image");
            assert!(worst < 4e-3, "{mode:?}: {worst}");
        }
    }
}

/// A transfer whose visibility toward the dominant light is 0 shadows the highlight to 0:
/// with and without it the images agree; an open transfer's highlight is large.
#[test]
fn the_highlight_is_shadowed_where_the_light_is_blocked() {
    let env = lobe_env();
    let vol = volume();
    let d = dominant(&env).unwrap().direction;
    let tv = tangents();
    for on in [On::Patch, On::Plane] {
        for mode in [Mode::Fragment, Mode::Texture] {
            let diff = |t: [f64; 4]| {
                let t = transfer(&vol, t);
                let with = shoot(on, mode, &t, &env, Some(&tv), Some(SPEC), NONE);
                let without = shoot(on, mode, &t, &env, None, None, NONE);
                with.rgba
                    .iter()
                    .zip(&without.rgba)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, f32::max)
            };
            let (blocked, open) = (diff(shadowed_toward(d)), diff(open()));
            println!("{mode:?}: the highlight at most {blocked:.2e} blocked, {open:.2e} open");
            assert!(open > 1e-2, "{mode:?}: the open highlight shows ({open})");
            assert!(blocked < 1e-4 * open, "{mode:?}: {blocked} vs {open}");
        }
    }
}

/// Built with tangents but drawing no highlight, a renderer draws what one without them does.
#[test]
fn no_highlight_is_todays_image() {
    let env = lobe_env();
    let vol = volume();
    let t = transfer(&vol, open());
    let tv = tangents();
    for on in [On::Patch, On::Plane] {
        for mode in Mode::ALL {
            let with = shoot(on, mode, &t, &env, Some(&tv), None, NONE);
            let without = shoot(on, mode, &t, &env, None, None, NONE);
            assert!(with.rgba == without.rgba, "{mode:?}: not bit for bit");
            // Prefiltered, the lit array's level 0 is premultiplied by alpha with the
            // highlight built (shell.frag): the same image within f16 rounding.
            let p = Filter::Prefiltered;
            let with = shoot(on, mode, &t, &env, Some(&tv), None, p);
            let without = shoot(on, mode, &t, &env, None, None, p);
            let worst = with
                .rgba
                .iter()
                .zip(&without.rgba)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-3))
                .fold(0.0f32, f32::max);
            assert!(worst < 2e-3, "{on:?} {mode:?} prefiltered: {worst}");
        }
    }
    // A highlight on a renderer without tangents is refused by name.
    let err = with_gpu(|ctx| {
        let mut off =
            Offscreen::new(ctx, &vol, &t, Storage::F32, SIZE, SIZE, &[Mode::Floor]).unwrap();
        let mut sv = SceneView::from_scene(&Scene::default());
        sv.specular = Some(SPEC);
        let e = off.render(ctx, &sv.frame(&env, Mode::Floor, SIZE, SIZE), false);
        off.destroy(ctx).unwrap();
        e.unwrap_err().to_string()
    });
    assert!(err.contains("FrameDesc::specular"), "{err}");
}

/// The highlight's shadow is the visibility toward the light reconstructed from the transfer,
/// `Σ Y_i(d) t_i`; measured against the exact transmittance (`bake::transmittance`, the march
/// the transfer was baked from) over every voxel of a small default fur, for lights from
/// 20° to 90° above the skin. Printed with `--nocapture` (the table in
/// docs/fins-lod-shading.md).
#[test]
fn the_shadow_from_the_transfer_against_the_exact_transmittance() {
    use furprt::bake::transmittance::transmittance;
    use furprt::bake::{bake_cpu, BakeDesc};
    let mut scene = common::small_fur(16, 16, 16, 4);
    scene.bake.bands = 8;
    scene.bake.method = furprt::scene::BakeMethod::March;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let t = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let k = t.num_coeffs();
    let mut means = vec![];
    for bands in [2usize, 3, 5, 8] {
        let basis = Basis::new(bands);
        let (mut sum, mut worst, mut n) = (0.0f64, 0.0f64, 0usize);
        for elevation in [20.0f64, 45.0, 70.0, 90.0] {
            let (e, a) = (elevation.to_radians(), 30f64.to_radians());
            let d = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
            let y = basis.eval_vec(d);
            for s in 0..vol.shells {
                for yy in 0..vol.height {
                    for x in 0..vol.width {
                        let i = vol.index(x, yy, s);
                        let exact = transmittance(&vol, &desc.march, [x, yy, s], d);
                        let c = &t.data[i * k..i * k + bands * bands];
                        let r: f64 = y.iter().zip(c).map(|(y, c)| y * c).sum();
                        let err = (r.clamp(0.0, 1.0) - exact).abs();
                        sum += err;
                        worst = worst.max(err);
                        n += 1;
                    }
                }
            }
        }
        let mean = sum / n as f64;
        println!("{bands} bands: visibility toward the light, mean abs error {mean:.4}, worst {worst:.4} ({n} voxel-lights)");
        means.push(mean);
    }
    // More bands, a better shadow; at the default 5 bands within 0.1 on average.
    assert!(means.windows(2).all(|w| w[1] < w[0]), "{means:?}");
    assert!(means[2] < 0.1, "{means:?}");
}
