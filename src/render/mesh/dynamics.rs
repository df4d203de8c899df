//! The fur tips' springs on the GPU (`shaders/dynamics.comp`; the f64 reference is
//! [`crate::fur::dynamics`], docs/dynamics.md): one state per vertex (its tip's offset and
//! velocity, its last two world positions or its last velocity), advanced once per frame from
//! the posed position stream (or the host's velocities), so the surface's own acceleration
//! (skinning, animation, a host's moving vertices) swings the fur; the wind's seeded
//! turbulence is evaluated at each vertex. The shells' and fins' vertex shaders read it
//! (`shaders/include/bend.glsl`).
//!
//! # Recording contract
//! * [`GpuDynamics::record_step`] per frame, outside any render pass, after the frame's
//!   position writes (visible to compute shader storage reads) and before the passes that
//!   read the state; `slot`'s descriptor set and uniforms must not be in use by a frame in
//!   flight.
//! * Entry: a barrier from the state's earlier reads and writes to its compute read and write.
//! * Exit: a barrier from its compute writes to vertex and compute storage reads.
//! * Host velocities ([`DynamicsFrame::velocities`]) need `STORAGE_BUFFER` usage, their
//!   writes visible to compute shader storage reads, like the positions.
//! * The position stream needs `STORAGE_BUFFER` usage; offsets and strides are multiples of 4.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::Stream;
use crate::error::{Error, Result};
use crate::fur::dynamics::{Spring, Wind, WIND_WAVES};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::{whole_buffer, write};
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::render::resources::FRAMES_IN_FLIGHT;

/// `dynamics.comp`'s `Tip` (std430): offset, velocity, the last and the previous world
/// positions (the last's w: positions seen).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTip {
    pub offset: [f32; 4],
    pub velocity: [f32; 4],
    pub last: [f32; 4],
    pub before: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<GpuTip>() == 64);

/// `dynamics.comp`'s uniform block (std140).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DynamicsUniform {
    model: [f32; 16],
    gravity: [f32; 4],
    wind: [f32; 4],
    spring: [f32; 4],
    counts: [u32; 4],
    host: [u32; 4],
    wave_k: [[f32; 4]; WIND_WAVES],
    wave_a: [[f32; 4]; WIND_WAVES],
}
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<DynamicsUniform>() == 240);
    assert!(offset_of!(DynamicsUniform, host) == 128);
    assert!(offset_of!(DynamicsUniform, wave_k) == 144);
    assert!(offset_of!(DynamicsUniform, wave_a) == 192);
};

/// One frame's timing and forcing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsFrame {
    /// This frame's and the previous frame's duration, seconds.
    pub dt: f32,
    pub dt_prev: f32,
    /// The wind's clock, seconds.
    pub time: f32,
    /// Per unit mass, world units / s².
    pub gravity: Vec3,
    pub wind: Wind,
    /// The host's per-vertex velocities (mesh space, turned by the model's linear part; 3
    /// floats at the stream's offset, `stride` bytes apart); `None`: furprt differences the
    /// posed positions.
    pub velocities: Option<(Stream, u32)>,
}

impl DynamicsFrame {
    /// A frame of `dt` seconds after one of `dt_prev` at `time`, under `gravity` alone.
    pub fn still(dt: f32, dt_prev: f32, time: f32, gravity: Vec3) -> DynamicsFrame {
        DynamicsFrame {
            dt,
            dt_prev,
            time,
            gravity,
            wind: Wind::CALM,
            velocities: None,
        }
    }

    fn check(&self) -> Result<()> {
        let times = [self.dt, self.dt_prev, self.time];
        if !(times.iter().all(|t| t.is_finite()) && self.dt >= 0.0 && self.dt_prev >= 0.0) {
            return Err(Error::Argument {
                field: "DynamicsFrame::dt",
                value: format!(
                    "{} (previous {}, time {})",
                    self.dt, self.dt_prev, self.time
                ),
                allowed: "finite, ≥ 0 seconds".into(),
            });
        }
        if !self.gravity.is_finite() || self.gravity.length() > 1e6 {
            return Err(Error::Argument {
                field: "mesh.dynamics.gravity",
                value: format!("{:?}", self.gravity.to_array()),
                allowed: "finite, |gravity| ≤ 1e6".into(),
            });
        }
        self.wind.check()?;
        if let Some((s, stride)) = self.velocities {
            if s.offset % 4 != 0 || stride % 4 != 0 || stride < 12 {
                return Err(Error::Argument {
                    field: "DynamicsFrame::velocities",
                    value: format!("offset {}, stride {stride}", s.offset),
                    allowed: "multiples of 4, a stride of at least 12 bytes".into(),
                });
            }
        }
        Ok(())
    }
}

