//! The three orders of a mesh's shells and fins (docs/meshes.md, "Three orders") on the
//! machine's Vulkan device (lavapipe in CI), validation on: `exact` (per-pixel lists sorted by
//! depth) against `shell` where shell order is exact (the plane, a convex mesh), and `sorted`
//! and `shell` against `exact` where a mesh's parts overlap on screen (two tori, a torus's
//! inner ring edge-on, the skinned creature's legs before its body, two parts a skin swaps).

mod common;

use common::with_gpu;
use furprt::fur::DensityVolume;
use furprt::mesh::Mesh;
use furprt::render::mesh::{GpuSkin, SkinDesc};
use furprt::render::{Camera, Frame, MeshFrameDesc, MeshSurface, Mode, Offscreen, Surface};
use furprt::scene::{Order, Storage};
use furprt::transfer::Transfer;
use glam::{Mat4, Vec3};

const SIZE: u32 = 200;

/// The default scene's fur on a 32 × 32 × 16 tile, its shells lit bright and dark in turn
/// (one band): an order that blends one part's shells between another's shows.
fn fur() -> (DensityVolume, Transfer) {
    let scene = common::small_fur(32, 32, 16, 2);
    let vol = DensityVolume::from_scene(&scene);
    let plane = vol.width * vol.height;
    let light = (0..vol.voxels())
        .map(|v| if (v / plane) % 2 == 0 { 1.0 } else { 0.1 })
        .collect();
    let t = Transfer::from_light(&vol, light);
    (vol, t)
}

/// `parts`, each placed by its matrix, as one mesh (its triangles part after part).
fn joined(parts: &[(Mesh, Mat4)]) -> Mesh {
    let mut m = Mesh::default();
    for (p, at) in parts {
        let base = m.positions.len() as u32;
        let normal = Mat4::from_mat3(glam::Mat3::from_mat4(*at).inverse().transpose());
        m.positions
            .extend(p.positions.iter().map(|x| at.transform_point3(*x)));
        m.normals.extend(
            p.normals
                .iter()
                .map(|n| normal.transform_vector3(*n).normalize()),
        );
        m.tangents.extend(
            p.tangents
                .iter()
                .map(|t| at.transform_vector3(t.truncate()).normalize().extend(t.w)),
        );
        m.uvs.extend(&p.uvs);
        m.indices.extend(p.indices.iter().map(|i| base + i));
    }
    m.validate("joined").unwrap();
    m
}

/// What one comparison renders.
#[derive(Clone, Copy)]
struct Shot<'a> {
    mesh: &'a Mesh,
    camera: Camera,
    fur_height: f32,
    fins: Option<f32>,
}

/// An Offscreen of `mesh` (with fins when `fins`) drawing `mode` in `order` at `size`², its
/// slabs from `FURPRT_ORDER_SLICES` where set.
#[allow(clippy::too_many_arguments)]
fn offscreen(
    ctx: &furprt::gpu::Context,
    (vol, t): (&DensityVolume, &Transfer),
    mesh: &Mesh,
    uv_repeat: f32,
    fins: bool,
    order: Order,
    mode: Mode,
    size: u32,
) -> Offscreen {
    let surface = Surface::Mesh(MeshSurface {
        mesh,
        uv_repeat: [uv_repeat; 2],
        fins,
        smooth_extrusion: true,
        maps: Default::default(),
        dynamics: None,
    });
    let options = furprt::render::OffscreenOptions {
        order,
        order_slices: std::env::var("FURPRT_ORDER_SLICES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0),
        ..Default::default()
    };
    let (storage, size) = (Storage::F32, [size, size]);
    Offscreen::new_surface(ctx, vol, t, storage, size, &[mode], surface, options).unwrap()
}

/// `shot` in `mode` over `off`'s mesh, identity model, light `[1]`, fur (1, 0.8, 0.6) over a
/// skin of 0.1.
fn frame_of<'a>(off: &Offscreen, shot: &Shot<'_>, mode: Mode) -> MeshFrameDesc<'a> {
    MeshFrameDesc {
        model: Mat4::IDENTITY,
        view: shot.camera.view(),
        proj: shot.camera.proj(1.0),
        viewport: None,
        mesh: off.mesh_buffers().unwrap(),
        fur_height: shot.fur_height,
        env: &[1.0],
        fur_colour: [1.0, 0.8, 0.6],
        skin_colour: [0.1; 3],
        mode,
        lod: 0,
        fins: shot.fins,
        specular: None,
        frame_slot: 0,
        dynamics: None,
    }
}

