//! Fur over a triangle mesh: the baked tile laid over the mesh's UV chart, lit in each surface
//! point's own frame (docs/meshes.md).
//!
//! # Passes
//! * **Rotation** (compute, once per frame, outside rendering): `mesh_rotate.comp` turns the
//!   world environment's SH coefficients into every vertex's frame (`N`, `T`, `B = w·N × T`,
//!   taken to the world by the model matrix), for any band count 1–8, into a buffer of
//!   `ceil(K/4)` vec4 per vertex. Since a rotation is orthogonal, `dot(Rᵀe, t) = dot(e, R t)`:
//!   rotating the light once per vertex lights the tile's transfer as if every voxel's
//!   transfer had been turned onto the surface.
//! * **Skin** (opaque, depth writes, back faces culled), then **shells**: instanced indexed
//!   draws, shell `s` at `P + N·h·(s + ½)/S`, tile coordinates `UV·repeat`, depth tested
//!   without writes, back faces culled, blended `src·α + dst·(1 − α)`, innermost first, in
//!   the renderer's [`MeshOrder`] (docs/meshes.md, "Three orders"): the whole mesh in one
//!   draw (`shell`), one draw per view-depth slab of the posed clusters, farthest first
//!   (`sorted`, `sorted.rs`), or into per-pixel lists a resolve pass composites (`exact`,
//!   `exact.rs`).
//!
//! # Modes
//! * [`Mode::Fragment`]: the vertex's rotated light is interpolated to the fragment and dotted
//!   with the shell's `ceil(K/4)` transfer layers.
//! * [`Mode::Floor`]: one density fetch and a constant colour, the same shells: the raster
//!   floor (no rotation pass).
//! * [`Mode::Texture`]: the **lit atlas**. Once per frame `mesh_lit.comp` relights every
//!   texel of the mesh's UV chart and every shell (the texel's triangle's rotated light,
//!   interpolated at its centre, dotted with the transfer at `UV·repeat`) into an `RG16F`
//!   array (light/4π, density), so each shell fragment does one fetch and the fragments' cost
//!   no longer depends on the SH order. The atlas has `ceil(tile × repeat)` texels a side, so
//!   with a whole repeat its texels are the tile's; its map (which triangle covers which
//!   texel) is built once from [`MeshChart`] (`atlas.rs`). It is mapped over the chart's
//!   `atlas_uvs`, which must not reuse space (`crate::mesh::chart` lays out such a chart for
//!   any mesh); the tile stays at UV0 × repeat.
//!
//! # Filtering ([`MeshRendererDesc::filter`], docs/filtering.md "Meshes")
//! With `mip` or `prefiltered` the tile's arrays (density, tint, tangents) have mip chains,
//! fragment mode reads a filtered copy of the transfer (`super::filtered_transfer`), and the
//! lit atlas has as many levels as keep its islands apart (`atlas::apart_levels`), rebuilt
//! after each relight. Prefiltered, the alpha is the tile's `A / T_b` (the transmittance
//! pairs, binding 14) leaning toward the plain filtered opacity at an angle, and the light is
//! `W / weight`: the filtered copy over the light shell's `A + Y` in fragment mode, the
//! atlas's `(W, weight, W_S, 0)` in texture mode (`RGBA16F` with the highlight, else `RG16F`). The fins keep their plain filtered
//! density.
//!
//! # Recording contract (for embedding)
//! * The host owns the vertex and index buffers ([`MeshBuffers`]). The position, normal, UV
//!   and atlas UV streams are read as vertex attributes (`VERTEX_BUFFER` usage); the normal
//!   and tangent streams are also read by the rotation pass and the vertex shaders as storage
//!   buffers (`STORAGE_BUFFER` usage, offsets and strides multiples of 4: the extrusion normal,
//!   the highlight), and with fins the position, UV and atlas UV streams too. The
//!   host may rewrite any stream every frame (skinning): its writes must be visible to
//!   `COMPUTE_SHADER` and `VERTEX_SHADER` storage reads and `VERTEX_ATTRIBUTE_INPUT` before
//!   [`MeshRenderer::record_prepare`].
//! * [`MeshRenderer::record_upload`] once, as [`super::ShellRenderer::record_upload`]; the
//!   transfer array must be `SHADER_READ_ONLY_OPTIMAL` with its writes visible to compute and
//!   fragment shaders (`GpuBake::record_finish(…, Access::ShaderSampled)`).
//! * [`MeshRenderer::record_prepare`] per frame, outside any render pass, with the extent
//!   `record_draw` will draw into: it chooses the frame's shells (the unfiltered ones where
//!   [`MeshRendererDesc::footprint`] bounds every pixel to a texel, `level_zero.rs`), writes
//!   the frame slot's uniforms and descriptors from the host first (so the slot must not be in
//!   use by a frame in flight), then records the rotation pass and a barrier making its output
//!   visible to vertex shaders (texture mode: the atlas's relight and, filtered, its mips).
//! * [`MeshRenderer::record_draw`] inside the host's dynamic rendering (one colour and one
//!   depth attachment of the formats given at creation). It sets viewport and scissor, binds
//!   its pipelines, descriptor sets, vertex and index buffers and leaves them bound; it
//!   touches no image layout.
//! * **Sorted** ([`MeshOrder::Sorted`]): `record_prepare` also records the slab pass, which
//!   reads the position stream as a storage buffer (`STORAGE_BUFFER` usage; the host's writes
//!   visible to compute, as above), so the slabs follow the host's skinning. The host enables
//!   `shaderClipDistance` ([`crate::gpu::HostDesc::shader_clip_distance`]).
//! * **Dynamics** ([`MeshRendererDesc::dynamics`], docs/dynamics.md): a frame with
//!   [`MeshFrameDesc::dynamics`] makes `record_prepare` first step the fur tips
//!   ([`GpuDynamics`]'s contract: it reads the position stream, and the host's velocities
//!   where given, as storage buffers, their writes visible to compute) and the shells' and
//!   fins' vertex shaders bend by them (`shaders/include/bend.glsl`); a frame without draws
//!   straight fur and keeps the state. Still fur without forces draws the frame without
//!   dynamics, bit for bit.
//! * **Exact** ([`MeshOrder::Exact`], single-sampled, `fragmentStoresAndAtomics`): after the
//!   rendering of `record_draw` ends, [`MeshRenderer::record_exact_barrier`]; then, inside a
//!   second dynamic rendering of the colour attachment alone (loaded and stored),
//!   [`MeshRenderer::record_resolve`]; after it [`MeshRenderer::record_exact_readback`], and
//!   once the submission completed [`MeshRenderer::exact_counts`] says whether the lists held
//!   every fragment. The lists serve every frame slot: an exact frame's `record_prepare` is
//!   ordered after the previous frame's resolve by its barrier.

