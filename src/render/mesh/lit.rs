//! The lit atlas on the GPU ([`super::Mode::Texture`] on a mesh): an `RG16F` array of
//! `width × height × shells` texels (light/4π, density) over the mesh's UV chart, relit once
//! per frame by `mesh_lit.comp` from the rotated light, and sampled once per shell fragment.
//! The map of which triangle covers which texel is `atlas.rs`'s, uploaded once.
//!
//! Filtered (docs/filtering.md, "Meshes"), the atlas has a mip chain, rebuilt each frame after
//! the relight by `gpu::downsample`, as many levels as keep its islands apart
//! ([`atlas::apart_levels`]). With `mip` the chain is the plain means of level 0. Prefiltered,
//! the atlas is `(W, weight, W_S, 0)` (`RGBA16F` with the highlight, else `RG16F`
//! `(W, weight)`): level 0 the shell alone, and the chain is built
//! from a second output, the light the footprint's column adds (`mesh_lit.comp`).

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

/// `mesh_lit.comp`'s bindings; 6 and 7 (the pairs, the column) with PREFILTER only.
const BINDINGS: [vk::DescriptorType; 8] = {
    use vk::DescriptorType as T;
    [
        T::COMBINED_IMAGE_SAMPLER,
        T::COMBINED_IMAGE_SAMPLER,
        T::UNIFORM_BUFFER,
        T::STORAGE_BUFFER,
        T::STORAGE_BUFFER,
        T::STORAGE_IMAGE,
        T::COMBINED_IMAGE_SAMPLER,
        T::STORAGE_IMAGE,
    ]
};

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
    /// The atlas's filter: mips with `mip` and `prefiltered`; with `prefiltered` the tile's
    /// transmittance pairs at level 0 too (`resources::PrefilterArrays::level0`).
    pub(super) filter: crate::scene::Filter,
    pub(super) pairs: Option<vk::DescriptorImageInfo>,
}

pub(super) struct LitAtlas {
    image: Option<Image>,
    /// Level 0 of `image`, for the relight's storage writes.
    storage: vk::ImageView,
    /// Prefiltered: the relight's second output, what levels 1 and above are built from.
    column: Option<Image>,
    mips: Option<crate::gpu::downsample::Downsample>,
    map: Option<Buffer>,
    sampler: vk::Sampler,
    pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    size: [u32; 2],
    shells: u32,
}

/// The atlas's map over `chart` at `size`, refusing a chart that reuses UV space.
pub(super) fn map(chart: MeshChart<'_>, size: [u32; 2]) -> Result<atlas::AtlasMap> {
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
    Ok(map)
}