/// `shot` in fragment mode in each of `orders`, from one Offscreen per order, validation on.
fn render(shot: &Shot<'_>, orders: &[Order]) -> Vec<Frame> {
    let (vol, t) = fur();
    with_gpu(|ctx| {
        orders
            .iter()
            .map(|&order| {
                let fins = shot.fins.is_some();
                let mode = Mode::Fragment;
                let mut off = offscreen(ctx, (&vol, &t), shot.mesh, 2.0, fins, order, mode, SIZE);
                let frame = frame_of(&off, shot, mode);
                let f = off.render_mesh(ctx, &frame, true).unwrap().1.unwrap();
                off.destroy(ctx).unwrap();
                f
            })
            .collect()
    })
}

/// The per-pixel mean absolute difference of `a` from `reference` (RGB), as a fraction of
/// the reference's mean, over the pixels the reference covers (not the black background).
fn relative_difference(a: &Frame, reference: &Frame) -> f64 {
    let (mut diff, mut sum, mut n) = (0.0, 0.0, 0usize);
    for (p, q) in a.rgba.chunks_exact(4).zip(reference.rgba.chunks_exact(4)) {
        if q[..3].iter().all(|c| *c == 0.0) && p[..3].iter().all(|c| *c == 0.0) {
            continue;
        }
        for k in 0..3 {
            diff += (p[k] - q[k]).abs() as f64;
            sum += q[k] as f64;
        }
        n += 1;
    }
    assert!(n > 100, "the mesh covers {n} pixels");
    diff / sum
}

/// The fraction of the reference's covered pixels whose red channel is more than 2 % (and
/// more than 10⁻³) off it.
fn off_pixels(a: &Frame, reference: &Frame) -> f64 {
    let (mut off, mut n) = (0usize, 0usize);
    for (p, q) in a.rgba.chunks_exact(4).zip(reference.rgba.chunks_exact(4)) {
        if q[..3].iter().all(|c| *c == 0.0) {
            continue;
        }
        n += 1;
        if (p[0] - q[0]).abs() > 0.02 * q[0].max(0.05) {
            off += 1;
        }
    }
    off as f64 / n.max(1) as f64
}

/// Torus A at the origin and a thin torus B (a tail: mostly fur) in front of it toward the
/// camera, seen from low: B's fur crosses A's on screen.
fn two_tori() -> Mesh {
    let a = Mesh::torus(1.0, 0.35, 48, 24).unwrap();
    let b = Mesh::torus(0.8, 0.08, 48, 12).unwrap();
    let tilt = Mat4::from_rotation_x(1.2);
    joined(&[
        (a, Mat4::IDENTITY),
        (b, Mat4::from_translation(Vec3::new(0.4, -2.4, 0.2)) * tilt),
    ])
}

/// Low, close on where B's side crosses A.
fn grazing_camera() -> Camera {
    Camera {
        position: Vec3::new(0.5, -9.0, 1.2),
        target: Vec3::new(1.2, -2.4, 0.2),
        fov_deg: 5.0,
    }
}