mod abi;
mod atlas;
mod create;
mod desc;
mod dynamics;
mod exact;
pub mod fins;
mod lit;
mod maps;
mod order;
mod ordering;
mod pipelines;
mod readback;
mod sets;
mod sorted;
mod uniform;
mod upload;

use ash::vk;

use self::abi::MeshPush;
use self::desc::Built;
pub use self::desc::{
    lit_atlas_size, MeshBuffers, MeshChart, MeshDynamicsDesc, MeshFrameDesc, MeshGeometry,
    MeshRendererDesc, Stream, VertexLayout, MAX_ATLAS_SIDE, MAX_MESH_BANDS,
};
pub use self::dynamics::{DynamicsFrame, GpuDynamics, GpuTip};
pub use self::exact::{ExactCounts, OIT_MAX};
use self::fins::FinRecords;
pub use self::order::{
    ExactDesc, MeshOrder, SortedDesc, DEFAULT_EXACT_FRAGMENTS, DEFAULT_SLICES, EXACT_NODE_BYTES,
};
pub use self::sorted::{MAX_CLUSTERS, SLICES_RANGE};
mod extrude;
mod footprint;
mod level_zero;
mod skinning;
pub use self::footprint::MeshFootprint;
use self::level_zero::LevelZero;
use self::lit::LitAtlas;
use self::maps::MapImages;
pub use self::maps::SurfaceMaps;
pub use self::skinning::{GpuSkin, SkinDesc, SkinTargets};
pub use self::upload::MeshUpload;
use super::lod;
use super::resources::{self, FRAMES_IN_FLIGHT};
use super::shells::pipelines::LEVEL_ZERO_BOUND;
use super::shells::Mode;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::{whole_buffer, write};
use crate::gpu::graphics::set_viewport;
use crate::gpu::memory::{Buffer, Image};
use crate::gpu::pipeline::ComputePipeline;
use crate::gpu::Context;