pub struct GpuDynamics {
    state: Option<Buffer>,
    /// Per frame slot, the forcing (`DynamicsUniform`).
    frames: Vec<Buffer>,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    spring: Spring,
    /// A jump farther than this in one frame restarts a tip at rest (world units).
    teleport: f32,
    /// The next step clears the state first (at creation and after [`GpuDynamics::reset`]).
    pending_reset: bool,
    vertices: u32,
}

impl GpuDynamics {
    /// State for `vertices` vertices, in device memory, each restarting at its first step.
    pub fn new(ctx: &Context, spring: Spring, teleport: f32, vertices: u32) -> Result<GpuDynamics> {
        if vertices == 0 || !(teleport.is_finite() && teleport > 0.0) {
            return Err(Error::Argument {
                field: "GpuDynamics::new",
                value: format!("{vertices} vertices, teleport bound {teleport}"),
                allowed: "at least one vertex and a finite bound > 0".into(),
            });
        }
        let mut d = GpuDynamics {
            state: None,
            frames: vec![],
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            spring,
            teleport,
            vertices,
            pending_reset: true,
        };
        match d.create(ctx) {
            Ok(()) => Ok(d),
            Err(e) => {
                let _ = d.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(&mut self, ctx: &Context) -> Result<()> {
        // In device memory: the first step clears it (`pending_reset`).
        use vk::BufferUsageFlags as U;
        self.state = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt fur tip states",
            size: self.state_bytes(),
            usage: U::STORAGE_BUFFER | U::TRANSFER_DST | U::TRANSFER_SRC,
            location: MemoryLocation::GpuOnly,
        })?);
        let bytes = std::mem::size_of::<DynamicsUniform>() as u64;
        let usage = vk::BufferUsageFlags::UNIFORM_BUFFER;
        let name = "furprt fur tip forcing";
        crate::render::resources::frame_buffers(ctx, (name, bytes), usage, &mut self.frames)?;
        use vk::DescriptorType as T;
        let p = self
            .pipeline
            .insert(ctx.create_compute_pipeline(&ComputePipelineDesc {
                name: "furprt fur tip springs",
                spirv: shaders::DYNAMICS,
                bindings: &[
                    T::STORAGE_BUFFER,
                    T::STORAGE_BUFFER,
                    T::STORAGE_BUFFER,
                    T::UNIFORM_BUFFER,
                ],
                push_constant_bytes: 0,
                specialization: &[],
            })?);
        let layout = p.set_layout;
        let slots = FRAMES_IN_FLIGHT as u32;
        self.pool = ctx.create_descriptor_pool(
            "furprt fur tip spring descriptors",
            slots,
            &[(T::STORAGE_BUFFER, 3 * slots), (T::UNIFORM_BUFFER, slots)],
        )?;
        self.sets = ctx.allocate_descriptor_sets(self.pool, &[layout; FRAMES_IN_FLIGHT])?;
        Ok(())
    }

