//! The lit atlas on the GPU ([`super::Mode::Texture`] on a mesh): an `RG16F` array of
//! `width × height × shells` texels (light/4π, density) over the mesh's UV chart, relit once
//! per frame by `mesh_lit.comp` from the rotated light, and sampled once per shell fragment.
//! The map of which triangle covers which texel is `atlas.rs`'s, uploaded once.

use ash::vk;

use super::atlas::{self, AtlasTexel};
use super::MeshChart;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::{Buffer, Image, ImageDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::mesh::chart::MAX_OVERLAP;

/// What the lit atlas's pass reads, for its descriptor sets.
pub(super) struct LitInputs<'a> {
    pub(super) density: vk::DescriptorImageInfo,
    pub(super) transfer: vk::DescriptorImageInfo,
    /// Per frame slot: the uniform buffer and its size.
    pub(super) frames: &'a [(vk::Buffer, u64)],
    pub(super) local_light: vk::Buffer,
    /// The atlas's texel centres are the tile's (tile size × repeat whole in u and v).
    pub(super) aligned: bool,
    /// `strand.glsl`'s SPECULAR: store the highlight's light instead of the density.
    pub(super) specular: bool,
}

pub(super) struct LitAtlas {
    image: Option<Image>,
    map: Option<Buffer>,
    sampler: vk::Sampler,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    size: [u32; 2],
    shells: u32,
}

impl LitAtlas {
    /// Maps the atlas over `chart`, refusing a chart that reuses UV space, and creates the
    /// array, the map buffer and the relighting pass for `bands`.
    pub(super) fn new(
        ctx: &Context,
        chart: MeshChart<'_>,
        size: [u32; 2],
        shells: u32,
        bands: usize,
        inputs: &LitInputs<'_>,
    ) -> Result<LitAtlas> {
        let map = atlas::build(chart, size[0], size[1]);
        if map.overlapping as f64 > MAX_OVERLAP * map.covered.max(1) as f64 {
            return Err(Error::Argument {
                field: "MeshChart::atlas_uvs",
                value: format!(
                    "{} of {} covered atlas texels covered twice",
                    map.overlapping, map.covered
                ),
                allowed: format!(
                    "a chart that reuses at most {} % of its space (texture mode lights each \
                     atlas texel once; crate::mesh::chart::unique_chart lays one out)",
                    MAX_OVERLAP * 100.0
                ),
            });
        }
        let mut a = LitAtlas {
            image: None,
            map: None,
            sampler: vk::Sampler::null(),
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            size,
            shells,
        };
        match a.create(ctx, &map.texels, bands, inputs) {
            Ok(()) => Ok(a),
            Err(e) => {
                let _ = a.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(
        &mut self,
        ctx: &Context,
        texels: &[AtlasTexel],
        bands: usize,
        inputs: &LitInputs<'_>,
    ) -> Result<()> {
        let aligned = inputs.aligned;
        let d = &ctx.device;
        self.map = Some(ctx.create_upload(
            "furprt lit atlas map",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            bytemuck::cast_slice(texels),
        )?);
        self.image = Some(ctx.create_image(&ImageDesc {
            name: "furprt lit atlas",
            width: self.size[0],
            height: self.size[1],
            layers: self.shells,
            levels: 1,
            format: vk::Format::R16G16_SFLOAT,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        })?);
        // The atlas wraps as the tile does: right for periodic charts (the torus, the plane as
        // the patch draws it); a chart that touches its border elsewhere reads across it
        // within half a texel of it. Dilation fills the seams between islands.
        self.sampler = ctx.create_linear_sampler(
            "furprt lit atlas sampler (linear, repeat)",
            vk::SamplerAddressMode::REPEAT,
        )?;
        use vk::DescriptorType as T;
        let pipeline = ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt lit atlas relight",
            spirv: shaders::MESH_LIT,
            bindings: &[
                T::COMBINED_IMAGE_SAMPLER,
                T::COMBINED_IMAGE_SAMPLER,
                T::UNIFORM_BUFFER,
                T::STORAGE_BUFFER,
                T::STORAGE_BUFFER,
                T::STORAGE_IMAGE,
            ],
            // The level's group size (`lod.glsl`).
            push_constant_bytes: 4,
            specialization: &[bands as u32, u32::from(aligned), u32::from(inputs.specular)],
        })?;
        let set_layout = pipeline.set_layout;
        self.pipeline = Some(pipeline);
        let n = inputs.frames.len() as u32;
        self.pool = ctx.create_descriptor_pool(
            "furprt lit atlas descriptors",
            n,
            &[
                (T::COMBINED_IMAGE_SAMPLER, 2 * n),
                (T::UNIFORM_BUFFER, n),
                (T::STORAGE_BUFFER, 2 * n),
                (T::STORAGE_IMAGE, n),
            ],
        )?;
        self.sets = ctx.allocate_descriptor_sets(self.pool, &vec![set_layout; n as usize])?;
        let (Some(image), Some(map)) = (&self.image, &self.map) else {
            return Ok(());
        };
        let i_density = [inputs.density];
        let i_transfer = [inputs.transfer];
        let i_light = [vk::DescriptorBufferInfo::default()
            .buffer(inputs.local_light)
            .range(vk::WHOLE_SIZE)];
        let i_map = [vk::DescriptorBufferInfo::default()
            .buffer(map.raw)
            .range(vk::WHOLE_SIZE)];
        let i_out = [vk::DescriptorImageInfo::default()
            .image_view(image.view)
            .image_layout(vk::ImageLayout::GENERAL)];
        for (set, (frame, bytes)) in self.sets.iter().zip(inputs.frames) {
            ctx.name(*set, "furprt lit atlas set");
            let i_frame = [vk::DescriptorBufferInfo::default()
                .buffer(*frame)
                .range(*bytes)];
            let writes = [
                write(*set, 0, T::COMBINED_IMAGE_SAMPLER).image_info(&i_density),
                write(*set, 1, T::COMBINED_IMAGE_SAMPLER).image_info(&i_transfer),
                write(*set, 2, T::UNIFORM_BUFFER).buffer_info(&i_frame),
                write(*set, 3, T::STORAGE_BUFFER).buffer_info(&i_light),
                write(*set, 4, T::STORAGE_BUFFER).buffer_info(&i_map),
                write(*set, 5, T::STORAGE_IMAGE).image_info(&i_out),
            ];
            // SAFETY: the sets are not in use; every info outlives the call.
            unsafe { d.update_descriptor_sets(&writes, &[]) };
        }
        Ok(())
    }

    /// The atlas as the shell fragments sample it (`SHADER_READ_ONLY_OPTIMAL`).
    pub(super) fn sampled(&self) -> Option<vk::DescriptorImageInfo> {
        self.image.as_ref().map(|i| {
            vk::DescriptorImageInfo::default()
                .sampler(self.sampler)
                .image_view(i.view)
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
        })
    }

    /// Moves the new atlas into `SHADER_READ_ONLY_OPTIMAL` (its contents are undefined until
    /// the first relight).
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `d` in the recording state, outside a render pass.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        if let Some(i) = &self.image {
            let b = barrier::image(i.raw, Access::Nothing, Access::FragmentSampled);
            unsafe { barrier::record(d, cmd, &[], &[b]) };
        }
    }

