//! The sweep's pass: `bake_sweep.comp`, one dispatch per shell and direction batch, each
//! invocation a quad of 4 texels adjacent in x, reading its batch's headers, pieces and SH
//! rows through uniform windows and the finished shells through the rings (`bake::sweep` has
//! the method; `plan.rs` packs what this pass uploads).

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::abi::{BakePush, SweepPush, FLAG_FIRST_BATCH, FLAG_LAST_BATCH, WORKGROUP};
use super::limits::BakeSizes;
use super::plan::{sweep_invocations, SweepBatch, SweepPlan};
use super::{destroyed, Inputs, Targets};
use crate::error::Result;
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::scene::Storage;

/// What only the sweep creates.
pub(super) struct SweepPass {
    pub(super) pipeline: Option<ComputePipeline>,
    /// The pipeline for batches with truncation windows (`WINDOWS`), built only when a batch
    /// has them.
    pub(super) window_pipeline: Option<ComputePipeline>,
    /// One set per batch (each binds its batch's uniform windows).
    pub(super) sets: Vec<vk::DescriptorSet>,
    /// Per-direction pattern headers, pattern pieces, and the rings of finished
    /// transmittances (or optical depths), with the texel view the rings are read through.
    pub(super) meta: Option<Buffer>,
    pub(super) pieces: Option<Buffer>,
    pub(super) paths: Option<Buffer>,
    pub(super) paths_view: vk::BufferView,
    pub(super) batches: Vec<SweepBatch>,
    /// Zero shells below and above the tiled density (see `SweepPlan`).
    pub(super) pad_shells: u32,
    pub(super) ubo_bytes: u64,
    pub(super) ring_quads: bool,
}

const BINDINGS: &[vk::DescriptorType] = &[
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
    vk::DescriptorType::STORAGE_BUFFER,
    vk::DescriptorType::STORAGE_IMAGE,
    vk::DescriptorType::STORAGE_BUFFER,
    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
];

impl SweepPass {
    /// The pass of `plan`, nothing created yet.
    pub(super) fn of(plan: &SweepPlan) -> SweepPass {
        SweepPass {
            pipeline: None,
            window_pipeline: None,
            sets: vec![],
            meta: None,
            pieces: None,
            paths: None,
            paths_view: vk::BufferView::null(),
            batches: plan.batches.clone(),
            pad_shells: plan.pad_shells,
            ubo_bytes: plan.ubo_bytes,
            ring_quads: plan.ring_quads,
        }
    }

