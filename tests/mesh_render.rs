//! Fur over meshes on the machine's Vulkan device (lavapipe in CI), validation on, against
//! independent answers: the GPU rotation pass against the Rust reference (`sh::rotation`),
//! each facet's pixel against the CPU's light in that facet's frame, the plane against the
//! patch renderer, the torus lit from either side, and rotation invariance.

mod common;

use common::{with_gpu, Xs};
use furprt::bake::{bake_cpu, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::light::Environment;
use furprt::mesh::Mesh;
use furprt::render::{Camera, Frame, MeshFrameDesc, MeshSurface, Mode, Offscreen, SceneView};
use furprt::scene::{Scene, Storage};
use furprt::sh::rotation::Rotation;
use furprt::sh::Basis;
use glam::{DMat3, DVec3, Mat3, Mat4, Vec2, Vec3, Vec4};

const W: u32 = 160;
const H: u32 = 128;

/// A 1×1-texel, one-shell tile: its transfer is the same everywhere, so a flat facet's light
/// is one number, `Σ e_local,i t_i`.
fn one_texel_scene(bands: u32) -> Scene {
    let text = format!(
        "[volume]\nwidth = 1\nheight = 1\nshells = 1\n[bake]\nbands = {bands}\ndirections = 256\n\
         storage = \"f32\"\n[[layers]]\ncount = 6\nbase_width = [1.0, 1.0]\nlength = [1.0, 1.0]\n"
    );
    Scene::from_toml(&text, "one texel").unwrap()
}

fn baked(scene: &Scene) -> (DensityVolume, Transfer) {
    let vol = DensityVolume::from_scene(scene);
    let t = bake_cpu(&vol, &BakeDesc::from_scene(scene).unwrap(), &|_| {}).unwrap();
    (vol, t)
}

fn env_coeffs(scene: &Scene, env: &Environment) -> Vec<f64> {
    let desc = BakeDesc::from_scene(scene).unwrap();
    env.project(&Basis::new(desc.bands), &desc.directions)
}

/// A lobe from `dir` (sharpness 4) over a constant: light from everywhere, more from `dir`.
fn lobe_plus_constant(scene: &Scene, dir: DVec3) -> Vec<f64> {
    let rot = DMat3::from_quat(glam::DQuat::from_rotation_arc(DVec3::Z, dir.normalize()));
    let lobe = Environment::Lobe {
        intensity: 3.0,
        sharpness: 4.0,
        rotation: rot,
    };
    let mut e = env_coeffs(scene, &lobe);
    e[0] += env_coeffs(scene, &Environment::Constant(0.5))[0];
    e
}

/// `n × n` separate unit quads two units apart in z = 0, each with its own frame: the normal
/// tilted up to 45° from +z, the tangent turned at random about it, every other one mirrored
/// (handedness −1). All four corners of a quad share its frame.
fn facets(n: u32, rng: &mut Xs) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..n {
        for i in 0..n {
            let centre = Vec3::new(
                2.0 * (i as f32 - (n - 1) as f32 / 2.0),
                2.0 * (j as f32 - (n - 1) as f32 / 2.0),
                0.0,
            );
            let tilt = rng.range(0.0, 0.8) as f32;
            let az = rng.range(0.0, std::f64::consts::TAU) as f32;
            let normal = Vec3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
            let spin = rng.range(0.0, std::f64::consts::TAU) as f32;
            let t0 = normal.any_orthonormal_vector();
            let t = Mat3::from_axis_angle(normal, spin) * t0;
            let w = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
            let b = normal.cross(t);
            let base = m.positions.len() as u32;
            for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                // The quad lies in its own tangent plane; (t, b) is counter-clockwise seen
                // from the normal, so the winding is right for either handedness.
                m.positions
                    .push(centre + t * (du - 0.5) * 0.8 + b * (dv - 0.5) * 0.8);
                m.normals.push(normal);
                m.tangents.push(t.extend(w));
                m.uvs.push(Vec2::new(du, dv));
            }
            m.indices.extend([0, 1, 3, 0, 3, 2].map(|k| base + k));
        }
    }
    m.validate("facets").unwrap();
    m
}

