//! The march's pass: `bake.comp`, one invocation per voxel marching toward every direction
//! (eq. 4) and summing `Σ_d T·ytab[d]` in registers, recorded in chunks of whole voxels.

use ash::vk;

use super::abi::{BakePush, FLAG_FIRST_BATCH, FLAG_LAST_BATCH, WORKGROUP};
use super::{destroyed, Inputs, Targets};
use crate::error::Result;
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::scene::Storage;

/// What only the march creates: its pipeline, its one set, and the SH table's texel view.
pub(super) struct MarchPass {
    pub(super) pipeline: Option<ComputePipeline>,
    pub(super) set: vk::DescriptorSet,
    /// The SH table, read through an `r32f` texel view.
    pub(super) ytab_view: vk::BufferView,
    /// Directions per dispatch (all of them unless the driver caps loop iterations).
    pub(super) dir_batch: u32,
    /// Voxels per chunk (`limits::chunk_voxels`).
    pub(super) chunk_voxels: u64,
}

const BINDINGS: &[vk::DescriptorType] = &[
    vk::DescriptorType::STORAGE_BUFFER,
    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
    vk::DescriptorType::STORAGE_IMAGE,
    vk::DescriptorType::STORAGE_BUFFER,
];

impl MarchPass {
    /// The SH table's texel view.
    pub(super) fn create_view(&mut self, ctx: &Context, ytab: &Buffer) -> Result<()> {
        self.ytab_view =
            ctx.create_texel_view(ytab, vk::Format::R32_SFLOAT, "furprt march SH table view")?;
        Ok(())
    }

    /// The pipeline for `k` coefficients (only this K is compiled).
    pub(super) fn create_pipeline(
        &mut self,
        ctx: &Context,
        k: usize,
        storage: Storage,
    ) -> Result<()> {
        let spec = [k as u32];
        self.pipeline = Some(ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt bake (march)",
            spirv: match storage {
                Storage::F16 => shaders::BAKE_RGBA16F,
                Storage::F32 => shaders::BAKE_RGBA32F,
            },
            bindings: BINDINGS,
            push_constant_bytes: std::mem::size_of::<BakePush>() as u32,
            specialization: &spec,
        })?);
        Ok(())
    }

    /// Sets this pass binds: one.
    pub(super) fn set_count(&self) -> u32 {
        1
    }

    /// Points its set at the bake's inputs.
    pub(super) fn write_sets(
        &mut self,
        ctx: &Context,
        sets: &[vk::DescriptorSet],
        inputs: &Inputs<'_>,
    ) -> Result<()> {
        let set = *sets.first().ok_or_else(destroyed)?;
        self.set = set;
        ctx.name(set, "furprt bake set");
        use vk::DescriptorType as T;
        let whole = |b: &Buffer| {
            [vk::DescriptorBufferInfo::default()
                .buffer(b.raw)
                .range(vk::WHOLE_SIZE)]
        };
        let (i_dirs, i_acc) = (whole(inputs.dirs), whole(inputs.accumulator));
        let (density, table) = ([inputs.density_view], [self.ytab_view]);
        let i_image = inputs.image_info();
        let writes = [
            write(set, 0, T::STORAGE_BUFFER).buffer_info(&i_dirs),
            write(set, 1, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&table),
            write(set, 2, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&density),
            write(set, 3, T::STORAGE_IMAGE).image_info(&i_image),
            write(set, 4, T::STORAGE_BUFFER).buffer_info(&i_acc),
        ];
        // SAFETY: every handle written is alive and owned by this bake.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    pub(super) fn num_chunks(&self, voxels: u64) -> u64 {
        voxels.div_ceil(self.chunk_voxels)
    }

    /// Chunk `i`: its first voxel and its voxel count (0 past the last chunk).
    pub(super) fn chunk(&self, i: u64, voxels: u64) -> (u64, u64) {
        let first = i.saturating_mul(self.chunk_voxels).min(voxels);
        (first, self.chunk_voxels.min(voxels - first))
    }

    /// Voxels done once chunks `0..=i` have run.
    pub(super) fn voxels_after_chunk(&self, i: u64, voxels: u64) -> u64 {
        ((i + 1) * self.chunk_voxels).min(voxels)
    }

    /// Records chunk `i`: its voxels toward every direction, in direction batches that carry
    /// partial sums through the accumulator where the driver caps loop iterations.
    ///
    /// # Safety
    /// * As for `GpuBake::record_chunk`, with `i` in range.
    pub(super) unsafe fn record_chunk(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        i: u64,
        base: &BakePush,
        voxels: u64,
        targets: Targets<'_>,
    ) -> Result<()> {
        let (acc, image) = (targets.accumulator, targets.image);
        let pipeline = self.pipeline.as_ref().ok_or_else(destroyed)?;
        let (first, count) = self.chunk(i, voxels);
        let d = &ctx.device;
        let n = base.num_dirs;
        unsafe {
            // Chunks write disjoint texels, but the image is one resource to the GPU: order
            // the writes (write → write) so no two dispatches race on it.
            barrier::record(
                d,
                cmd,
                &[],
                &[barrier::image(
                    image.raw,
                    Access::ComputeWrite,
                    Access::ComputeWrite,
                )],
            );
        }
        let mut first_dir = 0u32;
        while first_dir < n {
            let dir_count = self.dir_batch.min(n - first_dir);
            let mut flags = 0;
            if first_dir == 0 {
                flags |= FLAG_FIRST_BATCH;
            }
            if first_dir + dir_count == n {
                flags |= FLAG_LAST_BATCH;
            }
            let push = BakePush {
                first_voxel: first as u32,
                voxel_count: count as u32,
                first_dir,
                dir_count,
                flags,
                ..*base
            };
            unsafe {
                if flags != FLAG_FIRST_BATCH | FLAG_LAST_BATCH {
                    // Partial sums carry from batch to batch through the accumulator.
                    barrier::record(
                        d,
                        cmd,
                        &[barrier::buffer(
                            acc.raw,
                            Access::ComputeReadWrite,
                            Access::ComputeReadWrite,
                        )],
                        &[],
                    );
                }
                pipeline.record_dispatch(
                    d,
                    cmd,
                    self.set,
                    bytemuck::bytes_of(&push),
                    [(count as u32).div_ceil(WORKGROUP), 1, 1],
                );
            }
            first_dir += dir_count;
        }
        Ok(())
    }

    /// Frees the SH table's view (before the table itself).
    pub(super) fn release_working(&mut self, ctx: &Context) {
        ctx.destroy_texel_view(std::mem::replace(
            &mut self.ytab_view,
            vk::BufferView::null(),
        ));
    }

    pub(super) fn destroy(&mut self, ctx: &Context) {
        self.release_working(ctx);
        if let Some(p) = self.pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
    }
}
