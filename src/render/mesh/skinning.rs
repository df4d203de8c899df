//! Linear blend skinning on the GPU (`shaders/mesh_skin.comp`): once per frame, the mesh in
//! bind space and each vertex's four influences, blended by the frame's joint matrices, are
//! written as posed positions, normals and tangents into the vertex streams the mesh renderer
//! reads (furprt's [`super::MeshUpload`] or a host's). The f64 reference is
//! [`crate::mesh::skin::Rig::skin`]; docs/characters.md has the formulas. A host that skins on
//! its own never creates one.
//!
//! # Recording contract
//! * [`GpuSkin::record`] per frame, outside any render pass, before
//!   [`super::MeshRenderer::record_prepare`]; the frame slot must not be in use by a frame in
//!   flight (its joint matrices and descriptors are rewritten).
//! * Entry: it records a barrier from the streams' earlier reads (vertex attribute input,
//!   vertex and compute storage reads) to its compute writes, so the previous frame's draws
//!   in the same queue may still be reading them when it is recorded.
//! * Exit: a barrier from its compute writes to vertex attribute input and vertex and compute
//!   storage reads: the rotation pass, the shells and the fins may follow at once.
//! * The output buffers need `STORAGE_BUFFER` usage; offsets and strides are multiples of 4.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use gpu_allocator::MemoryLocation;

use super::Stream;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::{whole_buffer, write};
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::mesh::skin::MAX_JOINTS;
use crate::mesh::Mesh;
use crate::render::resources::FRAMES_IN_FLIGHT;

/// `mesh_skin.comp`'s `BindVertex` (std430).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct BindVertex {
    position: [f32; 4],
    normal: [f32; 4],
    tangent: [f32; 4],
}

/// `mesh_skin.comp`'s `Influence` (std430).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Influence {
    joints: [u32; 4],
    weights: [f32; 4],
}

/// `mesh_skin.comp`'s push constants.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct SkinPush {
    streams: [u32; 4],
    more: [u32; 4],
}

const _: () = {
    assert!(std::mem::size_of::<BindVertex>() == 48);
    assert!(std::mem::size_of::<Influence>() == 32);
    assert!(std::mem::size_of::<SkinPush>() == 32);
};

/// What a [`GpuSkin`] is made from.
#[derive(Clone, Copy, Debug)]
pub struct SkinDesc<'a> {
    /// The mesh in bind space (positions, normals, tangents).
    pub bind: &'a Mesh,
    /// Per vertex: four indices into the frame's joint matrices, and their weights (finite,
    /// non-negative, a positive sum; they need not sum to 1: the pass divides by the sum).
    pub joints: &'a [[u16; 4]],
    pub weights: &'a [[f32; 4]],
    /// The joint matrices every frame passes (`1 ..= MAX_JOINTS`).
    pub joint_count: usize,
}

/// Where a frame's posed vertices go: three `vec3`/`vec4` streams and their byte strides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SkinTargets {
    pub position: Stream,
    pub position_stride: u32,
    pub normal: Stream,
    pub normal_stride: u32,
    pub tangent: Stream,
    pub tangent_stride: u32,
}

pub struct GpuSkin {
    bind: Option<Buffer>,
    influences: Option<Buffer>,
    /// Per frame slot: the joint matrices (host-visible).
    joints: Vec<Buffer>,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    vertices: u32,
    joint_count: usize,
}

fn destroyed() -> Error {
    crate::render::resources::destroyed("GpuSkin")
}