pub struct MeshRenderer {
    density: Option<Image>,
    /// Prefiltered: the tile's transmittance pairs (`mesh_shade.glsl`'s `trans_tex`, and
    /// their level 0 for the lit atlas's relight).
    pre: Option<resources::PrefilterArrays>,
    /// Fragment mode with mips: the filtered copy of the transfer the shells read instead of
    /// the bake's.
    filtered: Option<super::filtered_transfer::FilteredTransfer>,
    filter: crate::scene::Filter,
    /// With mips: the level-zero frames' resources (`level_zero.rs`).
    zero: Option<LevelZero>,
    /// The level-zero bound's mesh ([`MeshRendererDesc::footprint`]).
    footprint: Option<MeshFootprint>,
    /// Per frame slot, the level-zero bound `record_prepare` read (its choice:
    /// [`MeshRenderer::level_zero`]).
    slot_bound: [f32; FRAMES_IN_FLIGHT],
    staging: Option<Buffer>,
    /// `ceil(K/4)` vec4 of rotated light per vertex.
    local_light: Option<Buffer>,
    frames: Vec<Buffer>,
    sampler: vk::Sampler,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    skin_pipeline: vk::Pipeline,
    /// Per mode (fragment, texture, floor); null where not built.
    shell_pipelines: [vk::Pipeline; 3],
    /// Texture mode's shells at a level of detail > 0 (`mesh_shade.glsl`'s LOD_ALPHA); null
    /// without texture mode or levels.
    texture_lod_pipeline: vk::Pipeline,
    rotate: Option<ComputePipeline>,
    /// Texture mode only.
    atlas: Option<LitAtlas>,
    /// The extrusion normal's weld table (`extrude.rs`; empty without
    /// [`MeshRendererDesc::smooth_extrusion`]).
    welds: Option<extrude::Welds>,
    /// With [`MeshRendererDesc::fins`]: the edge records and a fin pipeline per built mode.
    fins: Option<FinRecords>,
    fin_pipelines: [vk::Pipeline; 3],
    /// Length, density and colour maps (1×1 white where none is given).
    maps: Option<MapImages>,
    tint: Option<resources::VoxelArray>,
    tangents: Option<resources::VoxelArray>,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    rotate_sets: Vec<vk::DescriptorSet>,
    uv_repeat: [f32; 2],
    vertex_layout: VertexLayout,
    max_vertices: u32,
    shells: u32,
    bands: usize,
    modes: [bool; 3],
    /// The levels of detail built.
    lod_levels: u32,
    /// Applied after the host's projection ([`crate::gpu::graphics::TargetDesc::clip`]).
    clip: glam::Mat4,
    /// The sorted order's clusters (`sorted.rs`).
    sorted: Option<sorted::SortedClusters>,
    /// The exact order's lists (`exact.rs`).
    exact: Option<exact::ExactLists>,
    /// Fur that moves: the tips' state and the bend law it was built with (`dynamics.rs`,
    /// `bend.glsl`).
    dynamics: Option<(GpuDynamics, MeshDynamicsDesc)>,
    /// Timestamps around the tips' step ([`MeshRenderer::set_dynamics_timestamps`]).
    dynamics_queries: Option<(vk::QueryPool, u32)>,
}

fn rgba([r, g, b]: [f32; 3]) -> [f32; 4] {
    [r, g, b, 1.0]
}

fn destroyed() -> Error {
    resources::destroyed("MeshRenderer")
}

