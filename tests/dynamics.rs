//! The fur tips' springs on the machine's Vulkan device (lavapipe in CI), validation on: the
//! GPU pass (`render::mesh::GpuDynamics`) against the f64 reference (`fur::dynamics`) frame by
//! frame, under gravity, wind and the surface's own motion, with frame times from 1 to 100 ms
//! and a teleport (docs/dynamics.md).

mod common;

use common::with_gpu;
use furprt::fur::dynamics::{surface_acceleration, teleported, Spring, TipState};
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
    fn step(&mut self, s: &Spring, p: DVec3, f: (DVec3, DVec3), (dt, dt0): (f64, f64), bound: f64) {
        if self.seen > 0 && teleported(self.last, p, bound) {
            self.seen = 0;
            self.tip = TipState::default();
        }
        let a = if self.seen >= 2 {
            surface_acceleration([self.before, self.last, p], dt0, dt)
        } else {
            DVec3::ZERO
        };
        s.step(&mut self.tip, f.0 - a + f.1, dt);
        self.before = self.last;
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
    let (gravity, wind) = (Vec3::new(0.0, 0.0, -9.81), Vec3::new(1.5, 0.0, 0.5));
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
                model,
                dt,
                dt_prev,
                gravity,
                wind,
            };
            let stream = Stream {
                buffer: buffer.raw,
                offset: 0,
            };
            ctx.submit_and_wait("test dynamics", |cmd| unsafe {
                gpu.record_step(ctx, cmd, frame % 3, (stream, 12), &desc)
            })
            .unwrap();
            for (i, r) in reference.iter_mut().enumerate() {
                // The world position as the pass computes it, in f32 (exact products, one
                // rounding), then everything after it in f64.
                let p = model.transform_point3(ps[i]).as_dvec3();
                let f = (gravity.as_dvec3(), wind.as_dvec3());
                r.step(&spring, p, f, (dt as f64, dt_prev as f64), bound);
            }
            let state = gpu.read_state().unwrap();
            for (g, r) in state.iter().zip(&reference) {
                let o = DVec3::new(g.offset[0] as f64, g.offset[1] as f64, g.offset[2] as f64);
                let e = (o - r.tip.offset).length();
                worst = f64::max(worst, e);
            }
            dt_prev = dt;
        }
        // The teleported vertex restarted: its tip is where the others' would be after the
        // same frames at rest, far from a swing of 10 units in one frame.
        assert!(reference[3].tip.offset.length() < 1.0);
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
            let desc = DynamicsFrame {
                model: Mat4::IDENTITY,
                dt,
                dt_prev: 0.016,
                gravity: Vec3::ZERO,
                wind: Vec3::ZERO,
            };
            let stream = Stream {
                buffer: buffer.raw,
                offset: 0,
            };
            ctx.submit_and_wait("test dynamics", |cmd| unsafe {
                gpu.record_step(ctx, cmd, frame, (stream, 12), &desc)
            })
            .unwrap();
        }
        for tip in gpu.read_state().unwrap() {
            assert_eq!(tip.offset, [0.0; 4]);
            assert_eq!(tip.velocity, [0.0; 4]);
        }
        ctx.destroy_buffer(buffer).unwrap();
        gpu.destroy(ctx).unwrap();
    });
}
