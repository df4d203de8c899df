//! The fur tips' springs on the GPU (`shaders/dynamics.comp`; the f64 reference is
//! [`crate::fur::dynamics`], docs/dynamics.md): one state per vertex (its tip's offset and
//! velocity, its last two world positions), advanced once per frame from the posed position
//! stream, so the surface's own acceleration (skinning, animation, a host's moving vertices)
//! swings the fur. The shells do not read it yet.
//!
//! # Recording contract
//! * [`GpuDynamics::record_step`] per frame, outside any render pass, after the frame's
//!   position writes (visible to compute shader storage reads) and before the passes that
//!   read the state; `slot`'s descriptor set must not be in use by a frame in flight.
//! * Entry: a barrier from the state's earlier reads and writes to its compute read and write.
//! * Exit: a barrier from its compute writes to vertex and compute storage reads.
//! * The position stream needs `STORAGE_BUFFER` usage; offsets and strides are multiples of 4.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::Stream;
use crate::error::{Error, Result};
use crate::fur::dynamics::Spring;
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

/// `dynamics.comp`'s push constants.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DynamicsPush {
    model: [f32; 16],
    gravity: [f32; 4],
    wind: [f32; 4],
    spring: [f32; 4],
    counts: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<DynamicsPush>() == 128);

/// One frame's forcing and timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsFrame {
    /// Mesh → world.
    pub model: Mat4,
    /// This frame's and the previous frame's duration, seconds.
    pub dt: f32,
    pub dt_prev: f32,
    /// Per unit mass, world units / s².
    pub gravity: Vec3,
    pub wind: Vec3,
}

pub struct GpuDynamics {
    state: Option<Buffer>,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    spring: Spring,
    /// A jump farther than this in one frame restarts a tip at rest (world units).
    teleport: f32,
    vertices: u32,
}

impl GpuDynamics {
    /// State for `vertices` vertices at rest (host-visible, so tests can read it).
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
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            spring,
            teleport,
            vertices,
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
        let bytes = vec![0u8; self.vertices as usize * std::mem::size_of::<GpuTip>()];
        let mut state = ctx.create_buffer(&BufferDesc {
            name: "furprt fur tip states",
            size: bytes.len() as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuToCpu,
        })?;
        let written = state.write(0, &bytes);
        self.state = Some(state);
        written?;
        use vk::DescriptorType as T;
        let p = self
            .pipeline
            .insert(ctx.create_compute_pipeline(&ComputePipelineDesc {
                name: "furprt fur tip springs",
                spirv: shaders::DYNAMICS,
                bindings: &[T::STORAGE_BUFFER; 2],
                push_constant_bytes: std::mem::size_of::<DynamicsPush>() as u32,
                specialization: &[],
            })?);
        let layout = p.set_layout;
        let slots = FRAMES_IN_FLIGHT as u32;
        self.pool = ctx.create_descriptor_pool(
            "furprt fur tip spring descriptors",
            slots,
            &[(T::STORAGE_BUFFER, 2 * slots)],
        )?;
        self.sets = ctx.allocate_descriptor_sets(self.pool, &[layout; FRAMES_IN_FLIGHT])?;
        Ok(())
    }

    /// Records one frame's step of every tip from the posed `positions` (`stride` bytes
    /// apart; the recording contract).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a render pass; `positions` is a live storage buffer of at
    ///   least the vertices given at creation; `slot`'s set is not in use by a frame in flight.
    pub unsafe fn record_step(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        slot: usize,
        (positions, stride): (Stream, u32),
        frame: &DynamicsFrame,
    ) -> Result<()> {
        let (Some(state), Some(p)) = (&self.state, &self.pipeline) else {
            return Err(super::destroyed());
        };
        let set = *self.sets.get(slot).ok_or_else(|| Error::Argument {
            field: "GpuDynamics::record_step slot",
            value: slot.to_string(),
            allowed: format!("0..{FRAMES_IN_FLIGHT}"),
        })?;
        if !(frame.dt.is_finite() && frame.dt >= 0.0 && frame.dt_prev.is_finite()) {
            return Err(Error::Argument {
                field: "DynamicsFrame::dt",
                value: format!("{} (previous {})", frame.dt, frame.dt_prev),
                allowed: "finite, ≥ 0 seconds".into(),
            });
        }
        let infos = [state.raw, positions.buffer].map(whole_buffer);
        let writes = [
            write(set, 0, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&infos[0]),
            write(set, 1, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&infos[1]),
        ];
        let push = DynamicsPush {
            model: frame.model.to_cols_array(),
            gravity: frame.gravity.extend(frame.dt).to_array(),
            wind: frame.wind.extend(frame.dt_prev).to_array(),
            spring: [
                self.spring.stiffness as f32,
                self.spring.damping as f32,
                self.teleport,
                0.0,
            ],
            counts: [
                self.vertices,
                self.spring.substeps(frame.dt as f64),
                (positions.offset / 4) as u32,
                stride / 4,
            ],
        };
        let d = &ctx.device;
        unsafe {
            d.update_descriptor_sets(&writes, &[]);
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(
                    state.raw,
                    Access::StorageRead,
                    Access::ComputeReadWrite,
                )],
                &[],
            );
            let groups = [self.vertices.div_ceil(64), 1, 1];
            p.record_dispatch(d, cmd, set, bytemuck::bytes_of(&push), groups);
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

    /// Every tip's state after the last completed submission.
    pub fn read_state(&self) -> Result<Vec<GpuTip>> {
        let s = self.state.as_ref().ok_or_else(super::destroyed)?;
        let bytes = s.read()?;
        Ok(bytemuck::pod_collect_to_vec(
            &bytes[..self.vertices as usize * std::mem::size_of::<GpuTip>()],
        ))
    }

    /// Destroys everything this pass created (once the GPU is done with it).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        if let Some(b) = self.state.take() {
            result = ctx.destroy_buffer(b);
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