    /// Records one frame's step of every tip from the posed `positions` (`stride` bytes
    /// apart) placed by `model` (the recording contract).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a render pass; `positions` (and the frame's velocities)
    ///   are live storage buffers of at least the vertices given at creation; `slot`'s set
    ///   and uniforms are not in use by a frame in flight.
    pub unsafe fn record_step(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        slot: usize,
        (positions, stride): (Stream, u32),
        model: Mat4,
        frame: &DynamicsFrame,
    ) -> Result<()> {
        let (Some(state), Some(p)) = (&self.state, &self.pipeline) else {
            return Err(super::destroyed());
        };
        crate::render::resources::check_slot("GpuDynamics::record_step slot", slot)?;
        let (Some(&set), Some(uniform)) = (self.sets.get(slot), self.frames.get_mut(slot)) else {
            return Err(super::destroyed());
        };
        frame.check()?;
        if !model.is_finite() {
            return Err(Error::Argument {
                field: "GpuDynamics::record_step model",
                value: "a non-finite matrix".into(),
                allowed: "a finite transform".into(),
            });
        }
        let waves = frame.wind.waves();
        let (host, velocities) = match frame.velocities {
            Some((s, vs)) => ([1, (s.offset / 4) as u32, vs / 4, 0], s.buffer),
            // Not read: the positions stand in (every binding is written, `Quirks`).
            None => ([0; 4], positions.buffer),
        };
        let u = DynamicsUniform {
            model: model.to_cols_array(),
            gravity: frame.gravity.extend(frame.dt).to_array(),
            wind: frame.wind.mean.as_vec3().extend(frame.dt_prev).to_array(),
            spring: [
                self.spring.stiffness as f32,
                self.spring.damping as f32,
                self.teleport,
                frame.time,
            ],
            counts: [
                self.vertices,
                self.spring.substeps(frame.dt as f64),
                (positions.offset / 4) as u32,
                stride / 4,
            ],
            host,
            wave_k: waves.map(|w| w.k.as_vec3().extend(w.omega as f32).to_array()),
            wave_a: waves.map(|w| w.amplitude.as_vec3().extend(w.phase as f32).to_array()),
        };
        uniform.write(0, bytemuck::bytes_of(&u))?;
        let infos = [state.raw, positions.buffer, velocities, uniform.raw].map(whole_buffer);
        use vk::DescriptorType as T;
        let writes = [
            write(set, 0, T::STORAGE_BUFFER).buffer_info(&infos[0]),
            write(set, 1, T::STORAGE_BUFFER).buffer_info(&infos[1]),
            write(set, 2, T::STORAGE_BUFFER).buffer_info(&infos[2]),
            write(set, 3, T::UNIFORM_BUFFER).buffer_info(&infos[3]),
        ];
        let d = &ctx.device;
        let restart = std::mem::take(&mut self.pending_reset);
        unsafe {
            d.update_descriptor_sets(&writes, &[]);
            if restart {
                // Every tip unseen: each restarts in its static deflection below.
                let to_fill = Access::StorageRead;
                let fill = [barrier::buffer(state.raw, to_fill, Access::TransferWrite)];
                barrier::record(d, cmd, &fill, &[]);
                d.cmd_fill_buffer(cmd, state.raw, 0, vk::WHOLE_SIZE, 0);
            }
            let before = if restart {
                Access::TransferWrite
            } else {
                Access::StorageRead
            };
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(state.raw, before, Access::ComputeReadWrite)],
                &[],
            );
            let groups = [self.vertices.div_ceil(64), 1, 1];
            p.record_dispatch(d, cmd, set, &[], groups);
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(
                    state.raw,
                    Access::ComputeReadWrite,
                    Access::StorageRead,
                )],
                &[],
            );
        }
        Ok(())
    }

    /// The state buffer the shells and the rotation pass read (`bend.glsl`).
    pub(super) fn state_buffer(&self) -> Result<vk::Buffer> {
        self.state
            .as_ref()
            .map(|b| b.raw)
            .ok_or_else(super::destroyed)
    }

    /// The vertices this state holds.
    pub fn vertices(&self) -> u32 {
        self.vertices
    }

    /// Restarts every tip: the next [`GpuDynamics::record_step`] clears the state first, so
    /// each takes its static deflection. Touches nothing on the GPU now.
    pub fn reset(&mut self) {
        self.pending_reset = true;
    }

    fn state_bytes(&self) -> u64 {
        self.vertices as u64 * std::mem::size_of::<GpuTip>() as u64
    }

    /// Every tip's state after the last completed submission (copied out in a submission of
    /// its own, waited for).
    pub fn read_state(&self, ctx: &Context) -> Result<Vec<GpuTip>> {
        let s = self.state.as_ref().ok_or_else(super::destroyed)?;
        let name = "furprt fur tip states readback";
        let bytes = ctx.read_storage_buffer(name, s.raw, self.state_bytes())?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// Destroys everything this pass created (once the GPU is done with it).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        for b in self.state.take().into_iter().chain(self.frames.drain(..)) {
            result = result.and(ctx.destroy_buffer(b));
        }
        if let Some(p) = self.pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        self.sets.clear();
        result
    }
}