impl MeshRenderer {
    pub fn new(ctx: &Context, desc: &MeshRendererDesc<'_>) -> Result<MeshRenderer> {
        let checked = desc.check(ctx)?;
        let (l, vol) = (desc.layout, desc.volume);
        let mut r = MeshRenderer {
            density: None,
            pre: None,
            filtered: None,
            filter: desc.filter,
            zero: None,
            footprint: desc.footprint,
            slot_bound: [f32::INFINITY; FRAMES_IN_FLIGHT],
            staging: None,
            local_light: None,
            frames: vec![],
            sampler: vk::Sampler::null(),
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            skin_pipeline: vk::Pipeline::null(),
            shell_pipelines: [vk::Pipeline::null(); 3],
            texture_lod_pipeline: vk::Pipeline::null(),
            rotate: None,
            atlas: None,
            welds: None,
            fins: None,
            fin_pipelines: [vk::Pipeline::null(); 3],
            maps: None,
            tint: None,
            tangents: None,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            rotate_sets: vec![],
            uv_repeat: desc.uv_repeat,
            clip: desc.target.clip(),
            vertex_layout: l,
            max_vertices: desc.max_vertices,
            shells: vol.shells as u32,
            bands: desc.bands,
            modes: Mode::ALL.map(|m| desc.modes.contains(&m)),
            lod_levels: desc.lod_levels,
            sorted: None,
            exact: None,
            dynamics: None,
            dynamics_queries: None,
        };
        match r.create(ctx, desc, &checked) {
            Ok(()) => Ok(r),
            Err(e) => {
                let _ = r.destroy(ctx);
                Err(e)
            }
        }
    }

    /// Refuses a frame this renderer cannot record (see [`MeshFrameDesc::check`]).
    fn check_frame(&self, frame: &MeshFrameDesc<'_>) -> Result<()> {
        if self.density.is_none() {
            return Err(destroyed());
        }
        frame.check(&Built {
            modes: self.modes,
            lod_levels: self.lod_levels,
            bands: self.bands,
            max_vertices: self.max_vertices,
            fins: self.fins.is_some(),
            weld_vertices: self.weld_vertices(),
            specular: self.tangents.as_ref().is_some_and(|t| t.on),
            layout: self.vertex_layout,
            dynamics: self.dynamics.is_some(),
        })
    }

    /// Records the density upload (see the recording contract).
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `ctx.device` in the recording state, outside a render pass.
    pub unsafe fn record_upload(&self, ctx: &Context, cmd: vk::CommandBuffer) -> Result<()> {
        let (Some(density), Some(staging)) = (&self.density, &self.staging) else {
            return Err(destroyed());
        };
        let d = &ctx.device;
        // The lit atlas's pass samples them in compute, the shells in fragment shaders.
        let sampled =
            |i: &Image| barrier::image(i.raw, Access::TransferWrite, Access::ShaderSampled);
        let images = [sampled(density)];
        unsafe {
            crate::gpu::memory::record_levels_to_image(d, cmd, staging, density, 2);
            if let Some(p) = &self.pre {
                p.record_upload(d, cmd);
            }
            barrier::record(d, cmd, &[], &images);
            if let Some(f) = &self.filtered {
                f.record_upload(d, cmd);
            }
            let plain = self.zero.as_ref().and_then(|z| z.atlas.as_ref());
            for a in self.atlas.iter().chain(plain) {
                a.record_upload(d, cmd);
            }
            if let Some(m) = &self.maps {
                m.record_upload(d, cmd);
            }
            for t in self.tint.iter().chain(&self.tangents) {
                t.record_upload(d, cmd);
            }
        }
        Ok(())
    }