    /// Relights the atlas for frame slot `slot` at level of detail `lod` (only the layers that
    /// level's fragments read: `lod.glsl`'s light shells); the rotated light must be visible to
    /// compute shaders. Leaves the atlas `SHADER_READ_ONLY_OPTIMAL`, visible to fragment
    /// shaders.
    ///
    /// # Safety
    /// * As for [`LitAtlas::record_upload`], after it; the slot's uniforms are written.
    pub(super) unsafe fn record_relight(
        &self,
        d: &ash::Device,
        cmd: vk::CommandBuffer,
        slot: usize,
        lod: u32,
    ) -> Result<()> {
        let (Some(image), Some(p)) = (&self.image, &self.pipeline) else {
            return Err(super::destroyed());
        };
        let [w, h] = self.size;
        unsafe {
            let to_write = barrier::image(image.raw, Access::FragmentSampled, Access::ComputeWrite);
            barrier::record(d, cmd, &[], &[to_write]);
            p.record_dispatch(
                d,
                cmd,
                self.sets[slot],
                &crate::render::lod::group(lod).to_le_bytes(),
                [w.div_ceil(8), h.div_ceil(8), 1],
            );
            let to_read = barrier::image(image.raw, Access::ComputeWrite, Access::FragmentSampled);
            barrier::record(d, cmd, &[], &[to_read]);
        }
        Ok(())
    }

    pub(super) fn size(&self) -> [u32; 2] {
        self.size
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        if let Some(i) = self.image.take() {
            result = result.and(ctx.destroy_image(i));
        }
        if let Some(b) = self.map.take() {
            result = result.and(ctx.destroy_buffer(b));
        }
        if let Some(p) = self.pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        // SAFETY: created by this atlas (or null).
        unsafe { ctx.device.destroy_sampler(self.sampler, None) };
        self.sampler = vk::Sampler::null();
        result
    }
}