/// The rotation a vertex's frame gives, as `mesh_rotate.comp` builds it: the frame taken to
/// the world by `model` (normals by its inverse transpose, the tangent made orthogonal), the
/// handedness times the model's, and `R = [T B N]ᵀ`.
fn frame_rotation(model: Mat4, n: Vec3, t: Vec4) -> DMat3 {
    let lin = Mat3::from_mat4(model).as_dmat3();
    let n = (lin.inverse().transpose() * n.as_dvec3()).normalize();
    let tw = lin * t.truncate().as_dvec3();
    let tw = (tw - n * n.dot(tw)).normalize();
    let sign = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
    let w = sign(t.w as f64) * sign(lin.determinant());
    DMat3::from_cols(tw, w * n.cross(tw), n).transpose()
}

fn on(mesh: &Mesh, uv_repeat: [f32; 2]) -> MeshSurface<'_> {
    MeshSurface {
        mesh,
        uv_repeat,
        fins: false,
        smooth_extrusion: true,
        maps: Default::default(),
        dynamics: None,
    }
}

fn top_camera(height: f32) -> (Mat4, Mat4) {
    let cam = Camera {
        position: Vec3::new(0.0, -0.001, height),
        target: Vec3::ZERO,
        fov_deg: 40.0,
    };
    (cam.view(), cam.proj(W as f32 / H as f32))
}

struct MeshShot<'a> {
    model: Mat4,
    view: Mat4,
    proj: Mat4,
    env: &'a [f64],
    fur_height: f32,
    mode: Mode,
}

/// Albedo (1, 0.8, 0.6) over a skin of 0.1.
fn shoot(ctx: &furprt::gpu::Context, off: &mut Offscreen, s: &MeshShot<'_>) -> Frame {
    shoot_in(ctx, off, s, [[1.0, 0.8, 0.6], [0.1; 3]])
}

fn shoot_in(
    ctx: &furprt::gpu::Context,
    off: &mut Offscreen,
    s: &MeshShot<'_>,
    [fur_colour, skin_colour]: [[f32; 3]; 2],
) -> Frame {
    let frame = MeshFrameDesc {
        model: s.model,
        view: s.view,
        proj: s.proj,
        viewport: None,
        mesh: off.mesh_buffers().unwrap(),
        fur_height: s.fur_height,
        env: s.env,
        fur_colour,
        skin_colour,
        mode: s.mode,
        lod: 0,
        fins: None,
        specular: None,
        frame_slot: 0,
        dynamics: None,
    };
    off.render_mesh(ctx, &frame, true).unwrap().1.unwrap()
}

/// The GPU rotation pass (`shaders/include/sh_rotate.glsl`) against the Rust reference, bands
/// 1–8, on a torus and on facets of either handedness, under a turned, scaled and mirrored
/// model matrix: every vertex's rotated light to 1e-5 of the coefficients' magnitude.
#[test]
fn the_gpu_rotation_pass_matches_the_rust_reference() {
    let mut rng = Xs(0x2545_f491_4f6c_dd1d);
    for mesh in [Mesh::torus(1.0, 0.4, 12, 6).unwrap(), facets(3, &mut rng)] {
        rotation_pass_matches(&mesh, &mut rng);
    }
}