impl SkinDesc<'_> {
    fn check(&self) -> Result<()> {
        let n = self.bind.vertex_count();
        self.bind.validate("SkinDesc::bind")?;
        if self.joint_count == 0 || self.joint_count > MAX_JOINTS {
            return Err(Error::Argument {
                field: "SkinDesc::joint_count",
                value: self.joint_count.to_string(),
                allowed: format!("1 ..= {MAX_JOINTS}"),
            });
        }
        for (field, len) in [
            ("SkinDesc::joints", self.joints.len()),
            ("SkinDesc::weights", self.weights.len()),
        ] {
            if len != n {
                return Err(Error::Argument {
                    field,
                    value: format!("{len} values"),
                    allowed: format!("{n}, one per vertex"),
                });
            }
        }
        if let Some(v) =
            self.joints.iter().zip(self.weights).position(|(j, w)| {
                (0..4).any(|k| w[k] != 0.0 && usize::from(j[k]) >= self.joint_count)
            })
        {
            return Err(Error::Argument {
                field: "SkinDesc::joints",
                value: format!("joints[{v}] = {:?}", self.joints[v]),
                allowed: format!("indices below {} (joint_count)", self.joint_count),
            });
        }
        if let Some(v) = self.weights.iter().position(|w| {
            let sum: f32 = w.iter().sum();
            !w.iter().all(|x| x.is_finite() && *x >= 0.0) || !sum.is_finite() || sum <= 0.0
        }) {
            return Err(Error::Argument {
                field: "SkinDesc::weights",
                value: format!("weights[{v}] = {:?}", self.weights[v]),
                allowed: "finite, non-negative, a positive sum".into(),
            });
        }
        Ok(())
    }
}

