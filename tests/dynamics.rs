//! The fur tips' springs on the machine's Vulkan device (lavapipe in CI), validation on: the
//! GPU pass (`render::mesh::GpuDynamics`) against the f64 reference (`fur::dynamics`) frame by
//! frame, under gravity, wind and the surface's own motion, with frame times from 1 to 100 ms
//! and a teleport (docs/dynamics.md).

mod common;

use common::with_gpu;
use furprt::fur::dynamics::{surface_acceleration, teleported, Spring, TipState, Wind};
use furprt::render::mesh::{DynamicsFrame, GpuDynamics, Stream};
use glam::{DVec3, Mat4, Vec3};

/// The f64 reference of one vertex as `dynamics.comp` keeps it.
#[derive(Clone, Copy, Default)]
struct Reference {
    tip: TipState,
    last: DVec3,
    before: DVec3,
    seen: u32,
}

impl Reference {
    /// One frame: `f` is gravity plus the wind at `p`; with `velocity` the host's (the
    /// acceleration from the last two), else differenced from the last three positions.
    fn step(
        &mut self,
        s: &Spring,
        (p, velocity): (DVec3, Option<DVec3>),
        f: DVec3,
        (dt, dt0): (f64, f64),
        bound: f64,
    ) {
        if self.seen == 0 || teleported(self.last, p, bound) {
            // Restarts at rest in its static deflection.
            self.seen = 0;
            self.tip = TipState {
                offset: s.static_deflection(f),
                velocity: DVec3::ZERO,
            };
        }
        let a = match velocity {
            Some(v) if self.seen >= 1 => (v - self.before) / dt,
            Some(_) => DVec3::ZERO,
            None if self.seen >= 2 => surface_acceleration([self.before, self.last, p], dt0, dt),
            None => DVec3::ZERO,
        };
        s.step(&mut self.tip, f - a, dt);
        self.before = velocity.unwrap_or(self.last);
        self.last = p;
        self.seen = (self.seen + 1).min(2);
    }
}

/// Vertex `i`'s mesh-space position at `t`: swinging along x at its own rate, and vertex 3
/// jumping 10 units at 1 s (a teleport).
fn position(i: usize, t: f64) -> Vec3 {
    let w = 2.0 + i as f64;
    let jump = if i == 3 && t >= 1.0 { 10.0 } else { 0.0 };
    Vec3::new(
        (0.3 * (w * t).sin() + jump) as f32,
        i as f32,
        (0.1 * (0.5 * w * t).cos()) as f32,
    )
}