fn rotation_pass_matches(mesh: &Mesh, rng: &mut Xs) {
    let models = [
        Mat4::IDENTITY,
        Mat4::from_rotation_translation(
            glam::Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 1.1),
            Vec3::new(0.5, 0.0, -2.0),
        ) * Mat4::from_scale(Vec3::new(1.0, 2.0, 0.5)),
        Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
    ];
    let mut worst = 0.0f64;
    with_gpu(|ctx| {
        for bands in 1..=8usize {
            let k = bands * bands;
            let vol = DensityVolume::from_scene(&one_texel_scene(1));
            let t = Transfer {
                width: 1,
                height: 1,
                shells: 1,
                bands,
                data: vec![0.0; k],
            };
            let mut off = Offscreen::new_mesh(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [8, 8],
                &[Mode::Fragment],
                on(mesh, [1.0, 1.0]),
            )
            .unwrap();
            for model in models {
                let env: Vec<f64> = (0..k).map(|_| rng.range(-1.0, 1.0)).collect();
                let (view, proj) = top_camera(5.0);
                let shot = MeshShot {
                    model,
                    view,
                    proj,
                    env: &env,
                    fur_height: 0.1,
                    mode: Mode::Fragment,
                };
                shoot(ctx, &mut off, &shot);
                let got = off.rotated_light(ctx).unwrap();
                let per = k.div_ceil(4) * 4;
                let scale: f64 = env.iter().map(|e| e.abs()).sum();
                for v in 0..mesh.vertex_count() {
                    let r = frame_rotation(model, mesh.normals[v], mesh.tangents[v]);
                    let want = Rotation::new(r, bands).apply(&env);
                    for i in 0..per {
                        let w = want.get(i).copied().unwrap_or(0.0);
                        let err = (got[v * per + i] as f64 - w).abs() / scale;
                        worst = worst.max(err);
                        assert!(
                            err < 1e-5,
                            "{bands} bands, vertex {v}, coefficient {i}: {} vs {w}",
                            got[v * per + i]
                        );
                    }
                }
            }
            off.destroy(ctx).unwrap();
        }
    });
    eprintln!("GLSL against Rust rotation: worst {worst:e} of the coefficients' sum of magnitudes");
}

/// Through the whole mesh path, bands 1, 3, 5 and 8: a flat facet on a one-texel tile has one
/// light, the CPU's `Σ (R e)_i t_i` in its frame, so the pixel at its centre is
/// `α·albedo·L/4π + (1 − α)·skin`, for facets tilted and turned every way, half of them
/// mirrored. A baked one-texel tile is uniform sideways, so its transfer cannot tell a
/// facet's tangent or handedness; the transfer here is random in every coefficient (on a
/// large constant term, so the light stays positive), and it can.
#[test]
fn every_facet_shows_the_cpu_light_in_its_own_frame() {
    let mut rng = Xs(0x9e37_79b9_7f4a_7c15);
    let mesh = facets(4, &mut rng);
    let (view, proj) = top_camera(14.0);
    let view_proj = proj * view;
    let fur_height = 0.05f32;
    for bands in [1u32, 3, 5, 8] {
        let scene = one_texel_scene(bands);
        let vol = DensityVolume::from_scene(&scene);
        let k = (bands * bands) as usize;
        let mut data: Vec<f64> = (0..k).map(|_| rng.range(-0.4, 0.4)).collect();
        data[0] = 3.0;
        let t = Transfer {
            width: 1,
            height: 1,
            shells: 1,
            bands: bands as usize,
            data,
        };
        let alpha = half::f16::from_f64(vol.data[0] as f64).to_f32();
        assert!(alpha > 0.2, "the texel holds fur: {alpha}");
        let env = lobe_plus_constant(&scene, DVec3::new(0.4, -0.3, 0.9));
        let frame = with_gpu(|ctx| {
            let mut off = Offscreen::new_mesh(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [W, H],
                &[Mode::Fragment],
                on(&mesh, [1.0, 1.0]),
            )
            .unwrap();
            let shot = MeshShot {
                model: Mat4::IDENTITY,
                view,
                proj,
                env: &env,
                fur_height,
                mode: Mode::Fragment,
            };
            let f = shoot(ctx, &mut off, &shot);
            off.destroy(ctx).unwrap();
            f
        });
        let mut worst = 0.0f32;
        for q in 0..16 {
            let v = q * 4;
            let centre = (mesh.positions[v] + mesh.positions[v + 3]) * 0.5
                + mesh.normals[v] * fur_height * 0.5;
            let clip = view_proj * centre.extend(1.0);
            let px = ((clip.x / clip.w * 0.5 + 0.5) * W as f32) as usize;
            let py = ((clip.y / clip.w * 0.5 + 0.5) * H as f32) as usize;
            let r = frame_rotation(Mat4::IDENTITY, mesh.normals[v], mesh.tangents[v]);
            let local = Rotation::new(r, bands as usize).apply(&env);
            let light: f64 = local.iter().zip(t.voxel(0)).map(|(e, t)| e * t).sum();
            let radiance = (light / (4.0 * std::f64::consts::PI)).max(0.0) as f32;
            for (c, (albedo, skin)) in [(1.0f32, 0.1f32), (0.8, 0.1), (0.6, 0.1)]
                .iter()
                .enumerate()
            {
                let want = alpha * albedo * radiance + (1.0 - alpha) * skin;
                let got = frame.rgba[(py * W as usize + px) * 4 + c];
                let err = (got - want).abs() / want.max(1e-3);
                worst = worst.max(err);
                assert!(
                    err < 4e-3,
                    "{bands} bands, facet {q}, channel {c}: {got} vs {want}"
                );
            }
        }
        eprintln!("{bands} bands: worst relative pixel error {worst:e} over 16 facets");
    }
}

