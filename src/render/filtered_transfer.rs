//! Fragment mode's filtered copy of the transfer, for the patch's and the meshes' renderers
//! (docs/filtering.md): a mip chain made once at upload by `transfer_filter.comp` and blits.
//! With `mip` every level is the plain mean. Prefiltered, levels 1 and above are the transfer
//! times `T_{s+1} − T_s` (the light shell `s` adds is linear in it), and level 0 is then
//! rewritten with the plain transfer, the unfiltered look.

use ash::vk;

use super::resources;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::{record_mip_chain, Buffer, Image, ImageDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};

/// What the copy is made of.
pub(super) struct FilteredTransferDesc {
    /// The field named in errors (the renderer's desc).
    pub(super) field: &'static str,
    /// Level 0's size and the shells.
    pub(super) dims: [u32; 3],
    /// The layers of the copy (the transfer's), and each shell's `ceil(K/4)`.
    pub(super) layers: u32,
    pub(super) per: u32,
    /// Per-shell bands: each shell's `(first layer, layers)` (`transfer_layout.glsl`'s table);
    /// `None` without them.
    pub(super) table: Option<vk::Buffer>,
    pub(super) levels: u32,
    pub(super) sampler: vk::Sampler,
    pub(super) transfer_view: vk::ImageView,
    pub(super) transfer_format: vk::Format,
    /// Prefiltered: the transmittance pairs' level 0 (`resources::PrefilterArrays::level0`).
    pub(super) pairs0: Option<vk::ImageView>,
}

/// The copy: its image, its level-0 storage view and the pass that fills it.
pub(super) struct FilteredTransfer {
    pub(super) image: Image,
    pub(super) storage: vk::ImageView,
    pipeline: ComputePipeline,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    /// A placeholder for the table binding without per-shell bands.
    no_table: Option<Buffer>,
    dims: [u32; 3],
    prefiltered: bool,
}

