//! What [`ShellRenderer::new`] creates, in order: the density, tint, tangent and lit arrays,
//! the per-frame buffers, the set layouts, every pipeline of the modes built (skin, shells,
//! fins, the per-shell runs' fragment pipelines, the relighting pass), the shell table and the
//! descriptor sets. Each handle is stored in the renderer as soon as it exists, so
//! `destroy` frees what a failed step leaves.

use ash::vk;

use super::{resources, Filter, Mode, ShellRenderer, ShellRendererDesc, FRAMES_IN_FLIGHT};
use crate::error::Result;
use crate::gpu::graphics::GraphicsPipelineDesc;
use crate::gpu::memory::ImageDesc;
use crate::gpu::pipeline::ComputePipelineDesc;
use crate::gpu::{shaders, Context};
use crate::render::abi::{ShellPush, FRAME_BYTES};
use crate::render::filtered_transfer::{FilteredTransfer, FilteredTransferDesc};

use super::pipelines::{FILTERED, LEVEL_ZERO};

/// The skin is a 6-vertex list (two triangles, `shell.vert`).
const LIST: vk::PrimitiveTopology = vk::PrimitiveTopology::TRIANGLE_LIST;

/// `lit.comp`'s bindings, with and without PREFILTER (6 and 7 read only with it).
const LIT_BINDINGS: &[vk::DescriptorType] = {
    use vk::DescriptorType as T;
    &[
        T::COMBINED_IMAGE_SAMPLER,
        T::COMBINED_IMAGE_SAMPLER,
        T::STORAGE_IMAGE,
        T::UNIFORM_BUFFER,
        T::STORAGE_BUFFER,
        T::STORAGE_BUFFER,
        T::COMBINED_IMAGE_SAMPLER,
        T::STORAGE_IMAGE,
    ]
};

impl ShellRenderer {
    pub(super) fn create(&mut self, ctx: &Context, desc: &ShellRendererDesc<'_>) -> Result<()> {
        let d = &ctx.device;
        let vol = desc.volume;
        let [w, h, shells] = self.dims;
        let mips = desc.filter.mips();
        let prefilter = desc.filter == Filter::Prefiltered;
        let (staging, density) =
            resources::density_array(ctx, vol, desc.lod_levels, mips, "furprt density array")?;
        self.staging = Some(staging);
        self.density = Some(density);
        if prefilter {
            self.pre = Some(resources::PrefilterArrays::new(ctx, vol, desc.lod_levels)?);
        }
        self.tint = Some(resources::VoxelArray::tint(
            ctx,
            desc.tint,
            mips,
            "furprt tint array",
        )?);
        self.tangents = Some(resources::VoxelArray::tangents(
            ctx,
            desc.tangents,
            mips,
            "furprt tangent array",
        )?);
        // Every level down to 1×1 (`ImageDesc::levels`), or level 0 alone.
        let levels = if mips {
            crate::gpu::memory::full_levels(w, h)
        } else {
            1
        };
        let texture = self.modes[Mode::index(Mode::Texture)];
        let spec_on = self.tangents.as_ref().is_some_and(|t| t.on);
        if texture {
            // (light, density or S); prefiltered (W, weight, W_S, 0) with the highlight, else
            // (W, weight): lit.comp.
            let format = if prefilter && spec_on {
                vk::Format::R16G16B16A16_SFLOAT
            } else {
                vk::Format::R16G16_SFLOAT
            };
            // Its mips are rebuilt by a compute pass (`gpu::downsample`): storage alone.
            let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE;
            let lit = ctx.create_image(&ImageDesc {
                name: "furprt lit array",
                width: w,
                height: h,
                layers: shells,
                levels,
                format,
                usage,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
            })?;
            let lit = self.lit.insert(lit);
            self.lit_storage = ctx.create_level_view(lit, 0)?;
            if prefilter {
                // The relighting's second output: what levels 1.. are built from.
                self.lit_global = Some(ctx.create_image(&ImageDesc {
                    name: "furprt lit array, prefiltered level 0",
                    width: w,
                    height: h,
                    layers: shells,
                    levels: 1,
                    format,
                    usage: vk::ImageUsageFlags::STORAGE,
                    aspect: vk::ImageAspectFlags::COLOR,
                    samples: vk::SampleCountFlags::TYPE_1,
                })?);
            }
            if mips {
                let lit = self.lit.as_ref().ok_or_else(super::destroyed)?;
                let src = self.lit_global.as_ref().unwrap_or(lit);
                self.lit_mips = Some(ctx.create_downsample("furprt lit array mips", src, lit)?);
            }
        }
        resources::frame_buffers(
            ctx,
            ("furprt frame uniforms", FRAME_BYTES),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            &mut self.frames,
        )?;
        // Every handle is kept in `self` as soon as it exists, so `destroy` frees it if a later
        // step fails.
        // The trilinear sampler for arrays with and without mips: the shells sample at an
        // explicit level 0 where there are none (`shell.frag`'s LEVEL_ZERO), the same texels,
        // and on llvmpipe that costs less than a one-level sampler (maxLod 0): 0.83× the
        // fragment-mode frame, docs/filtering.md.
        self.sampler = ctx.create_mip_sampler(
            "furprt tile sampler (trilinear, repeat)",
            vk::SamplerAddressMode::REPEAT,
        )?;

        use vk::DescriptorType as T;
        let all = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let gbind = [
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::UNIFORM_BUFFER, all),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::STORAGE_BUFFER, vk::ShaderStageFlags::FRAGMENT),
            (T::STORAGE_BUFFER, vk::ShaderStageFlags::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
        ];
        self.graphics_set_layout = ctx.create_set_layout("furprt shells set layout", &gbind)?;
        self.graphics_layout = ctx.create_pipeline_layout(
            "furprt shells layout",
            &[self.graphics_set_layout],
            std::mem::size_of::<ShellPush>() as u32,
            all,
        )?;

