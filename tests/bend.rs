//! Fur that moves, drawn (docs/dynamics.md), on the machine's Vulkan device (lavapipe in CI),
//! validation on: still fur without forces is the frame without dynamics bit for bit; bent
//! shells reach where the bend law puts them (a plane's edge seen from above, against the
//! projection of the closed form); bent fur keeps the straight fur's light frames (the chosen
//! approximation, measured in `bent_light.rs`).

mod common;

use common::with_gpu;
use furprt::fur::dynamics::{Spring, Wind};
use furprt::fur::DensityVolume;
use furprt::mesh::Mesh;
use furprt::render::mesh::{DynamicsFrame, MeshDynamicsDesc};
use furprt::render::{Camera, Frame, MeshFrameDesc, MeshSurface, Mode, Offscreen, Surface};
use furprt::scene::Storage;
use furprt::transfer::Transfer;
use glam::{DVec3, Mat4, Vec3, Vec4};

const K: f64 = 400.0;

fn dynamics(max_bend: f32, exponent: f32) -> MeshDynamicsDesc {
    MeshDynamicsDesc {
        spring: Spring::new(K, 4.0).unwrap(),
        exponent,
        max_bend,
        teleport: 5.0,
    }
}

fn surface(mesh: &Mesh, fins: bool, dynamics: Option<MeshDynamicsDesc>) -> Surface<'_> {
    Surface::Mesh(MeshSurface {
        mesh,
        uv_repeat: [1.0, 1.0],
        fins,
        smooth_extrusion: true,
        maps: Default::default(),
        dynamics,
    })
}

struct Shot<'a> {
    camera: Camera,
    env: &'a [f64],
    fur_height: f32,
    mode: Mode,
    fins: Option<f32>,
    model: Mat4,
}

fn frame<'a>(off: &Offscreen, s: &Shot<'a>, step: Option<DynamicsFrame>) -> MeshFrameDesc<'a> {
    MeshFrameDesc {
        model: s.model,
        view: s.camera.view(),
        proj: s.camera.proj(1.0),
        viewport: None,
        mesh: off.mesh_buffers().unwrap(),
        fur_height: s.fur_height,
        env: s.env,
        fur_colour: [1.0, 0.8, 0.6],
        skin_colour: [0.1, 0.1, 0.1],
        mode: s.mode,
        lod: 0,
        fins: s.fins,
        specular: None,
        frame_slot: 0,
        dynamics: step,
    }
}

/// The default scene's fur on a 16 × 16 × 8 tile, baked on the CPU with 3 bands, so the
/// rotation pass's turn shows in the light.
fn baked() -> (DensityVolume, Transfer) {
    let mut scene = common::small_fur(16, 16, 8, 4);
    scene.bake.bands = 3;
    scene.bake.directions = 64;
    let vol = DensityVolume::from_scene(&scene);
    let desc = furprt::bake::BakeDesc::from_scene(&scene).unwrap();
    let t = furprt::bake::bake_cpu(&vol, &desc, &|_| {}).unwrap();
    (vol, t)
}

/// A light from above and the side: 3-band coefficients whose turn changes the image.
fn env() -> Vec<f64> {
    vec![1.0, 0.3, 0.5, -0.4, 0.1, 0.05, -0.2, 0.15, 0.1]
}

#[test]
fn still_fur_without_forces_draws_the_frame_without_dynamics_bit_for_bit() {
    let (vol, t) = baked();
    let mesh = Mesh::torus(1.0, 0.4, 24, 12).unwrap();
    let e = env();
    let shot = |mode| Shot {
        camera: Camera {
            position: Vec3::new(0.5, -3.0, 2.0),
            target: Vec3::ZERO,
            fov_deg: 50.0,
        },
        env: &e,
        fur_height: 0.15,
        mode,
        fins: Some(0.5),
        model: Mat4::from_rotation_x(0.3),
    };
    let calm = |i: u32| DynamicsFrame::still(0.016, 0.016, 0.016 * i as f32, Vec3::ZERO);
    let windy = |i: u32| DynamicsFrame {
        wind: Wind {
            mean: DVec3::new(30.0, 0.0, 0.0),
            ..Wind::CALM
        },
        ..calm(i)
    };
    with_gpu(|ctx| {
        for mode in Mode::ALL {
            let render = |dyn_desc: Option<MeshDynamicsDesc>,
                          step: &dyn Fn(u32) -> DynamicsFrame|
             -> Frame {
                let mut off = Offscreen::new_surface(
                    ctx,
                    &vol,
                    &t,
                    Storage::F32,
                    [128, 128],
                    &[mode],
                    surface(&mesh, true, dyn_desc),
                    Default::default(),
                )
                .unwrap();
                let s = shot(mode);
                let mut last = None;
                // Three frames: the tips start, then step twice.
                for i in 0..3 {
                    let f = frame(&off, &s, dyn_desc.map(|_| step(i)));
                    last = off.render_mesh(ctx, &f, true).unwrap().1;
                }
                off.destroy(ctx).unwrap();
                last.unwrap()
            };
            let straight = render(None, &calm);
            let still = render(Some(dynamics(1.0, 2.0)), &calm);
            let bits = |f: &Frame| f.rgba.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
            assert!(
                bits(&straight) == bits(&still),
                "{mode:?}: still fur without forces changed the frame"
            );
            // The same renderer under wind does change it: the comparison can fail.
            let blown = render(Some(dynamics(1.0, 2.0)), &windy);
            let moved = straight
                .rgba
                .chunks(4)
                .zip(blown.rgba.chunks(4))
                .filter(|(a, b)| a != b)
                .count();
            eprintln!(
                "{mode:?}: bit for bit without forces; the wind changed {:.1} % of the pixels",
                100.0 * moved as f64 / (128.0 * 128.0)
            );
            assert!(moved > 128 * 128 / 50, "{mode:?}: {moved}");
        }
    });
}

