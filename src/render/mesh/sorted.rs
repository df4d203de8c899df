//! The sorted order on the GPU (docs/meshes.md, "Three orders"): the mesh's clusters, and
//! each frame the mesh cut into depth slabs from their posed bounds (`shaders/cluster_slice.comp`),
//! drawn farthest first, each slab's shells innermost first, clipped to the slab.
//!
//! Invariants: cluster `c`'s triangles are `indices[first_index .. first_index + index_count]`
//! of the cluster-ordered index buffer; after [`SortedClusters::record_slice`], draw `k` of
//! `draws` covers every cluster whose fur can reach slab `k` (farthest first) from slab `k`'s
//! region of `sliced` (`k ×` the mesh's index count), and `planes` holds the slabs the
//! SLICED vertex shaders clip to (set 1 of the mesh pipeline layout).

use std::collections::HashMap;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::desc::{MeshBuffers, Stream};
use super::order::SortedDesc;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::mesh::clusters::Clusters;
use crate::mesh::edges::Edge;
use crate::render::resources::FRAMES_IN_FLIGHT;

/// The most clusters the slab pass holds in shared memory (`MAX_CLUSTERS` in
/// `cluster_slice.comp`).
pub const MAX_CLUSTERS: usize = 2048;

/// The depth slabs a sorted frame may cut the mesh into (`MAX_SLICES`).
pub const SLICES_RANGE: std::ops::RangeInclusive<u32> = 1..=32;

/// `SlicePush` in `cluster_slice.comp`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SlicePush {
    model: [f32; 16],
    /// x: the fur height.
    fur: [f32; 4],
    forward: [f32; 4],
    counts: [u32; 4],
    stream: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<SlicePush>() == 128);

/// `VkDrawIndexedIndirectCommand` and `VkDrawIndirectCommand`.
pub(super) const DRAW_BYTES: u64 = 20;
pub(super) const FIN_DRAW_BYTES: u64 = 16;

/// The fin records of `edges` grouped by the cluster of each edge's first face (`a, b, c0`),
/// and each cluster's `(first, count)` of them: a fin stands on its face's edge, so its fur
/// lies within that cluster's depth range.
pub(super) fn group_fins(
    edges: &[Edge],
    indices: &[u32],
    clusters: &Clusters,
) -> (Vec<[u32; 4]>, Vec<(u32, u32)>) {
    let key = |mut t: [u32; 3]| {
        t.sort_unstable();
        t
    };
    let mut tri_cluster = vec![0u32; indices.len() / 3];
    for (c, cl) in clusters.clusters.iter().enumerate() {
        for &t in &clusters.order[cl.first as usize..(cl.first + cl.count) as usize] {
            tri_cluster[t as usize] = c as u32;
        }
    }
    let mut face: HashMap<[u32; 3], u32> = HashMap::new();
    for (t, tri) in indices.chunks_exact(3).enumerate() {
        face.entry(key([tri[0], tri[1], tri[2]]))
            .or_insert(tri_cluster[t]);
    }
    let mut per: Vec<Vec<[u32; 4]>> = vec![vec![]; clusters.clusters.len()];
    for e in edges {
        let c = face.get(&key([e.a, e.b, e.c0])).copied().unwrap_or(0);
        per[c as usize].push(e.record());
    }
    let mut ranges = Vec::with_capacity(per.len());
    let mut records = Vec::with_capacity(edges.len());
    for p in per {
        ranges.push((records.len() as u32, p.len() as u32));
        records.extend(p);
    }
    (records, ranges)
}

pub(super) struct SortedClusters {
    indices: Option<Buffer>,
    records: Option<Buffer>,
    sliced: Option<Buffer>,
    pub(super) draws: Option<Buffer>,
    /// Per slab, the fin records it draws (`fin_count` each) and its fin draw.
    sliced_fins: Option<Buffer>,
    pub(super) fin_draws: Option<Buffer>,
    planes: Option<Buffer>,
    offsets: Option<Buffer>,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    /// Set 1 of the mesh pipelines: the slabs' planes.
    pub(super) set_layout: vk::DescriptorSetLayout,
    pub(super) planes_set: vk::DescriptorSet,
    /// Clusters, and the mesh's indices.
    pub(super) count: u32,
    index_count: u32,
    fin_count: u32,
    /// Depth slabs per frame.
    pub(super) slices: u32,
}