    /// Its buffers, sized by `sz`.
    pub(super) fn create_buffers(&mut self, ctx: &Context, sz: &BakeSizes) -> Result<()> {
        let uniform_dst = vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        self.meta = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt sweep directions",
            size: sz.sweep_meta,
            usage: uniform_dst,
            location: MemoryLocation::GpuOnly,
        })?);
        self.pieces = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt sweep patterns",
            size: sz.sweep_pieces,
            usage: uniform_dst,
            location: MemoryLocation::GpuOnly,
        })?);
        let paths = ctx.create_buffer(&BufferDesc {
            name: "furprt sweep transmittance rings",
            size: sz.sweep_paths,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            location: MemoryLocation::GpuOnly,
        })?;
        self.paths = Some(paths);
        Ok(())
    }

    /// The texel view the rings are read through (a quad at a time where W is a multiple of 4).
    pub(super) fn create_view(&mut self, ctx: &Context) -> Result<()> {
        let paths = self.paths.as_ref().ok_or_else(destroyed)?;
        let ring_format = if self.ring_quads {
            vk::Format::R32G32B32A32_SFLOAT
        } else {
            vk::Format::R32_SFLOAT
        };
        self.paths_view = ctx.create_texel_view(paths, ring_format, "furprt sweep rings view")?;
        Ok(())
    }

    /// Its pipelines for `k` coefficients (the windowed one only where a batch has windows).
    pub(super) fn create_pipelines(
        &mut self,
        ctx: &Context,
        k: usize,
        storage: Storage,
    ) -> Result<()> {
        let spec = [
            k as u32,
            (self.ubo_bytes / 16) as u32,
            u32::from(self.ring_quads),
            0,
        ];
        let mut window_spec = spec;
        window_spec[3] = 1;
        let desc = |name, spec| ComputePipelineDesc {
            name,
            spirv: match storage {
                Storage::F16 => shaders::SWEEP_RGBA16F,
                Storage::F32 => shaders::SWEEP_RGBA32F,
            },
            bindings: BINDINGS,
            push_constant_bytes: std::mem::size_of::<SweepPush>() as u32,
            specialization: spec,
        };
        let main_desc = desc("furprt bake (sweep)", &spec);
        if self.batches.iter().any(|b| b.windows) {
            // The two pipelines compile on two threads: a driver that compiles at creation
            // (llvmpipe: about 1.2 s of LLVM each with a cold shader cache) then takes the
            // time of one. Pipeline creation is free-threaded, and so is the context's pipeline
            // cache (created without EXTERNALLY_SYNCHRONIZED; a host's must be too).
            let window_desc = desc("furprt bake (sweep, windows)", &window_spec);
            let (main, window) = std::thread::scope(|scope| {
                let window = scope.spawn(|| ctx.create_compute_pipeline(&window_desc));
                let main = ctx.create_compute_pipeline(&main_desc);
                // A panic on the other thread is passed on as it was, not made here.
                let window = window
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                (main, window)
            });
            // Each one created is kept, so `destroy` frees it whatever the other did.
            let main = main.map(|p| self.pipeline = Some(p));
            let window = window.map(|p| self.window_pipeline = Some(p));
            main?;
            window?;
        } else {
            self.pipeline = Some(ctx.create_compute_pipeline(&main_desc)?);
        }
        Ok(())
    }

    /// Sets this pass binds: one per batch.
    pub(super) fn set_count(&self) -> u32 {
        self.batches.len() as u32
    }

    /// Points each batch's set at its uniform windows and at the bake's inputs.
    pub(super) fn write_sets(
        &mut self,
        ctx: &Context,
        sets: &[vk::DescriptorSet],
        inputs: &Inputs<'_>,
    ) -> Result<()> {
        self.sets = sets.to_vec();
        let (Some(meta), Some(pieces), Some(paths)) = (&self.meta, &self.pieces, &self.paths)
        else {
            return Err(destroyed());
        };
        use vk::DescriptorType as T;
        let info = |b: &Buffer, offset: u64, range: u64| {
            [vk::DescriptorBufferInfo::default()
                .buffer(b.raw)
                .offset(offset)
                .range(range)]
        };
        let ubo = self.ubo_bytes;
        let (i_paths, i_acc) = (
            info(paths, 0, vk::WHOLE_SIZE),
            info(inputs.accumulator, 0, vk::WHOLE_SIZE),
        );
        let i_image = inputs.image_info();
        // Each batch's three uniform windows.
        let windows: Vec<[[vk::DescriptorBufferInfo; 1]; 3]> = self
            .batches
            .iter()
            .map(|b| {
                [
                    info(meta, b.meta_at, ubo),
                    info(pieces, b.pieces_at, ubo),
                    info(inputs.ytab, b.table_at, ubo),
                ]
            })
            .collect();
        let views = [[inputs.density_view], [self.paths_view]];
        let mut writes = vec![];
        for (set, w) in self.sets.iter().zip(&windows) {
            let set = *set;
            ctx.name(set, "furprt bake set");
            writes.extend([
                write(set, 0, T::UNIFORM_BUFFER).buffer_info(&w[0]),
                write(set, 1, T::UNIFORM_BUFFER).buffer_info(&w[1]),
                write(set, 2, T::UNIFORM_BUFFER).buffer_info(&w[2]),
                write(set, 3, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&views[0]),
                write(set, 4, T::STORAGE_BUFFER).buffer_info(&i_paths),
                write(set, 5, T::STORAGE_IMAGE).image_info(&i_image),
                write(set, 6, T::STORAGE_BUFFER).buffer_info(&i_acc),
                write(set, 7, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&views[1]),
            ]);
        }
        // SAFETY: every handle written is alive and owned by this bake.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Records the copies of the headers and pieces from the staging buffer (they follow the
    /// directions and the density there, from byte `at`), and returns their barriers.
    ///
    /// # Safety
    /// * As for `GpuBake::record_upload`.
    pub(super) unsafe fn record_upload(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        staging: &Buffer,
        at: u64,
    ) -> Result<[vk::BufferMemoryBarrier2<'static>; 2]> {
        let (Some(meta), Some(pieces)) = (&self.meta, &self.pieces) else {
            return Err(destroyed());
        };
        let d = &ctx.device;
        unsafe {
            d.cmd_copy_buffer(
                cmd,
                staging.raw,
                meta.raw,
                &[vk::BufferCopy::default().src_offset(at).size(meta.size)],
            );
            d.cmd_copy_buffer(
                cmd,
                staging.raw,
                pieces.raw,
                &[vk::BufferCopy::default()
                    .src_offset(at + meta.size)
                    .size(pieces.size)],
            );
        }
        Ok([
            barrier::buffer(meta.raw, Access::TransferWrite, Access::ComputeUniformRead),
            barrier::buffer(
                pieces.raw,
                Access::TransferWrite,
                Access::ComputeUniformRead,
            ),
        ])
    }

    pub(super) fn num_chunks(&self, shells: u32) -> u64 {
        self.batches.len() as u64 * shells as u64
    }

    /// Texel × direction pairs of step `i` (one shell of its batch's directions).
    pub(super) fn chunk_marches(&self, i: u64, dims: [u32; 3]) -> u64 {
        let plane = dims[0] as u64 * dims[1] as u64;
        let b = (i / dims[2].max(1) as u64) as usize;
        self.batches.get(b).map_or(0, |b| plane * b.count as u64)
    }

    /// One dispatch: batch `i / shells`, step `i % shells` of its shell order.
    ///
    /// # Safety
    /// * As for `GpuBake::record_chunk`, with `i` in range.
    pub(super) unsafe fn record_step(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        i: u64,
        base: &BakePush,
        targets: Targets<'_>,
    ) -> Result<()> {
        let (dims, absorption) = (base.dims, base.absorption);
        let (acc, image) = (targets.accumulator, targets.image);
        let paths = self.paths.as_ref().ok_or_else(destroyed)?;
        let shells = dims[2];
        let (b, step) = ((i / shells as u64) as usize, (i % shells as u64) as u32);
        let batch = *self.batches.get(b).ok_or_else(destroyed)?;
        let set = *self.sets.get(b).ok_or_else(destroyed)?;
        let shell = if batch.up { shells - 1 - step } else { step };
        let mut flags = 0;
        if b == 0 {
            flags |= FLAG_FIRST_BATCH;
        }
        if b + 1 == self.batches.len() {
            flags |= FLAG_LAST_BATCH;
        }
        let push = SweepPush {
            dims,
            shell,
            up: u32::from(batch.up),
            row_base: batch.row_base,
            dir_count: batch.count,
            pad_shells: self.pad_shells,
            absorption,
            flags,
        };
        let pipeline = if batch.windows {
            self.window_pipeline.as_ref()
        } else {
            self.pipeline.as_ref()
        }
        .ok_or_else(destroyed)?;
        let d = &ctx.device;
        unsafe {
            // Each step reads ring slots earlier steps wrote and overwrites one an earlier step
            // read; batches revisit the accumulator; the image is written shell by shell.
            let mut buffers = vec![barrier::buffer(
                paths.raw,
                Access::ComputeTexelReadStorageWrite,
                Access::ComputeTexelReadStorageWrite,
            )];
            if self.batches.len() > 1 {
                buffers.push(barrier::buffer(
                    acc.raw,
                    Access::ComputeReadWrite,
                    Access::ComputeReadWrite,
                ));
            }
            barrier::record(
                d,
                cmd,
                &buffers,
                &[barrier::image(
                    image.raw,
                    Access::ComputeWrite,
                    Access::ComputeWrite,
                )],
            );
            let invocations = sweep_invocations(dims[0] as usize, dims[1] as usize) as u32;
            pipeline.record_dispatch(
                d,
                cmd,
                set,
                bytemuck::bytes_of(&push),
                [invocations.div_ceil(WORKGROUP), 1, 1],
            );
        }
        Ok(())
    }

    /// Frees the rings' view and the headers, pieces and rings; the first error is kept.
    pub(super) fn release_working(&mut self, ctx: &Context) -> Result<()> {
        ctx.destroy_texel_view(std::mem::replace(
            &mut self.paths_view,
            vk::BufferView::null(),
        ));
        let mut first_err = Ok(());
        for b in [self.meta.take(), self.pieces.take(), self.paths.take()]
            .into_iter()
            .flatten()
        {
            first_err = first_err.and(ctx.destroy_buffer(b));
        }
        first_err
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let r = self.release_working(ctx);
        for p in [self.pipeline.take(), self.window_pipeline.take()]
            .into_iter()
            .flatten()
        {
            ctx.destroy_compute_pipeline(p);
        }
        r
    }
}