/// A 20 × 20 plane's fur pushed along +x, seen from far above: its fur reaches past the
/// plane's +x edge by the outermost shell's bend, `x ((S − ½)/S)^p` with `x = f / k` (the tip
/// restarts in its static deflection and stays there), and no farther; without the push it
/// ends at the edge.
#[test]
fn bent_shells_reach_where_the_bend_law_puts_them() {
    const SIZE: u32 = 240;
    const S: usize = 16;
    let vol = DensityVolume::filled(8, 8, S, 1.0, 0.5, 0.6);
    let t = Transfer::from_light(&vol, vec![1.0; vol.voxels()]);
    let mesh = Mesh::plane(10.0, 8).unwrap();
    let camera = Camera {
        position: Vec3::new(0.0, -1e-3, 400.0),
        target: Vec3::ZERO,
        fov_deg: 3.6,
    };
    let (h, offset) = (2.0f32, 1.2f64);
    let view_proj = camera.proj(1.0) * camera.view();
    let column = |p: Vec3| {
        let c = view_proj * p.extend(1.0);
        (c.x / c.w + 1.0) * 0.5 * SIZE as f32
    };
    let row = {
        let c = view_proj * Vec4::new(0.0, 0.0, 0.0, 1.0);
        ((c.y / c.w + 1.0) * 0.5 * SIZE as f32) as usize
    };
    with_gpu(|ctx| {
        for p in [1.0f32, 2.0, 3.0] {
            let mut off = Offscreen::new_surface(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [SIZE, SIZE],
                &[Mode::Floor],
                surface(&mesh, false, Some(dynamics(1.0, p))),
                Default::default(),
            )
            .unwrap();
            let shot = Shot {
                camera,
                env: &[1.0],
                fur_height: h,
                mode: Mode::Floor,
                fins: None,
                model: Mat4::IDENTITY,
            };
            // Gravity along +x: tangential to the plane, a static deflection of f / k.
            let push = Vec3::new((offset * K) as f32, 0.0, 0.0);
            let mut reach = vec![];
            let mut profile = vec![];
            for step in [None, Some(DynamicsFrame::still(0.016, 0.016, 0.0, push))] {
                let f = frame(&off, &shot, step);
                let img = off.render_mesh(ctx, &f, true).unwrap().1.unwrap();
                profile = (0..SIZE as usize)
                    .map(|x| img.rgba[(row * SIZE as usize + x) * 4])
                    .collect();
                // The last column of the centre row with fur over the black background.
                let last = (0..SIZE as usize)
                    .rev()
                    .find(|&x| profile[x] > 0.02)
                    .unwrap();
                reach.push(last as f32 + 1.0);
            }
            // Past the skin's edge each bent column shows the shells whose edge, moved by
            // the bend law, lies beyond its centre: 1 − (1 − α)^n of the fur's colour, α = 0.6
            // (floor mode, a uniform density; the fur colour's red is 1).
            let skin_edge = column(Vec3::new(10.0, 0.0, 0.0));
            let edges: Vec<f32> = (0..S)
                .map(|s| {
                    let hs = h * (s as f32 + 0.5) / S as f32;
                    let d = offset as f32 * (hs / h).powf(p);
                    column(Vec3::new(10.0 + d, 0.0, hs))
                })
                .collect();
            let mut checked = 0;
            for (x, got) in profile.iter().enumerate() {
                let centre = x as f32 + 0.5;
                if centre < skin_edge + 0.5 || edges.iter().any(|e| (e - centre).abs() < 0.1) {
                    continue;
                }
                let n = edges.iter().filter(|e| **e > centre).count();
                let want = 1.0 - 0.4f32.powi(n as i32);
                assert!(
                    (got - want).abs() < 0.01,
                    "p {p}, column {x}: {got} against {want} ({n} shells)"
                );
                checked += usize::from(n > 0);
            }
            assert!(checked >= 5, "p {p}: {checked} columns of bent fur");
            eprintln!("p {p}: {checked} bent columns match the bend law's shell edges");
            off.destroy(ctx).unwrap();
            let top = h * (S as f32 - 0.5) / S as f32;
            let bend = offset as f32 * ((S as f32 - 0.5) / S as f32).powf(p);
            let want = [
                column(Vec3::new(10.0, 0.0, top)),
                column(Vec3::new(10.0 + bend, 0.0, top)),
            ];
            eprintln!(
                "p {p}: the fur ends at column {:.0} straight (the edge projects to {:.1}) and {:.0} bent (the bend law: {:.1})",
                reach[0], want[0], reach[1], want[1]
            );
            for (got, want) in reach.iter().zip(want) {
                assert!((got - want).abs() <= 1.5, "p {p}: {got} against {want}");
            }
        }
    });
}