impl LitAtlas {
    /// Creates the array over `map` ([`map`]), its map buffer and the relighting pass for
    /// `bands`.
    pub(super) fn new(
        ctx: &Context,
        map: &atlas::AtlasMap,
        size: [u32; 2],
        shells: u32,
        bands: usize,
        inputs: &LitInputs<'_>,
    ) -> Result<LitAtlas> {
        // The levels that keep the islands apart (a periodic chart: the whole chain).
        let levels = if inputs.filter.mips() {
            atlas::apart_levels(&map.islands, &map.dilated, size)
        } else {
            1
        };
        let mut a = LitAtlas {
            image: None,
            storage: vk::ImageView::null(),
            column: None,
            mips: None,
            map: None,
            sampler: vk::Sampler::null(),
            pipeline: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            size,
            shells,
        };
        match a.create(ctx, &map.texels, (bands, levels), inputs) {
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
        (bands, levels): (usize, u32),
        inputs: &LitInputs<'_>,
    ) -> Result<()> {
        let aligned = inputs.aligned;
        let prefilter = inputs.filter == crate::scene::Filter::Prefiltered;
        let d = &ctx.device;
        self.map = Some(ctx.create_upload(
            "furprt lit atlas map",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            bytemuck::cast_slice(texels),
        )?);
        // Prefiltered `(W, weight, W_S, 0)`, the highlight's light only with one.
        let format = if prefilter && inputs.specular {
            vk::Format::R16G16B16A16_SFLOAT
        } else {
            vk::Format::R16G16_SFLOAT
        };
        let desc = |name, levels, usage| ImageDesc {
            name,
            width: self.size[0],
            height: self.size[1],
            layers: self.shells,
            levels,
            format,
            usage,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        };
        let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE;
        let image =
            self.image
                .insert(ctx.create_image(&desc("furprt lit atlas", levels, usage))?);
        self.storage = ctx.create_level_view(image, 0)?;
        if prefilter {
            let name = "furprt lit atlas, the column's light";
            let usage = vk::ImageUsageFlags::STORAGE;
            self.column = Some(ctx.create_image(&desc(name, 1, usage))?);
        }
        if levels > 1 {
            let image = self.image.as_ref().ok_or_else(super::destroyed)?;
            let src = self.column.as_ref().unwrap_or(image);
            self.mips = Some(ctx.create_downsample("furprt lit atlas mips", src, image)?);
        }
        // The atlas wraps as the tile does: right for periodic charts (the torus, the plane as
        // the patch draws it); a chart that touches its border elsewhere reads across it
        // within half a texel of it. Dilation fills the seams between islands.
        // Trilinear for a chain; over one level the shells read level 0 explicitly
        // (`mesh_shade.glsl`), the same texels as a bilinear sampler.
        self.sampler = ctx.create_mip_sampler(
            "furprt lit atlas sampler (trilinear, repeat)",
            vk::SamplerAddressMode::REPEAT,
        )?;
        use vk::DescriptorType as T;
        let (spirv, bindings): (_, &[T]) = if prefilter {
            let spirv = if inputs.specular {
                shaders::MESH_LIT_PREFILTERED_RGBA16F
            } else {
                shaders::MESH_LIT_PREFILTERED_RG16F
            };
            (spirv, &BINDINGS)
        } else {
            (shaders::MESH_LIT, &BINDINGS[..6])
        };
        let pipeline = ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt lit atlas relight",
            spirv,
            bindings,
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
                (T::COMBINED_IMAGE_SAMPLER, 3 * n),
                (T::UNIFORM_BUFFER, n),
                (T::STORAGE_BUFFER, 2 * n),
                (T::STORAGE_IMAGE, 2 * n),
            ],
        )?;
        self.sets = ctx.allocate_descriptor_sets(self.pool, &vec![set_layout; n as usize])?;
        let Some(map) = &self.map else {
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
        let storage = |view| {
            [vk::DescriptorImageInfo::default()
                .image_view(view)
                .image_layout(vk::ImageLayout::GENERAL)]
        };
        let i_out = storage(self.storage);
        let i_column = self.column.as_ref().map(|c| storage(c.view));
        let i_pairs = inputs.pairs.map(|p| [p]);
        for (set, (frame, bytes)) in self.sets.iter().zip(inputs.frames) {
            ctx.name(*set, "furprt lit atlas set");
            let i_frame = [vk::DescriptorBufferInfo::default()
                .buffer(*frame)
                .range(*bytes)];
            let mut writes = vec![
                write(*set, 0, T::COMBINED_IMAGE_SAMPLER).image_info(&i_density),
                write(*set, 1, T::COMBINED_IMAGE_SAMPLER).image_info(&i_transfer),
                write(*set, 2, T::UNIFORM_BUFFER).buffer_info(&i_frame),
                write(*set, 3, T::STORAGE_BUFFER).buffer_info(&i_light),
                write(*set, 4, T::STORAGE_BUFFER).buffer_info(&i_map),
                write(*set, 5, T::STORAGE_IMAGE).image_info(&i_out),
            ];
            if let (Some(p), Some(c)) = (&i_pairs, &i_column) {
                writes.push(write(*set, 6, T::COMBINED_IMAGE_SAMPLER).image_info(p));
                writes.push(write(*set, 7, T::STORAGE_IMAGE).image_info(c));
            }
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

    /// Moves the new atlas into `SHADER_READ_ONLY_OPTIMAL` and its column into `GENERAL`
    /// (their contents are undefined until the first relight).
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `d` in the recording state, outside a render pass.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        if let Some(i) = &self.image {
            let mut b = vec![barrier::image(
                i.raw,
                Access::Nothing,
                Access::FragmentSampled,
            )];
            if let Some(c) = &self.column {
                b.push(barrier::image(c.raw, Access::Nothing, Access::ComputeRead));
            }
            unsafe { barrier::record(d, cmd, &[], &b) };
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
        // SAFETY: the caller's contract; the pass writes level 0 and the column alone.
        unsafe {
            crate::gpu::downsample::record_level0_and_chain(
                d,
                cmd,
                (image, self.column.as_ref()),
                self.mips.as_ref(),
                Access::FragmentSampled,
                || {
                    p.record_dispatch(
                        d,
                        cmd,
                        self.sets[slot],
                        &crate::render::lod::group(lod).to_le_bytes(),
                        [w.div_ceil(8), h.div_ceil(8), 1],
                    )
                },
            );
        }
        Ok(())
    }

    pub(super) fn levels(&self) -> u32 {
        self.image.as_ref().map_or(0, |i| i.levels)
    }

    pub(super) fn size(&self) -> [u32; 2] {
        self.size
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        if let Some(m) = self.mips.take() {
            ctx.destroy_downsample(m);
        }
        ctx.destroy_view(std::mem::replace(&mut self.storage, vk::ImageView::null()));
        for i in self.image.take().into_iter().chain(self.column.take()) {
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