/// The render tests' small scene (32×32×12, 4 bands, 128 directions).
fn small_scene() -> Scene {
    let text = "[volume]\nwidth = 32\nheight = 32\nshells = 12\n[bake]\nbands = 4\ndirections = 128\n\
         [render]\nrepeat = 2.0\n[camera]\nposition = [0.0, -60.0, 45.0]\ntarget = [0.0, -8.0, 0.0]\n\
         [[layers]]\ncount = 1200\nbase_width = [0.3, 0.5]\nlength = [0.2, 0.5]\n\
         [[layers]]\ncount = 500\nbase_width = [0.7, 1.2]\nlength = [0.6, 1.0]\ntip_width = 0.2\n";
    Scene::from_toml(text, "small").unwrap()
}

fn mean_abs_diff(a: &Frame, b: &Frame) -> f32 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| (x - y).abs())
        .sum::<f32>()
        / a.rgba.len() as f32
}

fn max_abs_diff(a: &Frame, b: &Frame) -> f32 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// The `plane` mesh (identity frames, the patch's extent, UV·repeat = the patch's tiles:
/// `Mesh::patch_plane`) draws the patch renderer's image in every mode, to f16 noise: the same
/// shells at the same heights, the same tile coordinates, the same light (the lit atlas's
/// texels are the lit array's, repeated), under `none` and under `prefiltered` alike (the
/// patch's level-zero frame against the mesh's prefiltered shells, whose trilinear samples
/// read level 0 at this magnified view). With an odd repeat (3, the default scene's) the
/// square's own UVs start half a tile off the patch's tile origin: `Mesh::plane` then draws
/// another image, which shows the comparison can fail.
#[test]
fn the_plane_mesh_draws_the_patch() {
    let cases = [(2.0, true), (3.0, true), (3.0, false)];
    let filters = [
        furprt::render::Filter::None,
        furprt::render::Filter::Prefiltered,
    ];
    for ((repeat, patch_plane), filter) in cases.into_iter().flat_map(|c| filters.map(|f| (c, f))) {
        let mut scene = small_scene();
        scene.render.repeat = repeat;
        let (vol, t) = baked(&scene);
        let env = env_coeffs(
            &scene,
            &Environment::from_desc(&scene.environment, None).unwrap(),
        );
        let sv = SceneView::from_scene(&scene);
        let r = repeat as f32;
        let plane = if patch_plane {
            Mesh::patch_plane(sv.half_extent, 8, r).unwrap()
        } else {
            Mesh::plane(sv.half_extent, 8).unwrap()
        };
        let modes = [Mode::Fragment, Mode::Texture, Mode::Floor];
        let (patch, mesh) = with_gpu(|ctx| {
            // Both renderers under the same filter.
            let options = furprt::render::OffscreenOptions {
                filter,
                ..Default::default()
            };
            let size = [W, H];
            let surface = furprt::render::Surface::Patch;
            let storage = scene.bake.storage;
            let mut off =
                Offscreen::new_surface(ctx, &vol, &t, storage, size, &modes, surface, options)
                    .unwrap();
            let patch: Vec<Frame> = modes
                .iter()
                .map(|m| {
                    off.render(ctx, &sv.frame(&env, *m, W, H), true)
                        .unwrap()
                        .1
                        .unwrap()
                })
                .collect();
            off.destroy(ctx).unwrap();
            let surface = furprt::render::Surface::Mesh(on(&plane, [r, r]));
            let mut off =
                Offscreen::new_surface(ctx, &vol, &t, storage, size, &modes, surface, options)
                    .unwrap();
            let mesh: Vec<Frame> = modes
                .iter()
                .map(|m| {
                    let shot = MeshShot {
                        model: Mat4::IDENTITY,
                        view: sv.camera.view(),
                        proj: sv.camera.proj(W as f32 / H as f32),
                        env: &env,
                        fur_height: scene.fur_height() as f32,
                        mode: *m,
                    };
                    shoot_in(ctx, &mut off, &shot, [sv.fur_colour, sv.skin_colour])
                })
                .collect();
            off.destroy(ctx).unwrap();
            (patch, mesh)
        });
        for ((p, m), mode) in patch.iter().zip(&mesh).zip(modes) {
            let scale = p.rgba.iter().fold(0.0f32, |a, b| a.max(*b));
            let (max, mean) = (max_abs_diff(p, m), mean_abs_diff(p, m));
            let which = if patch_plane { "patch_plane" } else { "plane" };
            eprintln!(
                "repeat {repeat}, {which}, {filter:?}, {mode:?}: against the patch, max {max:e}, mean {mean:e} of {scale}"
            );
            assert!(scale > 0.05, "the image is lit");
            let same = mean < 1e-4 * scale && max < 2f32.powi(-8) * scale;
            assert_eq!(
                same, patch_plane,
                "repeat {repeat}, {which}, {mode:?}: max {max}, mean {mean}"
            );
        }
    }
}

