//! What [`MeshRenderer::new`] creates, in order: the order's and the fur tips' own resources, the density and transmittance arrays, the
//! rotated-light and uniform buffers, the sampler, the maps, tint and tangents, the set and
//! pipeline layouts, every pipeline of the modes built (and with mips the level-zero frames'),
//! the rotation pass, the descriptor sets, the filtered transfer, the lit atlases and the
//! sets' writes. Each handle is stored in the renderer as soon as it exists, so `destroy`
//! frees what a failed step leaves.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::abi::{MeshPush, MESH_UNIFORM_BYTES};
use super::desc::Checked;
use super::exact::ExactLists;
use super::fins::FinRecords;
use super::level_zero::LevelZero;
use super::lit::{self, LitAtlas, LitInputs};
use super::maps::MapImages;
use super::order::MeshOrder;
use super::pipelines::{Family, Pipelines};
use super::sorted::SortedClusters;
use super::{extrude, sets, GpuDynamics, MeshRenderer, MeshRendererDesc, Mode};
use crate::error::Result;
use crate::gpu::memory::BufferDesc;
use crate::gpu::pipeline::ComputePipelineDesc;
use crate::gpu::{shaders, Context};
use crate::mesh::clusters::Clusters;
use crate::render::resources::{self, FRAMES_IN_FLIGHT};
use crate::transfer::layers_per_shell;