#[test]
fn the_gpu_springs_follow_the_f64_reference() {
    const N: usize = 5;
    let spring = Spring::new(400.0, 2.0).unwrap();
    let bound = 1.0;
    // A quarter turn about z and a shift: the products are exact in f32, so the reference is
    // given the pass's own world positions and what is compared is the integrator and the
    // differencing (f32's rounding of a general transform, amplified by 1/dt² in the
    // acceleration at 1 ms frames, reads 7e-5: docs/dynamics.md).
    let model = Mat4::from_cols(
        glam::Vec4::new(0.0, 1.0, 0.0, 0.0),
        glam::Vec4::new(-1.0, 0.0, 0.0, 0.0),
        glam::Vec4::Z,
        glam::Vec4::new(0.5, -1.0, 2.0, 1.0),
    );
    let gravity = Vec3::new(0.0, 0.0, -9.81);
    // Seeded turbulence: gusts of up to 1.5 × the mean, 0.7 units long, about 0.4 s apart.
    let wind = Wind {
        mean: DVec3::new(1.5, 0.0, 0.5),
        turbulence: 1.5,
        wavelength: 0.7,
        period: 0.4,
        seed: 7,
    };
    let dts = [0.001f32, 0.016, 0.1, 0.033];
    let worst = with_gpu(|ctx| {
        let mut gpu = GpuDynamics::new(ctx, spring, bound as f32, N as u32).unwrap();
        let mut buffer = ctx
            .create_upload(
                "test positions",
                ash::vk::BufferUsageFlags::STORAGE_BUFFER,
                &[0u8; N * 12],
            )
            .unwrap();
        let mut reference = [Reference::default(); N];
        let (mut t, mut dt_prev, mut worst) = (0.0f64, 0.0f32, 0.0f64);
        for frame in 0..160 {
            let dt = dts[frame % dts.len()];
            t += dt as f64;
            let ps: Vec<Vec3> = (0..N).map(|i| position(i, t)).collect();
            let raw: Vec<f32> = ps.iter().flat_map(|p| p.to_array()).collect();
            buffer.write(0, bytemuck::cast_slice(&raw)).unwrap();
            let desc = DynamicsFrame {
                dt,
                dt_prev,
                time: t as f32,
                gravity,
                wind,
                velocities: None,
            };
            let stream = Stream {
                buffer: buffer.raw,
                offset: 0,
            };
            ctx.submit_and_wait("test dynamics", |cmd| unsafe {
                gpu.record_step(ctx, cmd, frame % 2, (stream, 12), model, &desc)
            })
            .unwrap();
            for (i, r) in reference.iter_mut().enumerate() {
                // The world position as the pass computes it, in f32 (exact products, one
                // rounding), then everything after it in f64.
                let p = model.transform_point3(ps[i]).as_dvec3();
                let f = gravity.as_dvec3() + wind.at(p, t as f32 as f64);
                r.step(&spring, (p, None), f, (dt as f64, dt_prev as f64), bound);
            }
            let state = gpu.read_state(ctx).unwrap();
            for (g, r) in state.iter().zip(&reference) {
                let o = DVec3::new(g.offset[0] as f64, g.offset[1] as f64, g.offset[2] as f64);
                let e = (o - r.tip.offset).length();
                worst = f64::max(worst, e);
            }
            dt_prev = dt;
        }
        // The teleported vertex restarted: its tip is near its static deflection, far from a
        // swing of 10 units in one frame.
        assert!(reference[3].tip.offset.length() < 1.0);
        // The gusts moved the tips: the turbulence is on (against a calm mean wind the
        // offsets differ by more than the bound below).
        let calm = spring.static_deflection(gravity.as_dvec3() + wind.mean);
        assert!(reference
            .iter()
            .any(|r| (r.tip.offset - calm).length() > 1e-3));
        ctx.destroy_buffer(buffer).unwrap();
        gpu.destroy(ctx).unwrap();
        worst
    });
    eprintln!("GPU against the f64 reference over 160 frames: worst offset {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn a_still_vertex_without_force_stays_exactly_at_rest_on_the_gpu() {
    with_gpu(|ctx| {
        let spring = Spring::new(400.0, 2.0).unwrap();
        let mut gpu = GpuDynamics::new(ctx, spring, 1.0, 2).unwrap();
        let ps = [1.0f32, 2.0, 3.0, -1.0, 0.0, 0.5];
        let buffer = ctx
            .create_upload(
                "test positions",
                ash::vk::BufferUsageFlags::STORAGE_BUFFER,
                bytemuck::cast_slice(&ps),
            )
            .unwrap();
        for (frame, dt) in [0.001f32, 0.016, 0.1].into_iter().enumerate() {
            let desc = DynamicsFrame::still(dt, 0.016, frame as f32, Vec3::ZERO);
            let stream = Stream {
                buffer: buffer.raw,
                offset: 0,
            };
            ctx.submit_and_wait("test dynamics", |cmd| unsafe {
                gpu.record_step(ctx, cmd, frame % 2, (stream, 12), Mat4::IDENTITY, &desc)
            })
            .unwrap();
        }
        for tip in gpu.read_state(ctx).unwrap() {
            assert_eq!(tip.offset, [0.0; 4]);
            assert_eq!(tip.velocity, [0.0; 4]);
        }
        ctx.destroy_buffer(buffer).unwrap();
        gpu.destroy(ctx).unwrap();
    });
}

/// A host that knows its vertices' velocities: the acceleration comes from the last two, and a
/// general turn of the model no longer amplifies f32 rounding by 1/dt² (docs/dynamics.md).
#[test]
fn host_velocities_drive_the_springs_as_the_f64_reference() {
    const N: usize = 4;
    let spring = Spring::new(2500.0, 10.0).unwrap();
    let model = Mat4::from_rotation_translation(
        glam::Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.7),
        Vec3::new(0.3, -2.0, 1.0),
    );
    let dts = [0.001f32, 0.016, 0.1, 0.033];
    let worst = with_gpu(|ctx| {
        let mut gpu = GpuDynamics::new(ctx, spring, 100.0, N as u32).unwrap();
        let mut buffer = ctx
            .create_upload(
                "test positions and velocities",
                ash::vk::BufferUsageFlags::STORAGE_BUFFER,
                &[0u8; N * 24],
            )
            .unwrap();
        let mut reference = [Reference::default(); N];
        let (mut t, mut dt_prev, mut worst) = (0.0f64, 0.0f32, 0.0f64);
        for frame in 0..120 {
            let dt = dts[frame % dts.len()];
            t += dt as f64;
            // Interleaved: position then velocity, 24 bytes a vertex.
            let pv: Vec<[Vec3; 2]> = (0..N)
                .map(|i| {
                    let w = 3.0 + i as f64;
                    let p = Vec3::new((0.2 * (w * t).sin()) as f32, i as f32, 0.0);
                    let v = Vec3::new((0.2 * w * (w * t).cos()) as f32, 0.0, 0.0);
                    [p, v]
                })
                .collect();
            let raw: Vec<f32> = pv
                .iter()
                .flat_map(|[p, v]| [p.to_array(), v.to_array()])
                .flatten()
                .collect();
            buffer.write(0, bytemuck::cast_slice(&raw)).unwrap();
            let at = |offset| Stream {
                buffer: buffer.raw,
                offset,
            };
            let desc = DynamicsFrame {
                velocities: Some((at(12), 24)),
                ..DynamicsFrame::still(dt, dt_prev, t as f32, Vec3::new(0.0, 0.0, -9.81))
            };
            ctx.submit_and_wait("test dynamics", |cmd| unsafe {
                gpu.record_step(ctx, cmd, frame % 2, (at(0), 24), model, &desc)
            })
            .unwrap();
            let linear = glam::Mat3::from_mat4(model);
            for (i, r) in reference.iter_mut().enumerate() {
                let p = model.transform_point3(pv[i][0]).as_dvec3();
                let v = (linear * pv[i][1]).as_dvec3();
                let f = DVec3::new(0.0, 0.0, -9.81);
                r.step(&spring, (p, Some(v)), f, (dt as f64, dt_prev as f64), 100.0);
            }
            for (g, r) in gpu.read_state(ctx).unwrap().iter().zip(&reference) {
                let o = DVec3::new(g.offset[0] as f64, g.offset[1] as f64, g.offset[2] as f64);
                worst = f64::max(worst, (o - r.tip.offset).length());
            }
            dt_prev = dt;
        }
        ctx.destroy_buffer(buffer).unwrap();
        gpu.destroy(ctx).unwrap();
        worst
    });
    eprintln!("host velocities, a general turn: GPU against the f64 reference {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
}

/// Hostile frames are refused before anything is recorded, naming the field.
#[test]
fn bad_frames_are_refused_naming_the_field() {
    with_gpu(|ctx| {
        let spring = Spring::new(400.0, 2.0).unwrap();
        let mut gpu = GpuDynamics::new(ctx, spring, 1.0, 2).unwrap();
        let buffer = ctx
            .create_upload(
                "test positions",
                ash::vk::BufferUsageFlags::STORAGE_BUFFER,
                &[0u8; 24],
            )
            .unwrap();
        let stream = Stream {
            buffer: buffer.raw,
            offset: 0,
        };
        let still = DynamicsFrame::still(0.016, 0.016, 0.0, Vec3::ZERO);
        let windy = |turbulence| DynamicsFrame {
            wind: Wind {
                turbulence,
                ..Wind::CALM
            },
            ..still
        };
        for (frame, field) in [
            (
                DynamicsFrame {
                    dt: f32::NAN,
                    ..still
                },
                "DynamicsFrame::dt",
            ),
            (
                DynamicsFrame {
                    dt_prev: -1.0,
                    ..still
                },
                "DynamicsFrame::dt",
            ),
            (
                DynamicsFrame {
                    gravity: Vec3::new(0.0, f32::INFINITY, 0.0),
                    ..still
                },
                "mesh.dynamics.gravity",
            ),
            (windy(5.0), "mesh.dynamics.turbulence"),
            (
                DynamicsFrame {
                    velocities: Some((stream, 6)),
                    ..still
                },
                "DynamicsFrame::velocities",
            ),
        ] {
            let e = ctx
                .submit_and_wait("test dynamics", |cmd| unsafe {
                    gpu.record_step(ctx, cmd, 0, (stream, 12), Mat4::IDENTITY, &frame)
                })
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        assert!(GpuDynamics::new(ctx, spring, f32::NAN, 2).is_err());
        ctx.destroy_buffer(buffer).unwrap();
        gpu.destroy(ctx).unwrap();
    });
}