/// The torus with fur, seen from above, under `env`, with `model`, `view` and `proj`.
fn torus_shots(mode: Mode, env: &[Vec<f64>], model: &[Mat4], view: &[Mat4]) -> Vec<Frame> {
    torus_shots_at([12.0, 4.0], mode, env, model, view)
}

/// [`torus_shots`] with `uv_repeat`.
fn torus_shots_at(
    uv_repeat: [f32; 2],
    mode: Mode,
    env: &[Vec<f64>],
    model: &[Mat4],
    view: &[Mat4],
) -> Vec<Frame> {
    let torus = Mesh::torus(1.0, 0.4, 48, 24).unwrap();
    mesh_shots(&torus, uv_repeat, mode, env, model, view)
}

/// [`torus_shots_at`] of any mesh.
fn mesh_shots(
    mesh: &Mesh,
    uv_repeat: [f32; 2],
    mode: Mode,
    env: &[Vec<f64>],
    model: &[Mat4],
    view: &[Mat4],
) -> Vec<Frame> {
    let scene = small_scene();
    let (vol, t) = baked(&scene);
    let (_, proj) = top_camera(4.5);
    with_gpu(|ctx| {
        let mut off = Offscreen::new_mesh(
            ctx,
            &vol,
            &t,
            Storage::F16,
            [W, H],
            &[mode],
            on(mesh, uv_repeat),
        )
        .unwrap();
        let out = (0..env.len())
            .map(|i| {
                let shot = MeshShot {
                    model: model[i],
                    view: view[i],
                    proj,
                    env: &env[i],
                    fur_height: 0.12,
                    mode,
                };
                shoot(ctx, &mut off, &shot)
            })
            .collect();
        off.destroy(ctx).unwrap();
        out
    })
}

/// Summed luminance of the torus' outer half (seen from above: the ring between the tube's
/// centre circle and the outer rim, whose normals lean outward), left (−x) and right (+x).
/// Seen from above, the inner half's normals lean toward the hole, so the light from +x falls
/// on the inner wall at −x: only the outer half says which side faces the light.
fn outer_halves(f: &Frame) -> (f32, f32) {
    // The camera at height 4.5 with a 40° field of view: pixels per world unit at z = 0.
    let per_unit = 0.5 * f.height as f32 / (4.5 * 20f32.to_radians().tan());
    let (mut l, mut r) = (0.0, 0.0);
    for y in 0..f.height {
        for x in 0..f.width {
            let dx = (x as f32 + 0.5 - 0.5 * f.width as f32) / per_unit;
            let dy = (y as f32 + 0.5 - 0.5 * f.height as f32) / per_unit;
            let rho = dx.hypot(dy);
            if !(1.05..1.35).contains(&rho) || dx.abs() < 0.5 {
                continue;
            }
            let i = ((y * f.width + x) * 4) as usize;
            let v = f.rgba[i] + f.rgba[i + 1] + f.rgba[i + 2];
            if dx < 0.0 {
                l += v;
            } else {
                r += v;
            }
        }
    }
    (l, r)
}