impl MeshRenderer {
    pub(super) fn create(
        &mut self,
        ctx: &Context,
        desc: &MeshRendererDesc<'_>,
        checked: &Checked,
    ) -> Result<()> {
        let vol = desc.volume;
        // The order's own resources first (docs/meshes.md, "Three orders").
        let clusters = match desc.order {
            MeshOrder::Sorted(s) => {
                let g = s.geometry;
                Some(Clusters::of_triangles(
                    g.positions,
                    g.indices,
                    s.max_triangles,
                )?)
            }
            _ => None,
        };
        if let Some(b) = &desc.dynamics {
            b.check()?;
            let g = GpuDynamics::new(ctx, b.spring, b.teleport, desc.max_vertices)?;
            self.dynamics = Some((g, *b));
        }
        if let MeshOrder::Exact(e) = desc.order {
            self.exact = Some(ExactLists::new(ctx, e, &desc.target)?);
        }
        let mips = desc.filter.mips();
        let prefilter = desc.filter == crate::scene::Filter::Prefiltered;
        let (staging, density) =
            resources::density_array(ctx, vol, desc.lod_levels, mips, "furprt mesh density array")?;
        self.staging = Some(staging);
        self.density = Some(density);
        if prefilter {
            self.pre = Some(resources::PrefilterArrays::new(ctx, vol, desc.lod_levels)?);
        }
        let fragment = self.modes[Mode::index(Mode::Fragment)];
        self.local_light = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt mesh rotated light",
            size: checked.light_bytes,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::GpuOnly,
        })?);
        let name = "furprt mesh frame uniforms";
        let uniform = vk::BufferUsageFlags::UNIFORM_BUFFER;
        resources::frame_buffers(ctx, (name, MESH_UNIFORM_BYTES), uniform, &mut self.frames)?;
        // Kept in `self` at once, so `destroy` frees it. The trilinear sampler over one-level
        // arrays, read at an explicit level 0 (`mesh_shade.glsl`): the same texels as a
        // one-level sampler, which costs more on llvmpipe (docs/filtering.md, "Cost").
        self.sampler = ctx.create_mip_sampler(
            "furprt mesh tile sampler (trilinear, repeat)",
            vk::SamplerAddressMode::REPEAT,
        )?;

        use vk::DescriptorType as T;
        use vk::ShaderStageFlags as S;
        let vf = S::VERTEX | S::FRAGMENT;
        let mut bindings = vec![
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            (T::UNIFORM_BUFFER, vf),
            (T::STORAGE_BUFFER, S::VERTEX),
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            // The maps: length (the vertex shaders scale the height by it), density, colour.
            (T::COMBINED_IMAGE_SAMPLER, vf),
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            // The per-hair tint, the hair tangents, and the host's tangent stream (per frame;
            // the vertex shaders read it with a highlight).
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            (T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT),
            (T::STORAGE_BUFFER, S::VERTEX),
        ];
        self.maps = Some(MapImages::new(ctx, &desc.maps, desc.fur_mask, mips)?);
        self.tint = Some(resources::VoxelArray::tint(
            ctx,
            desc.tint,
            mips,
            "furprt mesh tint array",
        )?);
        self.tangents = Some(resources::VoxelArray::tangents(
            ctx,
            desc.tangents,
            mips,
            "furprt mesh tangent array",
        )?);
        // The extrusion normal's weld table, the host's normal stream (per frame), the mask;
        // the prefiltered shells' pairs (the density where there are none).
        bindings.extend([(T::STORAGE_BUFFER, S::VERTEX); 3]);
        bindings.push((T::COMBINED_IMAGE_SAMPLER, S::FRAGMENT));
        // The fur tips' state (`bend.glsl`; the rotated light where the renderer has none).
        bindings.push((T::STORAGE_BUFFER, S::VERTEX));
        self.welds = Some(extrude::Welds::new(ctx, desc.smooth_extrusion)?);
        let mut fin_ranges = vec![];
        if let Some(g) = desc.fins {
            if let MeshOrder::Sorted(s) = desc.order {
                if s.geometry.indices != g.indices {
                    return Err(crate::error::Error::Argument {
                        field: "SortedDesc::geometry",
                        value: "triangles other than MeshRendererDesc::fins'".into(),
                        allowed: "the same mesh as the fins are built on".into(),
                    });
                }
            }
            let (f, ranges) = FinRecords::new(ctx, g.positions, g.indices, clusters.as_ref())?;
            self.fins = Some(f);
            fin_ranges = ranges;
            // The edge records, then the host's position, UV and atlas UV streams (per frame).
            bindings.extend([(T::STORAGE_BUFFER, S::VERTEX); 4]);
        }
        if let (MeshOrder::Sorted(s), Some(c)) = (desc.order, &clusters) {
            self.sorted = Some(SortedClusters::new(ctx, &s, c, &fin_ranges)?);
        }
        self.set_layout = ctx.create_set_layout("furprt mesh shells set layout", &bindings)?;
        // Set 1: the exact order's lists (`include/oit.glsl`), or the sorted order's slab
        // planes (`mesh_io.glsl`'s SLICED).
        let set_layouts: Vec<_> = std::iter::once(self.set_layout)
            .chain(self.exact.as_ref().map(|e| e.set_layout))
            .chain(self.sorted.as_ref().map(|s| s.set_layout))
            .collect();
        self.layout = ctx.create_pipeline_layout(
            "furprt mesh shells layout",
            &set_layouts,
            std::mem::size_of::<MeshPush>() as u32,
            vf,
        )?;
        let tint = self.tint.as_ref().is_some_and(|t| t.on);
        let specular = self.tangents.as_ref().is_some_and(|t| t.on);
        let texture = self.modes[Mode::index(Mode::Texture)];
        // The lit atlas on a chart apart from UV0 (`crate::mesh::chart`): the fragments then
        // read the density at the tile's own resolution, not the atlas's.
        let atlas_apart = texture && desc.chart.is_some_and(|c| c.atlas_uvs != c.uvs);
        let p = Pipelines {
            ctx,
            desc,
            layout: self.layout,
            tint,
            specular,
            masked: desc.fur_mask.is_some(),
            atlas_apart,
            prefilter,
            mips,
            exact: self.exact.is_some(),
            sliced: self.sorted.is_some(),
        };
        if let Some(e) = &mut self.exact {
            e.create_resolve(ctx, &desc.target, self.layout)?;
        }
        let layers = layers_per_shell(self.bands * self.bands);
        let shells = p.family(Family::Shells, layers, self.bands)?;
        self.skin_pipeline = p.skin(shells.skin)?;
        p.per_mode(&shells, &self.modes, &mut self.shell_pipelines)?;
        if texture && self.lod_levels > 0 {
            self.texture_lod_pipeline = p.texture_lod(&shells)?;
        }
        let fins = match self.fins {
            Some(_) => Some(p.family(Family::Fins, layers, self.bands)?),
            None => None,
        };
        if let Some(f) = &fins {
            p.per_mode(f, &self.modes, &mut self.fin_pipelines)?;
        }
        if mips {
            // The level-zero frames' unfiltered shells (`level_zero.rs`).
            let z = self.zero.insert(LevelZero::empty());
            let images = [
                self.density.as_ref(),
                self.tint.as_ref().and_then(|t| t.image()),
                self.tangents.as_ref().and_then(|t| t.image()),
            ];
            z.make_views(ctx, images)?;
            let p = Pipelines {
                prefilter: false,
                mips: false,
                ..p
            };
            p.per_mode(&shells, &self.modes, &mut z.shell_pipelines)?;
            if texture && self.lod_levels > 0 {
                z.texture_lod_pipeline = p.texture_lod(&shells)?;
            }
            if let Some(f) = &fins {
                p.per_mode(f, &self.modes, &mut z.fin_pipelines)?;
            }
        }
        if fragment || texture {
            self.rotate = Some(ctx.create_compute_pipeline(&ComputePipelineDesc {
                name: "furprt mesh light rotation",
                spirv: shaders::MESH_ROTATE,
                bindings: &[
                    T::STORAGE_BUFFER,
                    T::STORAGE_BUFFER,
                    T::UNIFORM_BUFFER,
                    T::STORAGE_BUFFER,
                ],
                push_constant_bytes: 0,
                specialization: &[self.bands as u32],
            })?);
        }
        let n = FRAMES_IN_FLIGHT as u32;
        // The shells' sets (twice with mips: the level-zero frames'), the rotation's.
        self.pool = ctx.create_descriptor_pool(
            "furprt mesh descriptors",
            3 * n,
            &[
                (T::COMBINED_IMAGE_SAMPLER, 18 * n),
                (T::UNIFORM_BUFFER, 3 * n),
                (T::STORAGE_BUFFER, 22 * n),
            ],
        )?;
        let shell_sets = if self.zero.is_some() { 2 * n } else { n };
        let layouts: Vec<_> = (0..shell_sets)
            .map(|_| self.set_layout)
            .chain(
                self.rotate
                    .iter()
                    .flat_map(|p| (0..n).map(|_| p.set_layout)),
            )
            .collect();
        let mut sets = ctx.allocate_descriptor_sets(self.pool, &layouts)?;
        self.rotate_sets = sets.split_off(shell_sets as usize);
        if let Some(z) = &mut self.zero {
            z.sets = sets.split_off(FRAMES_IN_FLIGHT);
        }
        self.sets = sets;
        if mips && fragment {
            let per = layers_per_shell(self.bands * self.bands) as u32;
            let f = crate::render::filtered_transfer::FilteredTransfer::new(
                ctx,
                &crate::render::filtered_transfer::FilteredTransferDesc {
                    field: "MeshRendererDesc::transfer_view (the filtered copy's format)",
                    dims: [vol.width as u32, vol.height as u32, self.shells],
                    layers: self.shells * per,
                    per,
                    table: None,
                    levels: crate::gpu::memory::full_levels(vol.width as u32, vol.height as u32),
                    sampler: self.sampler,
                    transfer_view: desc.transfer_view,
                    transfer_format: desc.transfer_format,
                    pairs0: self.pre.as_ref().map(|p| p.level0.0.view),
                },
            )?;
            self.filtered = Some(f);
        }
        let (Some(density), Some(light)) = (&self.density, &self.local_light) else {
            return Ok(());
        };
        let (density, light) = (density.view, light.raw);
        if let (true, Some(chart)) = (texture, desc.chart) {
            let frames: Vec<_> = self
                .frames
                .iter()
                .map(|f| (f.raw, MESH_UNIFORM_BYTES))
                .collect();
            let size = checked.atlas_size;
            let map = lit::map(chart, size)?;
            let inputs = LitInputs {
                density: self.sampled(density),
                transfer: self.sampled(desc.transfer_view),
                frames: &frames,
                local_light: light,
                // Over UV0 itself with a whole tile × repeat, every atlas texel centre is
                // a tile texel centre.
                aligned: !atlas_apart
                    && [vol.width, vol.height]
                        .iter()
                        .zip(self.uv_repeat)
                        .all(|(t, r)| (*t as f64 * r as f64).fract() == 0.0),
                specular,
                filter: desc.filter,
                pairs: self.pre.as_ref().map(|p| self.sampled(p.level0.0.view)),
            };
            let (shells, bands) = (self.shells, self.bands);
            // The level-zero frames' plain atlas, relit from level 0 of the density.
            let plain = self.zero.as_ref().map(|z| LitInputs {
                density: self.sampled(z.view(0, density)),
                filter: crate::scene::Filter::None,
                pairs: None,
                ..inputs
            });
            self.atlas = Some(LitAtlas::new(ctx, &map, size, shells, bands, &inputs)?);
            if let (Some(plain), Some(z)) = (plain, &mut self.zero) {
                z.atlas = Some(LitAtlas::new(ctx, &map, size, shells, bands, &plain)?);
            }
        }
        // Fragment mode's shells read the filtered copy where there is one; the level-zero
        // frames read the bake's, and level 0 alone of every array.
        let own = |a: &Option<resources::VoxelArray>| {
            a.as_ref().map_or(vk::ImageView::null(), |t| t.view())
        };
        let images = sets::SetImages {
            density,
            transfer: self
                .filtered
                .as_ref()
                .map_or(desc.transfer_view, |f| f.image.view),
            lit: self.atlas.as_ref().and_then(|a| a.sampled()),
            tint: own(&self.tint),
            tangents: own(&self.tangents),
        };
        self.write_sets(ctx, &images, &self.sets, true);
        if let Some(z) = &self.zero {
            let zero = sets::SetImages {
                density: z.view(0, density),
                transfer: desc.transfer_view,
                lit: z.atlas.as_ref().and_then(|a| a.sampled()),
                tint: z.view(1, images.tint),
                tangents: z.view(2, images.tangents),
            };
            self.write_sets(ctx, &zero, &z.sets, false);
        }
        Ok(())
    }
}