impl SortedClusters {
    /// Uploads `clusters` of `desc.geometry` and makes the per-frame buffers; `fins`: each
    /// cluster's range of the fin records ([`group_fins`]; empty without fins).
    pub(super) fn new(
        ctx: &Context,
        desc: &SortedDesc<'_>,
        clusters: &Clusters,
        fins: &[(u32, u32)],
    ) -> Result<SortedClusters> {
        let n = clusters.clusters.len();
        if n > MAX_CLUSTERS {
            return Err(Error::Argument {
                field: "SortedDesc::max_triangles",
                value: format!("{} ({n} clusters)", desc.max_triangles),
                allowed: format!("enough triangles per cluster for at most {MAX_CLUSTERS}"),
            });
        }
        if !SLICES_RANGE.contains(&desc.slices) {
            return Err(Error::Argument {
                field: "render.order_slices",
                value: desc.slices.to_string(),
                allowed: format!("{}..={}", SLICES_RANGE.start(), SLICES_RANGE.end()),
            });
        }
        if !ctx.shader_clip_distance {
            return Err(Error::DeviceLimit {
                field: "render.order".into(),
                what: "the sorted order's depth slabs (clip distances)".into(),
                needed: 1,
                limit: "shaderClipDistance",
                max: 0,
            });
        }
        let ind = desc.geometry.indices;
        let mut s = SortedClusters {
            indices: None,
            records: None,
            sliced: None,
            draws: None,
            sliced_fins: None,
            fin_draws: None,
            planes: None,
            offsets: None,
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            set_layout: vk::DescriptorSetLayout::null(),
            planes_set: vk::DescriptorSet::null(),
            count: n as u32,
            index_count: ind.len() as u32,
            fin_count: fins.iter().map(|f| f.1).sum(),
            slices: desc.slices,
        };
        let ordered: Vec<u32> = clusters
            .order
            .iter()
            .flat_map(|&t| ind[3 * t as usize..3 * t as usize + 3].iter().copied())
            .collect();
        let records: Vec<[u32; 4]> = clusters
            .clusters
            .iter()
            .enumerate()
            .map(|(c, cl)| {
                let (f0, fc) = fins.get(c).copied().unwrap_or((0, 0));
                [3 * cl.first, 3 * cl.count, f0, fc]
            })
            .collect();
        match s.create(ctx, &ordered, &records) {
            Ok(()) => Ok(s),
            Err(e) => {
                let _ = s.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(&mut self, ctx: &Context, ordered: &[u32], records: &[[u32; 4]]) -> Result<()> {
        use vk::BufferUsageFlags as U;
        let k = self.slices as u64;
        let gpu = |name, size, usage| {
            ctx.create_buffer(&BufferDesc {
                name,
                size,
                usage,
                location: MemoryLocation::GpuOnly,
            })
        };
        self.indices = Some(ctx.create_upload(
            "furprt mesh cluster-ordered indices",
            U::STORAGE_BUFFER,
            bytemuck::cast_slice(ordered),
        )?);
        self.records = Some(ctx.create_upload(
            "furprt mesh cluster records",
            U::STORAGE_BUFFER,
            bytemuck::cast_slice(records),
        )?);
        let sliced = 4 * k * self.index_count.max(1) as u64;
        self.sliced = Some(gpu(
            "furprt mesh slab indices",
            sliced,
            U::STORAGE_BUFFER | U::INDEX_BUFFER,
        )?);
        self.draws = Some(gpu(
            "furprt mesh slab draws",
            DRAW_BYTES * k,
            U::STORAGE_BUFFER | U::INDIRECT_BUFFER,
        )?);
        self.sliced_fins = Some(gpu(
            "furprt mesh slab fins",
            4 * k * self.fin_count.max(1) as u64,
            U::STORAGE_BUFFER,
        )?);
        self.fin_draws = Some(gpu(
            "furprt mesh slab fin draws",
            FIN_DRAW_BYTES * k,
            U::STORAGE_BUFFER | U::INDIRECT_BUFFER,
        )?);
        // The forward direction, the anchor, then the slabs.
        self.planes = Some(gpu(
            "furprt mesh slab planes",
            16 * (k + 2),
            U::STORAGE_BUFFER,
        )?);
        self.offsets = Some(gpu(
            "furprt mesh slab offsets",
            2 * 4 * k * self.count as u64,
            U::STORAGE_BUFFER,
        )?);
        use vk::DescriptorType as T;
        let p = self
            .pipeline
            .insert(ctx.create_compute_pipeline(&ComputePipelineDesc {
                name: "furprt mesh depth slabs",
                spirv: shaders::CLUSTER_SLICE,
                bindings: &[T::STORAGE_BUFFER; 9],
                push_constant_bytes: std::mem::size_of::<SlicePush>() as u32,
                specialization: &[],
            })?);
        let layout = p.set_layout;
        // The planes, and the slabs' fins (the fins' vertex shader reads its slab's list).
        self.set_layout = ctx.create_set_layout(
            "furprt mesh slab planes set layout",
            &[(T::STORAGE_BUFFER, vk::ShaderStageFlags::VERTEX); 2],
        )?;
        let slots = FRAMES_IN_FLIGHT as u32;
        self.pool = ctx.create_descriptor_pool(
            "furprt mesh depth slab descriptors",
            slots + 1,
            &[(T::STORAGE_BUFFER, 9 * slots + 2)],
        )?;
        let mut layouts = vec![layout; FRAMES_IN_FLIGHT];
        layouts.push(self.set_layout);
        let mut sets = ctx.allocate_descriptor_sets(self.pool, &layouts)?;
        self.planes_set = sets.pop().unwrap_or_default();
        self.sets = sets;
        let raw = |b: &Option<Buffer>| b.as_ref().map_or(vk::Buffer::null(), |b| b.raw);
        let planes = crate::gpu::descriptors::whole_buffer(raw(&self.planes));
        let fins = crate::gpu::descriptors::whole_buffer(raw(&self.sliced_fins));
        let w = [
            crate::gpu::descriptors::write(self.planes_set, 0, T::STORAGE_BUFFER)
                .buffer_info(&planes),
            crate::gpu::descriptors::write(self.planes_set, 1, T::STORAGE_BUFFER)
                .buffer_info(&fins),
        ];
        // SAFETY: the set was just allocated and is in use by nothing.
        unsafe { ctx.device.update_descriptor_sets(&w, &[]) };
        Ok(())
    }

    /// The slabs' index buffer (bound for the slab draws).
    pub(super) fn index_buffer(&self) -> Result<vk::Buffer> {
        self.sliced
            .as_ref()
            .map(|b| b.raw)
            .ok_or_else(super::destroyed)
    }

    /// Records the frame's slabs of the posed clusters placed by `model`, seen looking along
    /// `forward` (world), their draws of `instances` shells each; `(fur_height, bend)`: the
    /// fur's reach past the surface, which cuts the slabs, and bent fur's further reach across
    /// it, which only adds clusters to slabs (so still fur keeps the slabs of no bend). Outside
    /// rendering; the host's position writes are visible to compute shaders (the recording
    /// contract).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; `slot`'s set is not in use by a frame in
    ///   flight; `mesh`'s position stream is a live storage buffer.
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn record_slice(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        slot: usize,
        mesh: &MeshBuffers,
        position_stride: u32,
        (model, forward): (glam::Mat4, glam::Vec3),
        (fur_height, bend): (f32, f32),
        instances: u32,
    ) -> Result<()> {
        let (Some(p), Some(ind), Some(rec), Some(sliced), Some(draws), Some(planes), Some(offsets)) = (
            &self.pipeline,
            &self.indices,
            &self.records,
            &self.sliced,
            &self.draws,
            &self.planes,
            &self.offsets,
        ) else {
            return Err(super::destroyed());
        };
        let (Some(fins), Some(fin_draws)) = (&self.sliced_fins, &self.fin_draws) else {
            return Err(super::destroyed());
        };
        let set = self.sets[slot];
        let Stream { buffer, offset } = mesh.position;
        use crate::gpu::descriptors::{whole_buffer, write};
        use vk::DescriptorType as T;
        let infos = [
            buffer,
            rec.raw,
            ind.raw,
            sliced.raw,
            draws.raw,
            planes.raw,
            offsets.raw,
            fins.raw,
            fin_draws.raw,
        ]
        .map(whole_buffer);
        let writes: Vec<_> = infos
            .iter()
            .enumerate()
            .map(|(b, i)| write(set, b as u32, T::STORAGE_BUFFER).buffer_info(i))
            .collect();
        let mut push = SlicePush {
            model: model.to_cols_array(),
            fur: [fur_height.abs(), bend.abs(), 0.0, 0.0],
            forward: forward.normalize_or_zero().extend(0.0).to_array(),
            counts: [self.count, self.slices, instances, 0],
            stream: [
                (offset / 4) as u32,
                position_stride / 4,
                self.index_count,
                self.fin_count,
            ],
        };
        let d = &ctx.device;
        let read = |b: &Buffer, next| barrier::buffer(b.raw, Access::StorageRead, next);
        unsafe {
            d.update_descriptor_sets(&writes, &[]);
            // The previous frame's draws read what is rewritten here.
            barrier::record(
                d,
                cmd,
                &[
                    barrier::buffer(draws.raw, Access::IndirectRead, Access::ComputeWrite),
                    barrier::buffer(sliced.raw, Access::IndexRead, Access::ComputeWrite),
                    barrier::buffer(fin_draws.raw, Access::IndirectRead, Access::ComputeWrite),
                    read(fins, Access::ComputeWrite),
                    read(planes, Access::ComputeWrite),
                    barrier::buffer(offsets.raw, Access::ComputeRead, Access::ComputeWrite),
                ],
                &[],
            );
            p.record_dispatch(d, cmd, set, bytemuck::bytes_of(&push), [1, 1, 1]);
            // Pass 1 reads the offsets pass 0 wrote.
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(
                    offsets.raw,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                )],
                &[],
            );
            push.counts[3] = 1;
            p.record_dispatch(d, cmd, set, bytemuck::bytes_of(&push), [self.count, 1, 1]);
            barrier::record(
                d,
                cmd,
                &[
                    barrier::buffer(draws.raw, Access::ComputeWrite, Access::IndirectRead),
                    barrier::buffer(sliced.raw, Access::ComputeWrite, Access::IndexRead),
                    barrier::buffer(fin_draws.raw, Access::ComputeWrite, Access::IndirectRead),
                    barrier::buffer(fins.raw, Access::ComputeWrite, Access::StorageRead),
                    barrier::buffer(planes.raw, Access::ComputeWrite, Access::StorageRead),
                ],
                &[],
            );
        }
        Ok(())
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        for b in [
            self.indices.take(),
            self.records.take(),
            self.sliced.take(),
            self.draws.take(),
            self.sliced_fins.take(),
            self.fin_draws.take(),
            self.planes.take(),
            self.offsets.take(),
        ]
        .into_iter()
        .flatten()
        {
            result = result.and(ctx.destroy_buffer(b));
        }
        if let Some(p) = self.pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        // SAFETY: created here (or null); the GPU is done with it.
        unsafe {
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None)
        };
        self.set_layout = vk::DescriptorSetLayout::null();
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        self.sets.clear();
        result
    }
}