/// A lobe from +x lights the torus' +x side (the image's right, seen from above) more than
/// its −x side; from −x, the other way round, by as much to 5 % (the fur on the torus is not
/// exactly mirror-symmetric).
#[test]
fn the_torus_is_brighter_on_the_side_the_light_comes_from() {
    let scene = small_scene();
    let lobe = |x: f64| {
        let rot = DMat3::from_quat(glam::DQuat::from_rotation_arc(
            DVec3::Z,
            DVec3::new(x, 0.0, 0.0),
        ));
        env_coeffs(
            &scene,
            &Environment::Lobe {
                intensity: 4.0,
                sharpness: 4.0,
                rotation: rot,
            },
        )
    };
    let (view, _) = top_camera(4.5);
    let f = torus_shots(
        Mode::Fragment,
        &[lobe(1.0), lobe(-1.0)],
        &[Mat4::IDENTITY; 2],
        &[view; 2],
    );
    let (pl, pr) = outer_halves(&f[0]);
    let (ml, mr) = outer_halves(&f[1]);
    eprintln!("lit from +x: left {pl}, right {pr}; from -x: left {ml}, right {mr}");
    assert!(pr > 1.3 * pl, "+x: right {pr} against left {pl}");
    assert!(ml > 1.3 * mr, "-x: left {ml} against right {mr}");
    let (a, b) = (pr / pl, ml / mr);
    assert!((a / b - 1.0).abs() < 0.05, "the two contrasts {a} and {b}");
}

/// Turning the mesh, the environment and the camera by one rotation leaves the image as it
/// was, to raster noise; turning only the light changes it clearly (so the check can fail).
#[test]
fn turning_mesh_light_and_camera_together_changes_nothing() {
    let scene = small_scene();
    let (view, _) = top_camera(4.5);
    let q = glam::DQuat::from_axis_angle(DVec3::new(0.3, 0.5, 0.8).normalize(), 0.7);
    let qm = Mat4::from_quat(q.as_quat());
    let rot = DMat3::from_quat(glam::DQuat::from_rotation_arc(
        DVec3::Z,
        DVec3::new(0.5, -0.4, 0.8).normalize(),
    ));
    let e = env_coeffs(
        &scene,
        &Environment::Lobe {
            intensity: 4.0,
            sharpness: 4.0,
            rotation: rot,
        },
    );
    let turned = Rotation::new(DMat3::from_quat(q), scene.bake.bands as usize).apply(&e);
    let f = torus_shots(
        Mode::Fragment,
        &[e.clone(), turned.clone(), turned],
        &[Mat4::IDENTITY, qm, Mat4::IDENTITY],
        &[view, view * qm.inverse(), view],
    );
    let same = mean_abs_diff(&f[0], &f[1]);
    let light_only = mean_abs_diff(&f[0], &f[2]);
    let mean = f[0].rgba.iter().sum::<f32>() / f[0].rgba.len() as f32;
    eprintln!(
        "all turned: mean difference {same:e}; light only: {light_only:e}; image mean {mean:e}"
    );
    assert!(same < 0.01 * mean, "all turned: {same} of {mean}");
    assert!(
        light_only > 100.0 * same && light_only > 0.01 * mean,
        "light only: {light_only}"
    );
}