        // The layer count specializes the shaders that loop over the transfer layers (constant
        // 0); then whether a tint is drawn (`tint.glsl`'s TINT, 1) and a highlight
        // (`strand.glsl`'s SPECULAR, 2).
        let on = self.tint.as_ref().is_some_and(|t| t.on) as u32;
        let spec = spec_on as u32;
        let stored = desc
            .compressed
            .map_or(desc.bands * desc.bands, |c| c.values_per_voxel());
        let compressed = self.clusters.is_some() as u32;
        let per_shell = self.per_shell() as u32;
        // The skin uses the floor shader's skin path, which samples nothing, so it needs no lit
        // array.
        self.skin_pipeline = self.graphics_pipeline(
            ctx,
            desc,
            (LIST, [shaders::SHELL_VERT, shaders::SHELL_FLOOR]),
            &[],
            false,
            "furprt skin",
        )?;
        let layers = crate::transfer::layers_per_shell(stored) as u32;
        let constants = [layers, on, spec, compressed, per_shell];
        self.create_pipelines(ctx, desc, FILTERED, prefilter, constants)?;
        // The level-zero frames' pipelines, arrays and sets.
        let zero = mips && !desc.filter_every_frame;
        if zero {
            self.create_pipelines(ctx, desc, LEVEL_ZERO, false, constants)?;
        }
        if texture {
            // LAYERS, (TINT), SPECULAR, COMPRESSED, PER_SHELL; push: the level's group size and
            // first combined-opacity layer (`lod.glsl`).
            let constants = [layers, 0, spec, compressed, per_shell];
            let relighting = |name, spirv| ComputePipelineDesc {
                name,
                spirv,
                bindings: LIT_BINDINGS,
                push_constant_bytes: 8,
                specialization: &constants,
            };
            let spirv = if prefilter && spec_on {
                shaders::LIT_PREFILTERED_RGBA16F
            } else if prefilter {
                shaders::LIT_PREFILTERED_RG16F
            } else {
                shaders::LIT
            };
            self.lit_pipeline =
                Some(ctx.create_compute_pipeline(&relighting("furprt lit", spirv))?);
            if prefilter && zero {
                // The level-zero frames' relighting into the unfiltered lit array.
                let image = ctx.create_image(&ImageDesc {
                    name: "furprt lit array, level-zero frames",
                    width: w,
                    height: h,
                    layers: shells,
                    levels: 1,
                    format: vk::Format::R16G16_SFLOAT,
                    usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE,
                    aspect: vk::ImageAspectFlags::COLOR,
                    samples: vk::SampleCountFlags::TYPE_1,
                })?;
                let name = "furprt lit (level-zero frames)";
                match ctx.create_compute_pipeline(&relighting(name, shaders::LIT)) {
                    Ok(p) => self.plain_lit = Some((image, p)),
                    Err(e) => {
                        let _ = ctx.destroy_image(image);
                        return Err(e);
                    }
                }
            }
        }
        // The per-frame cluster projections, read by lit.comp and by fragment mode's shader.
        let bytes = self
            .clusters
            .as_ref()
            .map_or(16, |c| (c.clusters * c.vec4s() * 16) as u64);
        resources::frame_buffers(
            ctx,
            ("furprt cluster projections", bytes),
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &mut self.cluster_buffers,
        )?;