impl GpuSkin {
    /// Uploads the bind mesh and the influences and builds the pass.
    pub fn new(ctx: &Context, desc: &SkinDesc<'_>) -> Result<GpuSkin> {
        desc.check()?;
        let mut s = GpuSkin {
            bind: None,
            influences: None,
            joints: vec![],
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            vertices: desc.bind.vertex_count() as u32,
            joint_count: desc.joint_count,
        };
        match s.create(ctx, desc) {
            Ok(()) => Ok(s),
            Err(e) => {
                let _ = s.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(&mut self, ctx: &Context, desc: &SkinDesc<'_>) -> Result<()> {
        let m = desc.bind;
        let bind: Vec<BindVertex> = (0..m.vertex_count())
            .map(|i| BindVertex {
                position: m.positions[i].extend(1.0).to_array(),
                normal: m.normals[i].extend(0.0).to_array(),
                tangent: m.tangents[i].to_array(),
            })
            .collect();
        let influences: Vec<Influence> = desc
            .joints
            .iter()
            .zip(desc.weights)
            .map(|(j, w)| Influence {
                // A zero weight's index is never read; clamped so the buffer holds no index
                // past the matrices.
                joints: [0, 1, 2, 3].map(|k| if w[k] == 0.0 { 0 } else { u32::from(j[k]) }),
                weights: *w,
            })
            .collect();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        self.bind = Some(ctx.create_upload(
            "furprt skin bind vertices",
            storage,
            bytemuck::cast_slice(&bind),
        )?);
        self.influences = Some(ctx.create_upload(
            "furprt skin influences",
            storage,
            bytemuck::cast_slice(&influences),
        )?);
        for i in 0..FRAMES_IN_FLIGHT {
            self.joints.push(ctx.create_buffer(&BufferDesc {
                name: &format!("furprt skin joint matrices {i}"),
                size: (desc.joint_count * 64) as u64,
                usage: storage,
                location: MemoryLocation::CpuToGpu,
            })?);
        }
        let t = vk::DescriptorType::STORAGE_BUFFER;
        let pipeline = ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt linear blend skinning",
            spirv: shaders::MESH_SKIN,
            bindings: &[t; 6],
            push_constant_bytes: std::mem::size_of::<SkinPush>() as u32,
            specialization: &[],
        })?;
        let layout = pipeline.set_layout;
        self.pipeline = Some(pipeline);
        let n = FRAMES_IN_FLIGHT as u32;
        self.pool = ctx.create_descriptor_pool("furprt skin descriptors", n, &[(t, 6 * n)])?;
        self.sets = ctx.allocate_descriptor_sets(self.pool, &vec![layout; n as usize])?;
        Ok(())
    }

    /// The vertices it skins.
    pub fn vertex_count(&self) -> u32 {
        self.vertices
    }

    /// Records the pass for frame slot `frame_slot`: the vertices blended by `joints` (one
    /// matrix per joint, `joint_count` of them) into `out` (see the recording contract).
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `ctx.device` in the recording state, outside a render
    ///   pass; the slot is not in use by a frame in flight.
    /// * `out`'s buffers hold `vertex_count` vertices at their offsets and strides and stay
    ///   alive until the pass completes.
    pub unsafe fn record(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        joints: &[Mat4],
        out: &SkinTargets,
        frame_slot: usize,
    ) -> Result<()> {
        crate::render::resources::check_slot("GpuSkin::record frame_slot", frame_slot)?;
        if joints.len() != self.joint_count || !joints.iter().all(|m| m.is_finite()) {
            return Err(Error::Argument {
                field: "GpuSkin::record joints",
                value: format!("{} matrices", joints.len()),
                allowed: format!("{} finite matrices (joint_count)", self.joint_count),
            });
        }
        let streams = [
            (
                "SkinTargets::position",
                out.position,
                out.position_stride,
                12,
            ),
            ("SkinTargets::normal", out.normal, out.normal_stride, 12),
            ("SkinTargets::tangent", out.tangent, out.tangent_stride, 16),
        ];
        for (field, s, stride, min) in streams {
            if s.offset % 4 != 0
                || stride % 4 != 0
                || stride < min
                || s.offset / 4 > u32::MAX as u64
            {
                return Err(Error::Argument {
                    field,
                    value: format!("offset {}, stride {stride}", s.offset),
                    allowed: format!("multiples of 4, the stride at least {min}"),
                });
            }
        }
        let (Some(bind), Some(inf), Some(p)) = (&self.bind, &self.influences, &self.pipeline)
        else {
            return Err(destroyed());
        };
        let floats: Vec<f32> = joints.iter().flat_map(|m| m.to_cols_array()).collect();
        self.joints[frame_slot].write(0, bytemuck::cast_slice(&floats))?;
        let info = whole_buffer;
        let (i_bind, i_inf, i_joints) = (
            info(bind.raw),
            info(inf.raw),
            info(self.joints[frame_slot].raw),
        );
        let (i_p, i_n, i_t) = (
            info(out.position.buffer),
            info(out.normal.buffer),
            info(out.tangent.buffer),
        );
        let set = self.sets[frame_slot];
        let t = vk::DescriptorType::STORAGE_BUFFER;
        let writes = [
            write(set, 0, t).buffer_info(&i_bind),
            write(set, 1, t).buffer_info(&i_inf),
            write(set, 2, t).buffer_info(&i_joints),
            write(set, 3, t).buffer_info(&i_p),
            write(set, 4, t).buffer_info(&i_n),
            write(set, 5, t).buffer_info(&i_t),
        ];
        let push = SkinPush {
            streams: [
                (out.position.offset / 4) as u32,
                out.position_stride / 4,
                (out.normal.offset / 4) as u32,
                out.normal_stride / 4,
            ],
            more: [
                (out.tangent.offset / 4) as u32,
                out.tangent_stride / 4,
                self.vertices,
                0,
            ],
        };
        let mut targets = vec![out.position.buffer];
        for b in [out.normal.buffer, out.tangent.buffer] {
            if !targets.contains(&b) {
                targets.push(b);
            }
        }
        let d = &ctx.device;
        // SAFETY: the caller's contract; the set is not in use; the infos outlive the call.
        unsafe {
            d.update_descriptor_sets(&writes, &[]);
            let before: Vec<_> = targets
                .iter()
                .map(|b| barrier::buffer(*b, Access::VertexAndStorageRead, Access::ComputeWrite))
                .collect();
            barrier::record(d, cmd, &before, &[]);
            p.record_dispatch(
                d,
                cmd,
                set,
                bytemuck::bytes_of(&push),
                [self.vertices.div_ceil(64), 1, 1],
            );
            let after: Vec<_> = targets
                .iter()
                .map(|b| barrier::buffer(*b, Access::ComputeWrite, Access::VertexAndStorageRead))
                .collect();
            barrier::record(d, cmd, &after, &[]);
        }
        Ok(())
    }

    /// Destroys everything it created (once the GPU is done with it).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        for b in [self.bind.take(), self.influences.take()]
            .into_iter()
            .flatten()
            .chain(self.joints.drain(..))
        {
            r = r.and(ctx.destroy_buffer(b));
        }
        if let Some(p) = self.pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        self.sets.clear();
        r
    }
}

impl crate::gpu::Destroy for GpuSkin {
    fn destroy(&mut self, ctx: &Context) -> Result<()> {
        GpuSkin::destroy(self, ctx)
    }
}