/// The lit atlas (one fetch per fragment) draws what per-fragment reconstruction draws, on the
/// torus under a light from the side: it interpolates the rotated light linearly in UV where
/// the fragments interpolate it in screen space, and stores light/4π in f16. With a whole
/// repeat its texels are the tile's (read with texelFetch); with a fractional one they are
/// bilinear samples, sampled bilinearly again by the fragments, so they blur by up to a texel.
#[test]
fn the_lit_atlas_draws_what_fragment_reconstruction_draws() {
    let (top, _) = top_camera(4.5);
    atlas_against_fragment([12.0, 4.0], top, 1e-3, 0.01);
    atlas_against_fragment([12.3, 4.1], top, 0.02, 0.2);
    // From the side, silhouettes and the inner ring's folds included.
    let side = Camera {
        position: Vec3::new(0.3, -4.0, 1.2),
        target: Vec3::ZERO,
        fov_deg: 40.0,
    }
    .view();
    atlas_against_fragment([12.0, 4.0], side, 1e-3, 0.02);
}

/// A lobe of light from the side (toward (0.7, −0.4, 0.5)), projected for `scene`.
fn side_lobe(scene: &Scene) -> Vec<f64> {
    let rot = DMat3::from_quat(glam::DQuat::from_rotation_arc(
        DVec3::Z,
        DVec3::new(0.7, -0.4, 0.5).normalize(),
    ));
    let lobe = Environment::Lobe {
        intensity: 4.0,
        sharpness: 4.0,
        rotation: rot,
    };
    env_coeffs(scene, &lobe)
}

fn atlas_against_fragment(repeat: [f32; 2], view: Mat4, mean_bound: f32, max_bound: f32) {
    let e = side_lobe(&small_scene());
    let one = |mode| {
        torus_shots_at(
            repeat,
            mode,
            std::slice::from_ref(&e),
            &[Mat4::IDENTITY],
            &[view],
        )
    };
    let (frag, tex) = (&one(Mode::Fragment)[0], &one(Mode::Texture)[0]);
    let mean = frag.rgba.iter().sum::<f32>() / frag.rgba.len() as f32;
    let (d_mean, d_max) = (mean_abs_diff(frag, tex), max_abs_diff(frag, tex));
    eprintln!("repeat {repeat:?}: lit atlas against fragment mode: mean {d_mean:e}, max {d_max:e}, image mean {mean:e}");
    assert!(
        d_mean < mean_bound * mean && d_max < max_bound,
        "{repeat:?}: mean difference {d_mean} of {mean}, max {d_max}"
    );
}

/// Texture mode on a mesh whose UVs are mirrored (both halves of the torus on the same UV
/// space): the raw chart is refused, the unique chart (`mesh::chart`) is laid out, and the lit
/// atlas over it draws what fragment mode draws, within the bounds of a repeat whose atlas
/// texels are not the tile's. The chart's vertex splits change no pixel of fragment mode.
#[test]
fn the_lit_atlas_draws_a_mirrored_chart_as_fragment_mode_does() {
    use furprt::mesh::chart::{is_unique, with_unique_atlas, AtlasChart};
    let repeat = [6.0, 4.0];
    let mesh = common::meshes::mirrored_torus(48, 24);
    let size = furprt::render::lit_atlas_size([32, 32], repeat);
    assert!(!is_unique(&mesh.uvs, &mesh.indices, size));
    let (laid, how, source) = with_unique_atlas(mesh.clone(), size).unwrap();
    eprintln!("mirrored torus, {size:?} atlas: {how:?}");
    // The two halves and no more; their seam columns are not shared (welded only within a half).
    assert!(
        matches!(
            how,
            AtlasChart::Packed {
                charts: 2,
                split_triangles: 0,
                added_vertices: 0,
                ..
            }
        ),
        "{how:?}"
    );
    assert_eq!(source.unwrap().len(), mesh.vertex_count());
    assert!(is_unique(&laid.atlas_uvs, &laid.indices, size));
    let e = vec![side_lobe(&small_scene())];
    let (top, _) = top_camera(4.5);
    let shots =
        |m: &Mesh, mode| mesh_shots(m, repeat, mode, &e, &[Mat4::IDENTITY], &[top]).remove(0);
    let (frag, tex) = (shots(&laid, Mode::Fragment), shots(&laid, Mode::Texture));
    let frag_raw = shots(&mesh, Mode::Fragment);
    assert_eq!(
        max_abs_diff(&frag, &frag_raw),
        0.0,
        "splitting moved a pixel"
    );
    let mean = frag.rgba.iter().sum::<f32>() / frag.rgba.len() as f32;
    let (d_mean, d_max) = (mean_abs_diff(&frag, &tex), max_abs_diff(&frag, &tex));
    eprintln!("mirrored chart: lit atlas against fragment mode: mean {d_mean:e}, max {d_max:e}, image mean {mean:e}");
    assert!(
        d_mean < 0.02 * mean && d_max < 0.2,
        "mean difference {d_mean} of {mean}, max {d_max}"
    );
}