/// With `FURPRT_ORDER_DUMP=dir`, `frames` and their differences from the last as PNGs.
fn dump(name: &str, frames: &[Frame]) {
    let Some(dir) = std::env::var_os("FURPRT_ORDER_DUMP") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    let reference = frames.last().unwrap();
    for (i, f) in frames.iter().enumerate() {
        let tag = name.replace(' ', "_");
        furprt::render::tonemap(f, 3.0)
            .save(dir.join(format!("{tag}-{i}.png")))
            .unwrap();
        let d = Frame {
            rgba: f
                .rgba
                .iter()
                .zip(&reference.rgba)
                .map(|(a, b)| 20.0 * (a - b).abs())
                .collect(),
            ..f.clone()
        };
        furprt::render::tonemap(&d, 3.0)
            .save(dir.join(format!("{tag}-{i}-difference.png")))
            .unwrap();
    }
}

/// With `FURPRT_ORDER_PICTURE=file.png`, docs/meshes.md's picture of `frames` (shell, sorted,
/// exact): the three above, shell's and sorted's differences from exact ×20 below.
fn picture(frames: &[Frame]) {
    let Some(path) = std::env::var_os("FURPRT_ORDER_PICTURE") else {
        return;
    };
    let tone = |f: &Frame| furprt::render::tonemap(f, 3.0);
    let diff = |f: &Frame| Frame {
        rgba: f
            .rgba
            .iter()
            .zip(&frames[2].rgba)
            .map(|(a, b)| 20.0 * (a - b).abs())
            .collect(),
        ..f.clone()
    };
    let mut out = image::RgbImage::new(3 * SIZE, 2 * SIZE);
    let panels = [
        (0, 0, tone(&frames[0])),
        (1, 0, tone(&frames[1])),
        (2, 0, tone(&frames[2])),
        (0, 1, tone(&diff(&frames[0]))),
        (1, 1, tone(&diff(&frames[1]))),
    ];
    for (x, y, p) in panels {
        image::imageops::replace(&mut out, &p, (x * SIZE) as i64, (y * SIZE) as i64);
    }
    out.save(path).unwrap();
}

/// Orders against exact, printed.
fn differences(name: &str, shot: &Shot<'_>) -> (f64, f64) {
    let f = render(shot, &[Order::Shell, Order::Sorted, Order::Exact]);
    let (off_shell, off_sorted) = (off_pixels(&f[0], &f[2]), off_pixels(&f[1], &f[2]));
    eprintln!(
        "{name}: pixels more than 2 % off exact: shell {:.2} %, sorted {:.2} %",
        100.0 * off_shell,
        100.0 * off_sorted
    );
    report(name, &f)
}

/// `frames` (shell, sorted, exact) dumped, and shell's and sorted's relative differences from
/// exact, printed.
fn report(name: &str, frames: &[Frame]) -> (f64, f64) {
    dump(name, frames);
    let shell = relative_difference(&frames[0], &frames[2]);
    let sorted = relative_difference(&frames[1], &frames[2]);
    eprintln!(
        "{name}: against exact, shell {:.3} %, sorted {:.3} %",
        100.0 * shell,
        100.0 * sorted
    );
    (shell, sorted)
}

#[test]
fn two_tori_at_a_grazing_view() {
    let mesh = two_tori();
    if std::env::var_os("FURPRT_ORDER_PICTURE").is_some() {
        // The picture's wider view of the same crossing.
        let wide = Shot {
            mesh: &mesh,
            camera: Camera {
                position: Vec3::new(0.5, -9.0, 1.2),
                target: Vec3::new(0.6, -1.6, 0.1),
                fov_deg: 20.0,
            },
            fur_height: 0.3,
            fins: None,
        };
        picture(&render(&wide, &[Order::Shell, Order::Sorted, Order::Exact]));
    }
    for fins in [None, Some(0.3)] {
        let shot = Shot {
            mesh: &mesh,
            camera: grazing_camera(),
            fur_height: 0.3,
            fins,
        };
        let (shell, sorted) = differences(&format!("two tori, fins {fins:?}"), &shot);
        assert!(shell > 2.0 * sorted, "shell {shell}, sorted {sorted}");
        // With fins the rest is the fins' own compositing: before their slab's shells, where
        // exact sorts them among the shells (docs/meshes.md).
        if fins.is_none() {
            assert!(sorted <= 0.01, "sorted {sorted}");
            assert!(shell > 0.01, "shell {shell}: the bound can fail");
        }
    }
}