    /// Writes the frame's uniforms and descriptors and, in fragment and texture modes, records
    /// the rotation pass (and in texture mode the atlas's relighting).
    ///
    /// # Safety
    /// * As for [`MeshRenderer::record_upload`], after it; `frame.frame_slot`'s uniforms and
    ///   descriptor sets must not be in use by a frame still in flight; the host's buffers are
    ///   alive and their writes visible (the recording contract).
    pub unsafe fn record_prepare(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        frame: &MeshFrameDesc<'_>,
        extent: vk::Extent2D,
    ) -> Result<()> {
        self.check_frame(frame)?;
        let u = self.frame_uniform(frame)?;
        // The level-zero shells where no pixel covers more than a texel along the normal
        // (`footprint.rs`), with the viewport `record_draw` will set.
        let vp = crate::gpu::graphics::viewport_or(frame.viewport, extent);
        let pixels = glam::Vec2::new(vp.width, vp.height.abs());
        let bound = self.footprint.map_or(f32::INFINITY, |f| {
            f.texels_per_pixel(frame.model, frame.view, self.clip * frame.proj, pixels)
        });
        self.slot_bound[frame.frame_slot] = bound;
        let zero = self.level_zero(frame.frame_slot);
        let m = &frame.mesh;
        let l = self.vertex_layout;
        self.frames[frame.frame_slot].write(0, bytemuck::bytes_of(&u))?;
        // Every frame, fins or not, highlight or not: every binding of a set is written
        // (`Quirks`).
        {
            let g = self.shell_set(frame.frame_slot);
            let info = |s: Stream| whole_buffer(s.buffer);
            let (p, n, uv, t, a) = (
                info(m.position),
                info(m.normal),
                info(m.uv),
                info(m.tangent),
                info(m.atlas_uv),
            );
            use vk::DescriptorType as T;
            let mut writes = vec![
                write(g, 10, T::STORAGE_BUFFER).buffer_info(&t),
                write(g, 12, T::STORAGE_BUFFER).buffer_info(&n),
            ];
            if self.fins.is_some() {
                writes.extend([
                    write(g, 17, T::STORAGE_BUFFER).buffer_info(&p),
                    write(g, 18, T::STORAGE_BUFFER).buffer_info(&uv),
                    write(g, 19, T::STORAGE_BUFFER).buffer_info(&a),
                ]);
            }
            // SAFETY: the slot's set is not in use (the caller's contract).
            unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        }
        // SAFETY: outside rendering (the caller's contract); the state, lists and clusters are
        // alive; the host's position stream is (the contract).
        unsafe {
            let stamp = |q: u32| {
                if let Some((pool, first)) = self.dynamics_queries {
                    let all = vk::PipelineStageFlags2::ALL_COMMANDS;
                    ctx.device.cmd_write_timestamp2(cmd, all, pool, first + q);
                }
            };
            stamp(0);
            if let (Some((g, _)), Some(step)) = (&mut self.dynamics, &frame.dynamics) {
                let positions = (m.position, l.position_stride);
                g.record_step(ctx, cmd, frame.frame_slot, positions, frame.model, step)?;
            }
            stamp(1);
            if let Some(e) = &self.exact {
                e.record_clear(ctx, cmd, extent)?;
            }
            if let Some(s) = &self.sorted {
                // The view looks along −z of view space.
                let forward = -frame.view.inverse().z_axis.truncate();
                let shells = lod::shells_at(frame.lod, self.shells);
                let placed = (frame.model, forward);
                // Bent fur reaches up to its bound farther across the surface.
                let bend = self.frame_bend(frame).map_or(0.0, |b| b.max_bend);
                let reach = (frame.fur_height, frame.fur_height * bend);
                s.record_slice(
                    ctx,
                    cmd,
                    frame.frame_slot,
                    m,
                    l.position_stride,
                    placed,
                    reach,
                    shells,
                )?;
            }
        }
        if frame.mode == Mode::Floor {
            return Ok(());
        }
        let (Some(rotate), Some(light)) = (&self.rotate, &self.local_light) else {
            return Err(destroyed());
        };
        let d = &ctx.device;
        let set = self.rotate_sets[frame.frame_slot];
        let i_normal = [vk::DescriptorBufferInfo::default()
            .buffer(m.normal.buffer)
            .range(vk::WHOLE_SIZE)];
        let i_tangent = [vk::DescriptorBufferInfo::default()
            .buffer(m.tangent.buffer)
            .range(vk::WHOLE_SIZE)];
        use vk::DescriptorType as T;
        unsafe {
            d.update_descriptor_sets(
                &[
                    write(set, 0, T::STORAGE_BUFFER).buffer_info(&i_normal),
                    write(set, 1, T::STORAGE_BUFFER).buffer_info(&i_tangent),
                ],
                &[],
            );
            // The previous frame's vertex shaders or atlas pass read the buffer rewritten here.
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(
                    light.raw,
                    Access::StorageRead,
                    Access::ComputeWrite,
                )],
                &[],
            );
            rotate.record_dispatch(d, cmd, set, &[], [m.vertex_count.div_ceil(64), 1, 1]);
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(
                    light.raw,
                    Access::ComputeWrite,
                    Access::StorageRead,
                )],
                &[],
            );
            if frame.mode == Mode::Texture {
                let plain = self
                    .zero
                    .as_ref()
                    .filter(|_| zero)
                    .and_then(|z| z.atlas.as_ref());
                let atlas = plain.or(self.atlas.as_ref()).ok_or_else(destroyed)?;
                atlas.record_relight(d, cmd, frame.frame_slot, frame.lod)?;
            }
        }
        Ok(())
    }

    /// The bend law of a frame that steps the fur tips (`None`: the fur is straight).
    fn frame_bend(&self, frame: &MeshFrameDesc<'_>) -> Option<&MeshDynamicsDesc> {
        frame.dynamics.and(self.dynamics.as_ref()).map(|(_, b)| b)
    }

    /// Makes [`MeshRenderer::record_prepare`] write timestamps `first` and `first + 1` of
    /// `pool` around the fur tips' step (both at once where there is none); `None`: no
    /// timestamps. The pool outlives the frames recorded with it, and the host resets the two
    /// queries before each frame.
    pub fn set_dynamics_timestamps(&mut self, queries: Option<(vk::QueryPool, u32)>) {
        self.dynamics_queries = queries;
    }

    /// The fur tips' state after the last completed submission, copied out in a submission
    /// of its own (empty without [`MeshRendererDesc::dynamics`]).
    pub fn tips(&self, ctx: &Context) -> Result<Vec<GpuTip>> {
        self.dynamics
            .as_ref()
            .map_or(Ok(vec![]), |(d, _)| d.read_state(ctx))
    }

    /// Restarts every tip: each takes its static deflection at its next step (a host's cut or
    /// teleport; no-op without [`MeshRendererDesc::dynamics`]). Touches nothing on the GPU
    /// now, so frames may be in flight.
    pub fn reset_dynamics(&mut self) {
        if let Some((d, _)) = &mut self.dynamics {
            d.reset();
        }
    }

    /// The shells set of `slot`'s frame: the level-zero frames' where `record_prepare` chose
    /// them.
    fn shell_set(&self, slot: usize) -> vk::DescriptorSet {
        match &self.zero {
            Some(z) if self.level_zero(slot) => z.sets[slot],
            _ => self.sets[slot],
        }
    }

    /// Whether the last [`MeshRenderer::record_prepare`] of `slot` chose the level-zero
    /// shells (docs/filtering.md, "Meshes").
    pub fn level_zero(&self, slot: usize) -> bool {
        self.zero.is_some() && self.texels_per_pixel(slot) <= LEVEL_ZERO_BOUND
    }

    /// The level-zero bound the last [`MeshRenderer::record_prepare`] of `slot` read
    /// ([`MeshFootprint::texels_per_pixel`]; infinite without a footprint).
    pub fn texels_per_pixel(&self, slot: usize) -> f32 {
        self.slot_bound.get(slot).copied().unwrap_or(f32::INFINITY)
    }

    /// The vertices the extrusion's weld table covers (0: none).
    fn weld_vertices(&self) -> u32 {
        self.welds.as_ref().map_or(0, |w| w.vertices)
    }

    /// The fins built (the mesh's edges; 0 without [`MeshRendererDesc::fins`]).
    pub fn fin_count(&self) -> u32 {
        self.fins.as_ref().map_or(0, |f| f.count)
    }

    /// How the shells are filtered ([`MeshRendererDesc::filter`]).
    pub fn filter(&self) -> crate::scene::Filter {
        self.filter
    }

    /// The lit atlas's mip levels (0 without texture mode): as many as keep its islands
    /// apart, with a filter that has mips (docs/filtering.md, "Meshes").
    pub fn atlas_levels(&self) -> u32 {
        self.atlas.as_ref().map_or(0, |a| a.levels())
    }

    /// The lit atlas's size in texels (`[0, 0]` without texture mode).
    pub fn atlas_size(&self) -> [u32; 2] {
        self.atlas.as_ref().map_or([0, 0], |a| a.size())
    }

    /// Records the skin and shell draws into the host's active dynamic rendering (see the
    /// recording contract).
    ///
    /// # Safety
    /// * `cmd` is inside `vkCmdBeginRendering` with the attachments `target` states at
    ///   creation ([`crate::gpu::graphics::TargetDesc`]);
    /// * [`MeshRenderer::record_prepare`] was recorded for this frame, with the same
    ///   `frame_slot` and mesh, earlier in the same command buffer and outside the rendering.
    pub unsafe fn record_draw(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        frame: &MeshFrameDesc<'_>,
    ) -> Result<()> {
        self.check_frame(frame)?;
        let d = &ctx.device;
        let m = &frame.mesh;
        let vf = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        // The pixel's width across the ray per unit of clip w, vertically, for the projection
        // after the host's clip matrix (`mesh_shade.glsl`'s lean).
        let viewport = crate::gpu::graphics::viewport_or(frame.viewport, extent);
        let p11 = (self.clip * frame.proj).y_axis.y;
        let pixel = footprint::pixel_width(p11, viewport.height);
        unsafe {
            set_viewport(d, cmd, extent, frame.viewport);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &[self.shell_set(frame.frame_slot)],
                &[],
            );
            d.cmd_bind_vertex_buffers(
                cmd,
                0,
                &[
                    m.position.buffer,
                    m.normal.buffer,
                    m.uv.buffer,
                    m.atlas_uv.buffer,
                ],
                &[
                    m.position.offset,
                    m.normal.offset,
                    m.uv.offset,
                    m.atlas_uv.offset,
                ],
            );
            d.cmd_bind_index_buffer(
                cmd,
                m.index.buffer,
                m.index.offset,
                self.vertex_layout.index_type,
            );
            let group = lod::group(frame.lod);
            let lod_offset = lod::layer_offset(frame.lod, self.shells);
            // Skin, fins, then the shells over them (docs/fins-lod-shading.md: a fin stands
            // in the middle of the fur a grazing ray crosses, and the shells in front of it
            // must cover its root).
            let mode = Mode::index(frame.mode);
            let shells = lod::shells_at(frame.lod, self.shells);
            // (pipeline, is_skin, fin fade, instances, indexed: the mesh's triangles; else the
            // fins' instanced quads, pulled from storage buffers)
            let mut draws = vec![(self.skin_pipeline, 1, 0.0, 1, true)];
            // The level-zero frames' pipelines where `record_prepare` chose them.
            let (shell_pipelines, texture_lod, fin_pipelines) = match &self.zero {
                Some(z) if self.level_zero(frame.frame_slot) => {
                    (z.shell_pipelines, z.texture_lod_pipeline, z.fin_pipelines)
                }
                _ => (
                    self.shell_pipelines,
                    self.texture_lod_pipeline,
                    self.fin_pipelines,
                ),
            };
            if let (Some(fade), Some(f)) = (frame.fins, &self.fins) {
                if f.count > 0 {
                    draws.push((fin_pipelines[mode], 0, fade, f.count, false));
                }
            }
            let shell_pipeline = match (frame.mode, frame.lod) {
                (Mode::Texture, 1..) => texture_lod,
                _ => shell_pipelines[mode],
            };
            draws.push((shell_pipeline, 0, 0.0, shells, true));
            let push = |pipeline, is_skin, fin_fade, slice| {
                let push = MeshPush {
                    is_skin,
                    lod_group: group,
                    lod_offset,
                    fin_fade,
                    pixel,
                    slice,
                };
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                d.cmd_push_constants(cmd, self.layout, vf, 0, bytemuck::bytes_of(&push));
            };
            // Set 1: the exact order's lists, or the sorted order's slab planes.
            let second = match (&self.exact, &self.sorted) {
                (Some(e), _) => Some(e.set),
                (_, Some(s)) => Some(s.planes_set),
                _ => None,
            };
            if let Some(set) = second {
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.layout,
                    1,
                    &[set],
                    &[],
                );
            }
            if let Some(s) = &self.sorted {
                // The skin as the host's triangles; then slab after slab, farthest first
                // (`sorted.rs`), its fins and then its shells, clipped to the slab.
                let (skin, rest) = draws.split_first().ok_or_else(destroyed)?;
                push(skin.0, skin.1, skin.2, 0);
                d.cmd_draw_indexed(cmd, m.index_count, 1, 0, 0, 0);
                let (Some(slab_draws), Some(fin_draws)) = (&s.draws, &s.fin_draws) else {
                    return Err(destroyed());
                };
                d.cmd_bind_index_buffer(cmd, s.index_buffer()?, 0, vk::IndexType::UINT32);
                let fin = rest.iter().find(|t| !t.4).copied();
                let shell = rest.iter().find(|t| t.4).copied().ok_or_else(destroyed)?;
                for k in 0..s.slices {
                    if let Some(f) = fin {
                        push(f.0, f.1, f.2, k);
                        let at = sorted::FIN_DRAW_BYTES * u64::from(k);
                        d.cmd_draw_indirect(cmd, fin_draws.raw, at, 1, 0);
                    }
                    push(shell.0, shell.1, shell.2, k);
                    let at = sorted::DRAW_BYTES * u64::from(k);
                    d.cmd_draw_indexed_indirect(cmd, slab_draws.raw, at, 1, 0);
                }
                return Ok(());
            }
            for (pipeline, is_skin, fin_fade, instances, indexed) in draws {
                push(pipeline, is_skin, fin_fade, 0);
                if indexed {
                    d.cmd_draw_indexed(cmd, m.index_count, instances, 0, 0, 0);
                } else {
                    // A fin is a 4-vertex strip.
                    d.cmd_draw(cmd, 4, instances, 0, 0);
                }
            }
        }
        Ok(())
    }

    /// Destroys everything this renderer created (once the GPU is done with it).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let d = &ctx.device;
        let mut result = Ok(());
        if let Some(mut s) = self.sorted.take() {
            result = result.and(s.destroy(ctx));
        }
        if let Some(mut e) = self.exact.take() {
            result = result.and(e.destroy(ctx));
        }
        if let Some((mut g, _)) = self.dynamics.take() {
            result = result.and(g.destroy(ctx));
        }
        let fins = self.fins.take().map(|f| f.buffer);
        let welds = self.welds.take().map(|w| w.buffer);
        for b in [self.staging.take(), self.local_light.take(), fins, welds]
            .into_iter()
            .flatten()
            .chain(self.frames.drain(..))
        {
            result = result.and(ctx.destroy_buffer(b));
        }
        if let Some(i) = self.density.take() {
            result = result.and(ctx.destroy_image(i));
        }
        if let Some(p) = self.pre.take() {
            result = result.and(p.destroy(ctx));
        }
        if let Some(f) = self.filtered.take() {
            result = result.and(f.destroy(ctx));
        }
        if let Some(mut z) = self.zero.take() {
            result = result.and(z.destroy(ctx));
        }
        if let Some(p) = self.rotate.take() {
            ctx.destroy_compute_pipeline(p);
        }
        if let Some(mut a) = self.atlas.take() {
            result = result.and(a.destroy(ctx));
        }
        if let Some(mut m) = self.maps.take() {
            result = result.and(m.destroy(ctx));
        }
        for mut t in self.tint.take().into_iter().chain(self.tangents.take()) {
            result = result.and(t.destroy(ctx));
        }
        // SAFETY: created by this renderer; null handles are ignored by Vulkan.
        unsafe {
            let pipelines = self
                .shell_pipelines
                .into_iter()
                .chain([self.texture_lod_pipeline])
                .chain(self.fin_pipelines);
            for p in std::iter::once(self.skin_pipeline).chain(pipelines) {
                d.destroy_pipeline(p, None);
            }
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
            d.destroy_sampler(self.sampler, None);
        }
        self.skin_pipeline = vk::Pipeline::null();
        self.shell_pipelines = [vk::Pipeline::null(); 3];
        self.texture_lod_pipeline = vk::Pipeline::null();
        self.fin_pipelines = [vk::Pipeline::null(); 3];
        self.layout = vk::PipelineLayout::null();
        self.set_layout = vk::DescriptorSetLayout::null();
        self.sampler = vk::Sampler::null();
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        result
    }
}

impl crate::gpu::Destroy for MeshRenderer {
    fn destroy(&mut self, ctx: &Context) -> Result<()> {
        MeshRenderer::destroy(self, ctx)
    }
}