/// A one-texel, one-shell, 2-band transfer that lets no light through (for tests of what is
/// refused).
fn dark_texel() -> Transfer {
    Transfer {
        width: 1,
        height: 1,
        shells: 1,
        bands: 2,
        data: vec![0.0; 4],
    }
}

/// A chart that reuses its UV space (every facet spans the whole square) cannot hold one light
/// per atlas texel: texture mode refuses it with a typed error; fragment mode draws it.
#[test]
fn the_lit_atlas_refuses_a_chart_that_overlaps_itself() {
    let mesh = facets(2, &mut Xs(5));
    let scene = one_texel_scene(2);
    let vol = DensityVolume::from_scene(&scene);
    let t = dark_texel();
    with_gpu(|ctx| {
        let e = Offscreen::new_mesh(
            ctx,
            &vol,
            &t,
            Storage::F32,
            [8, 8],
            &[Mode::Texture],
            on(&mesh, [16.0, 16.0]),
        );
        let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            msg.contains("MeshChart") && msg.contains("covered twice"),
            "{msg}"
        );
        let mut ok = Offscreen::new_mesh(
            ctx,
            &vol,
            &t,
            Storage::F32,
            [8, 8],
            &[Mode::Fragment],
            on(&mesh, [16.0, 16.0]),
        )
        .unwrap();
        ok.destroy(ctx).unwrap();
    });
}

/// A fur mask that is not one factor in `[0, 1]` per vertex is refused with its field (by the
/// mesh's own check before the upload; `MeshRendererDesc::fur_mask` checks a host's likewise),
/// with no live allocation left.
#[test]
fn a_fur_mask_of_the_wrong_length_or_range_is_refused() {
    let mesh = facets(2, &mut Xs(5));
    let scene = one_texel_scene(2);
    let vol = DensityVolume::from_scene(&scene);
    let t = dark_texel();
    let n = mesh.vertex_count();
    with_gpu(|ctx| {
        for (mask, want) in [
            (vec![1.0; n - 1], "values"),
            (vec![1.5; n], "0 ..= 1"),
            (vec![f32::NAN; n], "0 ..= 1"),
        ] {
            let mut m = mesh.clone();
            m.fur_mask = mask;
            let e = Offscreen::new_mesh(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [8, 8],
                &[Mode::Fragment],
                on(&m, [1.0, 1.0]),
            );
            let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
            assert!(msg.contains("fur_mask") && msg.contains(want), "{msg}");
        }
    });
}

/// Golden image of the default mesh (the built-in torus, `--mesh default`) on the small scene,
/// in texture mode through the scene's own framing (tests/common/golden.rs; bless with
/// tools/bless.sh).
#[test]
fn golden_default_mesh() {
    let mut scene = small_scene();
    scene.mesh.kind = furprt::scene::MeshKind::Torus;
    let (vol, t) = baked(&scene);
    let env = env_coeffs(
        &scene,
        &Environment::from_desc(&scene.environment, None).unwrap(),
    );
    let surface = furprt::render::SurfaceView::from_scene(&scene, None).unwrap();
    let frame = with_gpu(|ctx| {
        let mut off = surface
            .offscreen(
                ctx,
                (&vol, &t, scene.bake.storage),
                [W, H],
                &[Mode::Texture],
                Default::default(),
            )
            .unwrap();
        let f = surface.render(ctx, &mut off, &env, Mode::Texture, [W, H], 0.0);
        off.destroy(ctx).unwrap();
        f.unwrap().1.unwrap()
    });
    let img = furprt::render::tonemap(&frame, scene.render.exposure as f32);
    common::golden::check("mesh_torus", &img);
}