#[test]
fn a_torus_inner_ring_edge_on() {
    let mesh = Mesh::torus(1.0, 0.35, 48, 24).unwrap();
    let shot = Shot {
        mesh: &mesh,
        camera: Camera {
            position: Vec3::new(0.0, -8.0, 0.25),
            target: Vec3::new(0.3, -1.0, 0.4),
            fov_deg: 4.0,
        },
        fur_height: 0.3,
        fins: None,
    };
    let (shell, sorted) = differences("torus edge-on", &shot);
    assert!(sorted <= 0.01, "sorted {sorted}");
    assert!(shell > 0.01, "shell {shell}: the bound can fail");
}

/// The creature mid-stride, posed on the GPU every frame as a host skins its own streams
/// (`GpuSkin` before `record_prepare`), in the default mode, seen from low at its side: the
/// near legs before the body and the far legs. The slabs come from the posed bounds.
#[test]
fn the_skinned_creature_legs_before_its_body() {
    let mut scene = furprt::Scene::default();
    scene.mesh.kind = furprt::scene::MeshKind::Creature;
    let mut view = furprt::render::MeshView::from_scene(&scene, None)
        .unwrap()
        .unwrap();
    let target = view.camera.target;
    view.camera.position = target + Vec3::new(0.3, -3.2, -0.15);
    view.camera.fov_deg = 32.0;
    let skinned = view.skin.clone().unwrap();
    let (vol, t) = fur();
    let joints = skinned.joints(0.3);
    let frames: Vec<Frame> = with_gpu(|ctx| {
        [Order::Shell, Order::Sorted, Order::Exact]
            .iter()
            .map(|&order| {
                // The scene's `render.order`, as a user sets it.
                let mut v = view.clone();
                v.order = order;
                if let Some(k) = std::env::var("FURPRT_ORDER_SLICES")
                    .ok()
                    .and_then(|s| s.parse().ok())
                {
                    v.order_slices = k;
                }
                let options = furprt::render::OffscreenOptions::default();
                let surface = furprt::render::SurfaceView::Mesh(v);
                let size = [SIZE, SIZE];
                let mut off = surface
                    .offscreen(
                        ctx,
                        (&vol, &t, Storage::F32),
                        size,
                        &[Mode::Texture],
                        options,
                    )
                    .unwrap();
                let desc = SkinDesc {
                    bind: &skinned.bind,
                    joints: &skinned.rig.joints,
                    weights: &skinned.rig.weights,
                    joint_count: skinned.rig.palette.len(),
                };
                let mut skin = GpuSkin::new(ctx, &desc).unwrap();
                let buffers = off.mesh_buffers().unwrap();
                let mut f = view.frame(&[1.0], Mode::Texture, size, buffers, view.model);
                f.lod = 0;
                // The parts' order alone: fins composite before their slab's shells in the
                // shell and sorted orders, by depth in the exact one (docs/meshes.md).
                f.fins = None;
                let frame = off.render_posed(ctx, &f, true, &mut skin, &joints).unwrap();
                skin.destroy(ctx).unwrap();
                off.destroy(ctx).unwrap();
                frame.1.unwrap()
            })
            .collect()
    });
    let (shell, sorted) = report("creature", &frames);
    assert!(sorted <= 0.01, "sorted {sorted}");
    assert!(shell > sorted, "shell {shell}, sorted {sorted}");
}