        let placeholder = [[0u32; 2]; 2];
        let table: &[[u32; 2]] = if self.per_shell() {
            &self.shell_rows
        } else {
            &placeholder
        };
        self.shell_table = Some(ctx.create_upload(
            "furprt transfer shell table",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            bytemuck::cast_slice(table),
        )?);

        let n = FRAMES_IN_FLIGHT as u32;
        self.pool = ctx.create_descriptor_pool(
            "furprt shells descriptors",
            // The graphics sets (twice with mips: `level_zero_views`) and the lit sets (twice
            // prefiltered: `plain_lit`); the filtered transfer has its own pool.
            4 * n,
            &[
                (T::COMBINED_IMAGE_SAMPLER, 23 * n),
                (T::UNIFORM_BUFFER, 4 * n),
                (T::STORAGE_IMAGE, 4 * n),
                (T::STORAGE_BUFFER, 8 * n),
            ],
        )?;
        if mips && desc.compressed.is_none() && self.modes[Mode::index(Mode::Fragment)] {
            self.filtered = Some(self.filtered_transfer(ctx, desc, levels, per_shell)?);
        }
        let (Some(density), Some(shell_table)) = (&self.density, &self.shell_table) else {
            return Ok(());
        };
        let i_table = [vk::DescriptorBufferInfo::default()
            .buffer(shell_table.raw)
            .range(vk::WHOLE_SIZE)];
        // The lit array and its pipeline exist only with texture mode.
        let lit = self.lit.as_ref().zip(self.lit_pipeline.as_ref());
        // With mips, a second graphics set per slot for the level-zero pipelines, naming each
        // array's level 0 alone (`pipelines.rs`): on llvmpipe sampling a one-level view costs
        // less than level 0 of a chain, even at an explicit level. Then the lit sets, and
        // prefiltered the level-zero frames' relighting sets.
        let graphics = if zero { 2 * n } else { n } as usize;
        let layouts: Vec<_> = (0..graphics)
            .map(|_| self.graphics_set_layout)
            .chain(lit.iter().flat_map(|(_, lp)| (0..n).map(|_| lp.set_layout)))
            .chain(
                self.plain_lit
                    .iter()
                    .flat_map(|(_, p)| (0..n).map(|_| p.set_layout)),
            )
            .collect();
        let sets = ctx.allocate_descriptor_sets(self.pool, &layouts)?;
        self.graphics_sets = sets[..graphics].to_vec();
        self.lit_sets = sets[graphics..].to_vec();
        if zero {
            let level0 = |i: Option<&crate::gpu::memory::Image>| match i {
                Some(i) => ctx.create_level_view(i, 0),
                None => Ok(vk::ImageView::null()),
            };
            self.level_zero_views[0] = level0(Some(density))?;
            self.level_zero_views[1] = level0(self.tint.as_ref().and_then(|t| t.image()))?;
            self.level_zero_views[2] = level0(self.tangents.as_ref().and_then(|t| t.image()))?;
        }
        let lit_view = lit.map(|(l, _)| l.view);
        let sampled = |view| {
            [vk::DescriptorImageInfo::default()
                .sampler(self.sampler)
                .image_view(view)
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]
        };
        let i_density = sampled(density.view);
        // Fragment mode reads the filtered copy where there is one: the plain mips (`mip`) at
        // binding 1, the premultiplied ones (`prefiltered`) at binding 9 beside the bake's
        // level 0; lit.comp reads the bake's.
        let i_transfer = sampled(desc.transfer_view);
        let filtered = self
            .filtered
            .as_ref()
            .map_or(desc.transfer_view, |f| f.image.view);
        let i_filtered = sampled(filtered);
        let i_drawn = if desc.filter == Filter::Mip {
            i_filtered
        } else {
            i_transfer
        };
        let i_trans = self.pre.as_ref().map(|p| sampled(p.pairs.0.view));
        let i_pairs0 = self.pre.as_ref().map(|p| sampled(p.level0.0.view));
        let i_global = self.lit_global.as_ref().map(|g| {
            [vk::DescriptorImageInfo::default()
                .image_view(g.view)
                .image_layout(vk::ImageLayout::GENERAL)]
        });
        let i_tint = sampled(
            self.tint
                .as_ref()
                .map_or(vk::ImageView::null(), |t| t.view()),
        );
        let i_tangents = sampled(
            self.tangents
                .as_ref()
                .map_or(vk::ImageView::null(), |t| t.view()),
        );
        let i_lit = lit_view.map(sampled);
        let lit_storage = self.lit_storage;
        let i_storage = lit_view.map(|_| {
            [vk::DescriptorImageInfo::default()
                .image_view(lit_storage)
                .image_layout(vk::ImageLayout::GENERAL)]
        });
        // The level-zero set's: level 0 of the density, the drawn transfer (`mip`'s filtered
        // copy; the bake's has one level), tint, tangents and the lit array.
        let [z_density, z_tint, z_tangents] = self.level_zero_views.map(sampled);
        let z_drawn = match (&self.filtered, desc.filter) {
            (Some(f), Filter::Mip) => sampled(f.storage),
            _ => i_drawn,
        };
        // Prefiltered, the level-zero frames' own unfiltered lit array.
        let plain_view = self.plain_lit.as_ref().map(|(i, _)| i.view);
        let z_lit = lit_view.map(|_| sampled(plain_view.unwrap_or(lit_storage)));
        let i_plain = plain_view.map(|v| {
            [vk::DescriptorImageInfo::default()
                .image_view(v)
                .image_layout(vk::ImageLayout::GENERAL)]
        });
        for (k, &g) in self.graphics_sets.iter().enumerate() {
            let slot = k % FRAMES_IN_FLIGHT;
            let zero = k >= FRAMES_IN_FLIGHT;
            let i_frame = [vk::DescriptorBufferInfo::default()
                .buffer(self.frames[slot].raw)
                .range(vk::WHOLE_SIZE)];
            let i_clusters = [vk::DescriptorBufferInfo::default()
                .buffer(self.cluster_buffers[slot].raw)
                .range(vk::WHOLE_SIZE)];
            let pick = |filtered, level0| if zero { level0 } else { filtered };
            let (i_density, i_drawn, i_tint, i_tangents) = (
                pick(&i_density, &z_density),
                pick(&i_drawn, &z_drawn),
                pick(&i_tint, &z_tint),
                pick(&i_tangents, &z_tangents),
            );
            let i_lit = if zero { &z_lit } else { &i_lit };
            ctx.name(
                g,
                if zero {
                    "furprt shells set (level 0)"
                } else {
                    "furprt shells set"
                },
            );
            fn img<'a>(
                set: vk::DescriptorSet,
                binding: u32,
                ty: vk::DescriptorType,
                info: &'a [vk::DescriptorImageInfo],
            ) -> vk::WriteDescriptorSet<'a> {
                crate::gpu::descriptors::write(set, binding, ty).image_info(info)
            }
            let frame_write = |set| {
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(3)
                    .descriptor_type(T::UNIFORM_BUFFER)
                    .buffer_info(&i_frame)
            };
            // Without texture mode no pipeline reads binding 2 (`lit_tex`); with
            // `Quirks::write_every_binding` it holds the density array then.
            let mut writes = vec![
                img(g, 0, T::COMBINED_IMAGE_SAMPLER, i_density),
                img(g, 1, T::COMBINED_IMAGE_SAMPLER, i_drawn),
                img(g, 9, T::COMBINED_IMAGE_SAMPLER, &i_filtered),
                frame_write(g),
                img(g, 4, T::COMBINED_IMAGE_SAMPLER, i_tint),
                img(g, 5, T::COMBINED_IMAGE_SAMPLER, i_tangents),
                crate::gpu::descriptors::write(g, 6, T::STORAGE_BUFFER).buffer_info(&i_clusters),
                crate::gpu::descriptors::write(g, 7, T::STORAGE_BUFFER).buffer_info(&i_table),
            ];
            match (i_lit, ctx.quirks.write_every_binding) {
                (Some(lit), _) => writes.push(img(g, 2, T::COMBINED_IMAGE_SAMPLER, lit)),
                (None, true) => writes.push(img(g, 2, T::COMBINED_IMAGE_SAMPLER, i_density)),
                (None, false) => {}
            }
            // Binding 8 (`trans_tex`) is read only by the prefiltered pipelines.
            let i_pairs = match (&i_trans, ctx.quirks.write_every_binding) {
                (Some(t), _) => Some(t),
                (None, true) => Some(i_density),
                (None, false) => None,
            };
            if let Some(t) = i_pairs {
                writes.push(img(g, 8, T::COMBINED_IMAGE_SAMPLER, t));
            }
            // A relighting set's bindings 0 to 5, writing into `storage`.
            let relight = |l, storage| {
                [
                    img(l, 0, T::COMBINED_IMAGE_SAMPLER, i_density),
                    img(l, 1, T::COMBINED_IMAGE_SAMPLER, &i_transfer),
                    img(l, 2, T::STORAGE_IMAGE, storage),
                    frame_write(l),
                    crate::gpu::descriptors::write(l, 4, T::STORAGE_BUFFER)
                        .buffer_info(&i_clusters),
                    crate::gpu::descriptors::write(l, 5, T::STORAGE_BUFFER).buffer_info(&i_table),
                ]
            };
            if let (Some(i_storage), false) = (&i_storage, zero) {
                let l = self.lit_sets[slot];
                ctx.name(l, "furprt lit set");
                writes.extend(relight(l, i_storage));
                // Bindings 6 and 7 are read only by the prefiltered relighting.
                let level0 = i_pairs0
                    .as_ref()
                    .or(ctx.quirks.write_every_binding.then_some(i_density));
                if let Some(t) = level0 {
                    writes.push(img(l, 6, T::COMBINED_IMAGE_SAMPLER, t));
                }
                match (&i_global, ctx.quirks.write_every_binding) {
                    (Some(g), _) => writes.push(img(l, 7, T::STORAGE_IMAGE, g)),
                    (None, true) => writes.push(img(l, 7, T::STORAGE_IMAGE, i_storage)),
                    (None, false) => {}
                }
                // The level-zero frames' relighting: the same, into the plain lit array.
                if let Some(i_plain) = &i_plain {
                    let p = self.lit_sets[FRAMES_IN_FLIGHT + slot];
                    ctx.name(p, "furprt lit set (level-zero frames)");
                    writes.extend(relight(p, i_plain));
                    if ctx.quirks.write_every_binding {
                        writes.push(img(p, 6, T::COMBINED_IMAGE_SAMPLER, i_density));
                        writes.push(img(p, 7, T::STORAGE_IMAGE, i_plain));
                    }
                }
            }
            unsafe { d.update_descriptor_sets(&writes, &[]) };
        }
        Ok(())
    }

    /// Fragment mode's filtered copy of the transfer, with `levels` levels.
    fn filtered_transfer(
        &self,
        ctx: &Context,
        desc: &ShellRendererDesc<'_>,
        levels: u32,
        per_shell: u32,
    ) -> Result<FilteredTransfer> {
        let [w, h, shells] = self.dims;
        let per = crate::transfer::layers_per_shell(desc.bands * desc.bands) as u32;
        let layers = match self.shell_rows.last() {
            Some([first, count]) => first + count,
            None => shells * per,
        };
        FilteredTransfer::new(
            ctx,
            &FilteredTransferDesc {
                field: "ShellRendererDesc::transfer_format",
                dims: [w, h, shells],
                layers,
                per,
                table: (per_shell == 1)
                    .then(|| self.shell_table.as_ref().map(|b| b.raw))
                    .flatten(),
                levels,
                sampler: self.sampler,
                transfer_view: desc.transfer_view,
                transfer_format: desc.transfer_format,
                pairs0: self.pre.as_ref().map(|p| p.level0.0.view),
            },
        )
    }

    pub(super) fn graphics_pipeline(
        &self,
        ctx: &Context,
        desc: &ShellRendererDesc<'_>,
        (topology, [vert, frag]): (vk::PrimitiveTopology, [&[u8]; 2]),
        specialization: &[u32],
        blended: bool,
        name: &str,
    ) -> Result<vk::Pipeline> {
        ctx.create_graphics_pipeline(&GraphicsPipelineDesc {
            name,
            vert,
            frag,
            specialization,
            vertex_bindings: &[],
            vertex_attributes: &[],
            topology,
            cull: vk::CullModeFlags::NONE,
            blended,
            target: desc.target,
            layout: self.graphics_layout,
        })
    }
}