/// The chosen light on bent fur (docs/dynamics.md, "Light on bent fur"): the rotation pass
/// gives bent fur the straight fur's frames, to the bit, on a torus under a push large enough
/// to reach the bend's bound on part of it.
#[test]
fn bent_fur_keeps_the_straight_fur_s_rotated_light() {
    let mesh = Mesh::torus(1.0, 0.4, 16, 8).unwrap();
    let bands = 4usize;
    let k = bands * bands;
    let vol = DensityVolume::filled(1, 1, 1, 1.0, 0.1, 0.5);
    let t = Transfer {
        width: 1,
        height: 1,
        shells: 1,
        bands,
        data: vec![0.0; k],
    };
    let env: Vec<f64> = (0..k)
        .map(|i| ((i * 7 + 3) % 11) as f64 / 11.0 - 0.4)
        .collect();
    let model = Mat4::from_rotation_translation(
        glam::Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 1.1),
        Vec3::new(0.5, 0.0, -2.0),
    );
    let force = Vec3::new(12.0, -20.0, -30.0);
    with_gpu(|ctx| {
        let mut lights = vec![];
        for d in [None, Some(dynamics(0.6, 2.0))] {
            let mut off = Offscreen::new_surface(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [16, 16],
                &[Mode::Fragment],
                surface(&mesh, false, d),
                Default::default(),
            )
            .unwrap();
            let shot = Shot {
                camera: Camera {
                    position: Vec3::new(0.0, -4.0, 3.0),
                    target: Vec3::ZERO,
                    fov_deg: 40.0,
                },
                env: &env,
                fur_height: 0.1,
                mode: Mode::Fragment,
                fins: None,
                model,
            };
            let step = d.map(|_| DynamicsFrame::still(0.016, 0.016, 0.0, force));
            off.render_mesh(ctx, &frame(&off, &shot, step), false)
                .unwrap();
            lights.push(off.rotated_light(ctx).unwrap());
            let tips = off.surface().unwrap().mesh().unwrap().0.tips(ctx).unwrap();
            if d.is_some() {
                // The fur did bend: every tip holds its static deflection f / k.
                let want = force / K as f32;
                assert!(tips
                    .iter()
                    .all(|t| (Vec3::from_slice(&t.offset[..3]) - want).length() < 1e-6));
            }
            off.destroy(ctx).unwrap();
        }
        let bits = |l: &[f32]| l.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(bits(&lights[0]) == bits(&lights[1]));
    });
}

/// A step for a renderer built without dynamics, and a bend law out of range, are refused
/// naming the field; nothing is drawn.
#[test]
fn dynamics_a_renderer_lacks_are_refused() {
    let vol = DensityVolume::filled(4, 4, 4, 1.0, 0.5, 0.5);
    let t = Transfer::from_light(&vol, vec![1.0; vol.voxels()]);
    let mesh = Mesh::plane(1.0, 2).unwrap();
    with_gpu(|ctx| {
        let new = |d| {
            Offscreen::new_surface(
                ctx,
                &vol,
                &t,
                Storage::F32,
                [16, 16],
                &[Mode::Floor],
                surface(&mesh, false, d),
                Default::default(),
            )
        };
        let mut off = new(None).unwrap();
        let shot = Shot {
            camera: Camera {
                position: Vec3::new(0.0, -1e-3, 5.0),
                target: Vec3::ZERO,
                fov_deg: 40.0,
            },
            env: &[1.0],
            fur_height: 0.2,
            mode: Mode::Floor,
            fins: None,
            model: Mat4::IDENTITY,
        };
        let step = DynamicsFrame::still(0.016, 0.016, 0.0, Vec3::ZERO);
        let e = off
            .render_mesh(ctx, &frame(&off, &shot, Some(step)), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("MeshFrameDesc::dynamics"), "{e}");
        off.destroy(ctx).unwrap();
        for (bad, field) in [
            (
                MeshDynamicsDesc {
                    exponent: 0.0,
                    ..dynamics(1.0, 2.0)
                },
                "mesh.dynamics.exponent",
            ),
            (dynamics(-1.0, 2.0), "mesh.dynamics.max_bend"),
            (
                MeshDynamicsDesc {
                    teleport: f32::INFINITY,
                    ..dynamics(1.0, 2.0)
                },
                "mesh.dynamics.teleport",
            ),
        ] {
            let e = new(Some(bad)).err().unwrap().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    });
}