/// Two tori bound to two joints, torus B in front of A in the bind pose; the pose moves A in
/// front of B on the GPU (`GpuSkin`, the host's streams rewritten before `record_prepare`).
/// The sorted order's slabs come from the posed positions: cut from the bind pose they would
/// miss A altogether and order the parts the wrong way round.
#[test]
fn the_slabs_follow_the_posed_vertices() {
    let a = Mesh::torus(1.0, 0.35, 48, 24).unwrap();
    let b = Mesh::torus(0.8, 0.08, 48, 12).unwrap();
    let tilt = Mat4::from_rotation_x(1.2);
    let mesh = joined(&[
        (a.clone(), Mat4::IDENTITY),
        (
            b.clone(),
            Mat4::from_translation(Vec3::new(0.4, -2.4, 0.2)) * tilt,
        ),
    ]);
    let split = a.positions.len();
    let joints: Vec<[u16; 4]> = (0..mesh.positions.len())
        .map(|v| [u16::from(v >= split), 0, 0, 0])
        .collect();
    let weights = vec![[1.0, 0.0, 0.0, 0.0]; mesh.positions.len()];
    // A from 0 to y = −4.8, in front of B.
    let pose = [
        Mat4::from_translation(Vec3::new(0.0, -4.8, 0.0)),
        Mat4::IDENTITY,
    ];
    let camera = Camera {
        position: Vec3::new(0.5, -11.0, 1.2),
        target: Vec3::new(0.7, -3.6, 0.2),
        fov_deg: 14.0,
    };
    let (vol, t) = fur();
    let frames: Vec<Frame> = with_gpu(|ctx| {
        [Order::Shell, Order::Sorted, Order::Exact]
            .iter()
            .map(|&order| {
                let mode = Mode::Fragment;
                let mut off = offscreen(ctx, (&vol, &t), &mesh, 2.0, false, order, mode, SIZE);
                let desc = SkinDesc {
                    bind: &mesh,
                    joints: &joints,
                    weights: &weights,
                    joint_count: 2,
                };
                let mut skin = GpuSkin::new(ctx, &desc).unwrap();
                let shot = Shot {
                    mesh: &mesh,
                    camera,
                    fur_height: 0.3,
                    fins: None,
                };
                let frame = frame_of(&off, &shot, mode);
                let f = off
                    .render_posed(ctx, &frame, true, &mut skin, &pose)
                    .unwrap();
                skin.destroy(ctx).unwrap();
                off.destroy(ctx).unwrap();
                f.1.unwrap()
            })
            .collect()
    });
    let (shell, sorted) = report("posed tori", &frames);
    assert!(sorted <= 0.01, "sorted {sorted}");
    assert!(shell > 2.0 * sorted, "shell {shell}, sorted {sorted}");
}

/// Where shell order is exact (no two front-facing sheets overlap: the plane seen obliquely,
/// a convex cube with hard edges and shared UVs seen from a corner), the exact order agrees
/// with it to the f16 target's rounding (16 blends each rounded to `RGBA16F`, against one f32
/// composite of f16 nodes: noise without bias), and so does the sorted order.
#[test]
fn exact_agrees_with_shell_where_shell_order_is_exact() {
    let plane = Mesh::plane(2.0, 8).unwrap();
    let cube = common::meshes::flat_cube(1.0);
    let cases = [
        (
            "plane",
            &plane,
            Camera {
                position: Vec3::new(0.3, -5.0, 2.0),
                target: Vec3::ZERO,
                fov_deg: 40.0,
            },
        ),
        (
            "cube",
            &cube,
            Camera {
                position: Vec3::new(4.0, -5.0, 3.5),
                target: Vec3::ZERO,
                fov_deg: 30.0,
            },
        ),
    ];
    for (name, mesh, camera) in cases {
        let shot = Shot {
            mesh,
            camera,
            fur_height: 0.3,
            fins: None,
        };
        let f = render(&shot, &[Order::Shell, Order::Sorted, Order::Exact]);
        dump(name, &f);
        let exact = relative_difference(&f[2], &f[0]);
        let sorted = relative_difference(&f[1], &f[0]);
        let worst = worst_difference(&f[2], &f[0]);
        let bias: f64 = f[0]
            .rgba
            .iter()
            .zip(&f[2].rgba)
            .map(|(a, b)| (a - b) as f64)
            .sum::<f64>()
            / f[2].rgba.iter().map(|b| *b as f64).sum::<f64>();
        eprintln!(
            "{name}: shell's mean bias against exact {:.3} %",
            100.0 * bias
        );
        // Rounding, not an order: no bias.
        assert!(bias.abs() < 5e-4, "{name}: bias {bias}");
        eprintln!(
            "{name}: against shell, exact {:.3} % (worst pixel {:.2e} absolute), sorted {:.3} %",
            100.0 * exact,
            worst,
            100.0 * sorted
        );
        assert!(exact < 0.005, "{name}: exact {exact}");
        assert!(sorted < 0.005, "{name}: sorted {sorted}");
    }
}