impl FilteredTransfer {
    pub(super) fn new(ctx: &Context, desc: &FilteredTransferDesc) -> Result<FilteredTransfer> {
        use vk::DescriptorType as T;
        let [w, h, _] = desc.dims;
        let spirv = match desc.transfer_format {
            vk::Format::R32G32B32A32_SFLOAT => shaders::TRANSFER_FILTER_RGBA32F,
            vk::Format::R16G16B16A16_SFLOAT => shaders::TRANSFER_FILTER_RGBA16F,
            other => {
                return Err(Error::Argument {
                    field: desc.field,
                    value: format!("{other:?}"),
                    allowed: "R32G32B32A32_SFLOAT or R16G16B16A16_SFLOAT (the bake's)".into(),
                })
            }
        };
        let what = "volume.shells and bands";
        resources::check_array_layers(ctx, what, "filtered transfer layers", desc.layers)?;
        ctx.check_mip_format(desc.field, desc.transfer_format)?;
        let image = ctx.create_image(&ImageDesc {
            name: "furprt filtered transfer",
            width: w,
            height: h,
            layers: desc.layers,
            levels: desc.levels,
            format: desc.transfer_format,
            usage: vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::TRANSFER_SRC
                | vk::ImageUsageFlags::TRANSFER_DST,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        })?;
        let storage = match ctx.create_level_view(&image, 0) {
            Ok(v) => v,
            Err(e) => {
                let _ = ctx.destroy_image(image);
                return Err(e);
            }
        };
        let pipeline = ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt transfer filter",
            spirv,
            bindings: &[
                T::COMBINED_IMAGE_SAMPLER,
                T::COMBINED_IMAGE_SAMPLER,
                T::STORAGE_IMAGE,
                T::STORAGE_BUFFER,
            ],
            // The shells and the pass's weight (`transfer_filter.comp`).
            push_constant_bytes: 8,
            // LAYERS, PER_SHELL.
            specialization: &[desc.per, desc.table.is_some() as u32],
        });
        let pipeline = match pipeline {
            Ok(p) => p,
            Err(e) => {
                ctx.destroy_view(storage);
                let _ = ctx.destroy_image(image);
                return Err(e);
            }
        };
        let mut f = FilteredTransfer {
            image,
            storage,
            pipeline,
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            no_table: None,
            dims: desc.dims,
            prefiltered: desc.pairs0.is_some(),
        };
        match f.write_set(ctx, desc) {
            Ok(()) => Ok(f),
            Err(e) => {
                let _ = f.destroy(ctx);
                Err(e)
            }
        }
    }

    fn write_set(&mut self, ctx: &Context, desc: &FilteredTransferDesc) -> Result<()> {
        use vk::DescriptorType as T;
        self.pool = ctx.create_descriptor_pool(
            "furprt transfer filter descriptors",
            1,
            &[
                (T::COMBINED_IMAGE_SAMPLER, 2),
                (T::STORAGE_IMAGE, 1),
                (T::STORAGE_BUFFER, 1),
            ],
        )?;
        self.set = ctx.allocate_descriptor_sets(self.pool, &[self.pipeline.set_layout])?[0];
        ctx.name(self.set, "furprt transfer filter set");
        let table = match desc.table {
            Some(t) => t,
            None => {
                let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
                let b = ctx.create_upload("furprt transfer filter, no table", usage, &[0; 16])?;
                self.no_table.insert(b).raw
            }
        };
        let sampled = |view| {
            [vk::DescriptorImageInfo::default()
                .sampler(desc.sampler)
                .image_view(view)
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]
        };
        let i_transfer = sampled(desc.transfer_view);
        // Read only with the weight (prefiltered); else any sampled view.
        let i_pairs = sampled(desc.pairs0.unwrap_or(desc.transfer_view));
        let i_out = [vk::DescriptorImageInfo::default()
            .image_view(self.storage)
            .image_layout(vk::ImageLayout::GENERAL)];
        let i_table = [vk::DescriptorBufferInfo::default()
            .buffer(table)
            .range(vk::WHOLE_SIZE)];
        let set = self.set;
        let writes = [
            write(set, 0, T::COMBINED_IMAGE_SAMPLER).image_info(&i_transfer),
            write(set, 1, T::COMBINED_IMAGE_SAMPLER).image_info(&i_pairs),
            write(set, 2, T::STORAGE_IMAGE).image_info(&i_out),
            write(set, 3, T::STORAGE_BUFFER).buffer_info(&i_table),
        ];
        // SAFETY: every write names a live object of this device and the set is unused.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Records the copy's making: level 0 from the transfer (weighted by the pairs when
    /// prefiltered), its mips, and prefiltered level 0 again, plain. Leaves every level
    /// `SHADER_READ_ONLY_OPTIMAL`, visible to fragment shaders.
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; the transfer (and the pairs) are sampled
    ///   and visible to compute shaders when it runs.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        let level0 = |prev, next| barrier::image_levels(self.image.raw, prev, next, 0, 1);
        let [w, h, shells] = self.dims;
        let groups = [w.div_ceil(8), h.div_ceil(8), shells];
        // SAFETY: the caller's contract; each pass writes a level made writable before it.
        unsafe {
            let pass = |weight: u32| {
                let push = [shells, weight];
                self.pipeline.record_dispatch(
                    d,
                    cmd,
                    self.set,
                    bytemuck::cast_slice(&push),
                    groups,
                );
            };
            let to_write = level0(Access::Nothing, Access::ComputeWrite);
            barrier::record(d, cmd, &[], &[to_write]);
            pass(self.prefiltered as u32);
            let written = (Access::ComputeWrite, Access::Nothing);
            record_mip_chain(d, cmd, &self.image, written, Access::FragmentSampled);
            if self.prefiltered {
                let again = level0(Access::FragmentSampled, Access::ComputeWrite);
                barrier::record(d, cmd, &[], &[again]);
                pass(0);
                let done = level0(Access::ComputeWrite, Access::FragmentSampled);
                barrier::record(d, cmd, &[], &[done]);
            }
        }
    }

    pub(super) fn destroy(self, ctx: &Context) -> Result<()> {
        ctx.destroy_descriptor_pool(self.pool);
        ctx.destroy_view(self.storage);
        ctx.destroy_compute_pipeline(self.pipeline);
        let mut r = ctx.destroy_image(self.image);
        if let Some(b) = self.no_table {
            r = r.and(ctx.destroy_buffer(b));
        }
        r
    }
}