/// The largest absolute difference of any channel.
fn worst_difference(a: &Frame, b: &Frame) -> f32 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// The plane seen from straight above under a tile of uniform shells (shell s: density
/// `0.1 + 0.05 s`, light `1 + s`): every pixel is the closed form
/// `Σ_s (L_s / 4π) α_s Π_{j > s} (1 − α_j) + k Π_s (1 − α_s)` (skin k). The exact order
/// composites it to f16 (its nodes store colour and alpha as halves) in every mode.
#[test]
fn exact_composites_uniform_shells_to_the_closed_form() {
    const S: usize = 8;
    let mut vol = DensityVolume::filled(8, 8, S, 1.0, 0.5, 0.0);
    let plane_texels = 64;
    let mut light = vec![0.0; vol.voxels()];
    for s in 0..S {
        vol.data[s * plane_texels..(s + 1) * plane_texels].fill(0.1 + 0.05 * s as f32);
        light[s * plane_texels..(s + 1) * plane_texels].fill(1.0 + s as f64);
    }
    let t = Transfer::from_light(&vol, light);
    let plane = Mesh::plane(4.0, 1).unwrap();
    let camera = Camera {
        position: Vec3::new(0.0, -0.001, 30.0),
        target: Vec3::ZERO,
        fov_deg: 6.0,
    };
    let skin = 0.1f64;
    for mode in [Mode::Fragment, Mode::Texture, Mode::Floor] {
        let f = with_gpu(|ctx| {
            let exact = Order::Exact;
            let mut off = offscreen(ctx, (&vol, &t), &plane, 1.0, false, exact, mode, 64);
            let shot = Shot {
                mesh: &plane,
                camera,
                fur_height: 1.0,
                fins: None,
            };
            let frame = MeshFrameDesc {
                fur_colour: [1.0; 3],
                skin_colour: [skin as f32; 3],
                ..frame_of(&off, &shot, mode)
            };
            let f = off.render_mesh(ctx, &frame, true).unwrap().1.unwrap();
            off.destroy(ctx).unwrap();
            f
        });
        let mut want = skin;
        for s in 0..S {
            let a = 0.1 + 0.05 * s as f64;
            let c = match mode {
                Mode::Floor => 1.0,
                _ => (1.0 + s as f64) / (4.0 * std::f64::consts::PI),
            };
            want = c * a + want * (1.0 - a);
        }
        let worst = f
            .rgba
            .chunks_exact(4)
            .map(|p| (p[0] as f64 - want).abs() / want)
            .fold(0.0, f64::max);
        eprintln!("{mode:?}: exact against the closed form {want:.5}: worst relative {worst:.1e}");
        assert!(worst < 2.0 * 2f64.powi(-10), "{mode:?}: {worst}");
    }
}
