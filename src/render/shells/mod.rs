//! The shell renderer (paper §2.4): a flat patch of skin, and over it the concentric shells,
//! drawn skin to tip with alpha blending and a depth test against the skin.
//!
//! # Draws
//! The skin quad (opaque, depth write), then with fins the patch's fins (one instanced draw,
//! [`super::fins`]), then every shell in one instanced draw (instance `s` is the plane through
//! shell `s`'s voxel centres), blended `src·α + dst·(1 − α)` with the depth test on and depth
//! writes off. Instances rasterise in order, so the shells blend back to front for a camera
//! above the skin. With per-shell band counts in fragment mode the shells are drawn in runs of
//! equal layer counts, one draw each, in the same order.
//!
//! # Modes
//! * [`Mode::Fragment`]: the paper's method, a K-term dot product per fragment over the
//!   shell's `ceil(K/4)` transfer layers (plus the density fetch).
//! * [`Mode::Texture`]: `lit.comp` evaluates `Σ e_i t_i` once per voxel per frame into a lit
//!   texture array (`RG16F`: light/4π, density), so each fragment does one fetch and the frame
//!   cost no longer depends on the SH order.
//! * [`Mode::Floor`]: the same draws with a one-fetch, constant-colour shader: the raster limit.
//!
//! The layer count `ceil(K/4)` is a specialization constant of the fragment-mode shader and
//! of `lit.comp`, so their loops have constant trip counts and only the scene's K is compiled
//! (like the bake's accumulator).
//!
//! Only the modes in [`ShellRendererDesc::modes`] are built: a renderer without
//! [`Mode::Texture`] compiles no relighting pipeline and allocates no lit array, and one
//! without [`Mode::Fragment`] compiles no K-term shader. A frame in a mode not built is refused
//! with a typed error. (The skin is drawn by the floor shader's skin path in every mode.)
//!
//! # Recording contract (for embedding)
//! * [`ShellRenderer::record_upload`] once: the density array goes up; afterwards density and
//!   lit arrays are in `SHADER_READ_ONLY_OPTIMAL`. The transfer array must be in
//!   `SHADER_READ_ONLY_OPTIMAL` with its writes visible to compute and fragment shaders
//!   (`GpuBake::record_finish(…, Access::ShaderSampled)`).
//! * [`ShellRenderer::record_prepare`] per frame, outside any render pass, with the extent the
//!   frame's `record_shells` will draw into: in texture mode it relights the lit array (it
//!   leaves it `SHADER_READ_ONLY_OPTIMAL`). It writes the frame's uniform slot from the host
//!   first, so the slot must not be in use by a frame in flight: use `frame_slot` = frame
//!   index modulo [`FRAMES_IN_FLIGHT`]. With mips it also chooses the frame's pipelines
//!   ([`pipelines`]: level 0 alone where no pixel covers more than a texel, and then it
//!   rebuilds no mips), which `record_shells` of the same slot draws with.
//! * [`ShellRenderer::record_shells`] inside the host's dynamic rendering (colour and depth
//!   attachments of the formats given at creation), with the host's view, projection,
//!   model transform and viewport ([`FrameDesc`]). It touches no image layout: the
//!   attachments stay as the host's rendering has them (`COLOR_ATTACHMENT_OPTIMAL`,
//!   `DEPTH_ATTACHMENT_OPTIMAL`).

use ash::vk;
use glam::Mat4;

use super::abi::ShellPush;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::graphics::{set_viewport, TargetDesc};
use crate::gpu::memory::{Buffer, Image};
use crate::gpu::pipeline::ComputePipeline;
use crate::gpu::{shaders, Context};

pub use super::resources::FRAMES_IN_FLIGHT;
use super::{lod, resources};

mod create;
pub mod pipelines;
mod prepare;

pub use crate::scene::Filter;
pub use crate::scene::RenderMode as Mode;

/// Creation parameters of a [`ShellRenderer`].
#[derive(Clone, Debug)]
pub struct ShellRendererDesc<'a> {
    pub volume: &'a DensityVolume,
    /// The bake's transfer texture array (view over all layers).
    pub transfer_view: vk::ImageView,
    pub bands: usize,
    /// The host's attachments: formats, depth convention, samples, alpha to coverage
    /// (checked at creation, [`TargetDesc::check`]).
    pub target: TargetDesc,
    /// The modes frames may use (at least one); nothing is built for the others.
    pub modes: &'a [Mode],
    /// Levels of detail frames may use, `0 ..= lod::MAX_LEVELS` (0: only every shell; each
    /// level adds its combined opacities to the density array).
    pub lod_levels: u32,
    /// Per-hair colour variation over the volume (`fur::TintVolume::from_scene`); `None`: none.
    pub tint: Option<&'a crate::fur::TintVolume>,
    /// The hairs' tangents over the volume (`fur::TangentVolume::from_scene`), which the strand
    /// highlight needs ([`super::specular`]); `None`: frames draw none, and the pipelines are
    /// the plain ones.
    pub tangents: Option<&'a crate::fur::TangentVolume>,
    /// The transfer in clustered-PCA form (`compress`): `transfer_view` is then its stored
    /// form ([`super::TransferArray::compressed`]), lit from the cluster table projected each
    /// frame: per voxel in texture mode, per fragment from the four texels the bilinear filter
    /// would blend in fragment mode (cluster ids cannot be filtered). No highlight.
    pub compressed: Option<&'a crate::compress::Compressed>,
    /// Per-shell band counts: `transfer_view` is then in their layout
    /// ([`crate::transfer::ShellBands`], [`super::TransferArray::per_shell`]), each shell's
    /// loops running over its own layers. Not with `compressed`.
    pub shell_bands: Option<&'a crate::transfer::ShellBands>,
    /// The patch's fins, this many per tile and axis ([`super::fins`],
    /// `1 ..= MAX_FIN_SLICES`); `None`: none are built. (A mesh's fins are
    /// `MeshSurface::fins`.)
    pub fin_slices: Option<u32>,
    /// How the arrays are filtered where a pixel covers several texels (docs/filtering.md):
    /// with mips, every array gets a mip chain (the lit array's rebuilt each frame), and
    /// fragment mode reads the renderer's own filtered copy of the transfer (made at upload,
    /// premultiplied for [`Filter::Prefiltered`]; not with `compressed`, whose ids cannot be
    /// filtered: its light stays bilinear at level 0).
    pub filter: Filter,
    /// With mips, draw every frame with the filter's shells, also where no pixel covers more
    /// than a texel (the unfiltered shells then draw the same image at their cost, "A texel
    /// per pixel and below" in docs/filtering.md): to check or time the filtered shells at
    /// any view. Nothing is built for those frames then.
    pub filter_every_frame: bool,
    /// `transfer_view`'s format (`RGBA16F` or `RGBA32F`): the filtered copy's.
    pub transfer_format: vk::Format,
}

/// Per-frame parameters.
#[derive(Clone, Debug)]
pub struct FrameDesc<'a> {
    /// Patch space → the host's world. Patch space: the skin is the plane z = 0, z (the fur)
    /// points up, the patch spans `[-half_extent, half_extent]²`, and lengths are in the
    /// scene's world units.
    pub model: Mat4,
    /// The host's world → view and view → clip (Vulkan clip space, depth 0..1).
    pub view: Mat4,
    pub proj: Mat4,
    /// The viewport (and scissor) to draw into; `None`: the whole `extent` of the draw call.
    pub viewport: Option<vk::Viewport>,
    pub half_extent: f32,
    /// Environment SH coefficients (`bands²` of them).
    pub env: &'a [f64],
    pub fur_colour: [f32; 3],
    pub skin_colour: [f32; 3],
    pub mode: Mode,
    /// The level of detail: draw `ceil(S / 2^lod)` shells (0: every shell; at most
    /// [`ShellRendererDesc::lod_levels`]; [`super::lod`]).
    pub lod: u32,
    /// The strand highlight ([`super::specular`]; needs [`ShellRendererDesc::tangents`]).
    pub specular: Option<super::Specular>,
    /// The patch's fins, with this fade of `|eye · N|` (`0 ..= 1`,
    /// [`super::fins::fin_opacity`]; needs [`ShellRendererDesc::fin_slices`]); `None`: none.
    pub fins: Option<f32>,
    /// Which uniform slot this frame uses (`0..FRAMES_IN_FLIGHT`).
    pub frame_slot: usize,
}

pub struct ShellRenderer {
    density: Option<Image>,
    /// With [`Filter::Prefiltered`]: the transmittance pairs ([`resources::PrefilterArrays`]),
    /// and in texture mode the relighting's second output, the prefiltered level 0 that the
    /// lit array's levels 1 and above are built from (`lit_mips`).
    pre: Option<resources::PrefilterArrays>,
    lit_global: Option<Image>,
    /// With mips in texture mode: the lit array's per-frame mip rebuild, from `lit_global`
    /// (prefiltered) or the lit array's own level 0 (`mip`).
    lit_mips: Option<crate::gpu::downsample::Downsample>,
    /// Prefiltered in texture mode: the unfiltered lit array (`RG16F`, one level) that
    /// level-zero frames relight and sample instead (`pipelines.rs`), its relighting (`lit.comp`
    /// without PREFILTER); `lit_sets[FRAMES_IN_FLIGHT ..]` are its sets, one per slot.
    plain_lit: Option<(Image, ComputePipeline)>,
    /// The lit array's level 0 alone (its storage view; null without texture mode).
    lit_storage: vk::ImageView,
    /// Fragment mode with mips: the filtered copy of the transfer, its level-0 view, the pass
    /// that writes it and that pass's set.
    filtered: Option<crate::render::filtered_transfer::FilteredTransfer>,
    filter: Filter,
    /// Timestamps around the lit array's mip rebuild ([`ShellRenderer::set_mip_timestamps`]).
    mip_queries: Option<(vk::QueryPool, u32)>,
    lit: Option<Image>,
    staging: Option<Buffer>,
    frames: Vec<Buffer>,
    sampler: vk::Sampler,
    graphics_set_layout: vk::DescriptorSetLayout,
    graphics_layout: vk::PipelineLayout,
    skin_pipeline: vk::Pipeline,
    /// The shells' and fins' pipelines of the renderer's filter, and with mips the unfiltered
    /// ones of frames at a texel per pixel and below ([`pipelines`]).
    pipelines: [pipelines::Pipelines; 2],
    /// Per frame slot the set [`ShellRenderer::record_prepare`] chose for the frame, which
    /// [`ShellRenderer::record_shells`] draws with (the lit array's mips are rebuilt only for
    /// frames drawn filtered).
    slot_sets: [usize; FRAMES_IN_FLIGHT],
    /// With mips: level 0 alone of the density, tint and tangent arrays, which the level-zero
    /// graphics sets name (`graphics_sets[FRAMES_IN_FLIGHT..]`); null otherwise.
    level_zero_views: [vk::ImageView; 3],
    fin_slices: Option<u32>,
    lit_pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    graphics_sets: Vec<vk::DescriptorSet>,
    lit_sets: Vec<vk::DescriptorSet>,
    dims: [u32; 3],
    /// Applied after the host's projection ([`TargetDesc::clip`]).
    clip: glam::Mat4,
    tile_size: [f32; 2],
    shell_spacing: f32,
    bands: usize,
    /// The modes built ([`ShellRendererDesc::modes`]).
    modes: [bool; 3],
    /// The levels of detail built.
    lod_levels: u32,
    tint: Option<resources::VoxelArray>,
    tangents: Option<resources::VoxelArray>,
    /// The cluster table of a compressed transfer, and per frame slot the buffer its
    /// projections go to (a 16-byte placeholder without compression: every binding is
    /// written, `Quirks`).
    clusters: Option<crate::compress::ClusterTable>,
    cluster_buffers: Vec<Buffer>,
    /// Per shell its first transfer layer and layer count (`transfer_layout.glsl`; a 16-byte
    /// placeholder without per-shell bands: every binding is written).
    shell_table: Option<Buffer>,
    /// With per-shell bands (not all at the renderer's bands): each shell's `(first layer,
    /// layers)`, else empty.
    shell_rows: Vec<[u32; 2]>,
}

/// A draw of [`ShellRenderer::record_shells`]: pipeline, `is_skin`, vertices, instances, first
/// instance, and the run's first shell and first transfer layer (per-shell bands).
type Draw = (vk::Pipeline, u32, u32, u32, u32, u32, u32);

/// Refuses a compressed transfer the renderer cannot draw: of other bands, or with a highlight.
fn check_compressed(desc: &ShellRendererDesc<'_>, c: &crate::compress::Compressed) -> Result<()> {
    let field = "ShellRendererDesc::compressed";
    if c.bands != desc.bands {
        return Err(Error::Argument {
            field,
            value: format!("{} bands", c.bands),
            allowed: format!("the renderer's {} bands", desc.bands),
        });
    }
    if desc.tangents.is_some() {
        return Err(Error::Argument {
            field,
            value: "with tangents (the highlight)".into(),
            allowed: "no highlight on a compressed transfer".into(),
        });
    }
    Ok(())
}

/// The error of a call on a renderer after [`ShellRenderer::destroy`].
fn destroyed() -> Error {
    resources::destroyed("ShellRenderer")
}

impl ShellRenderer {
    pub fn new(ctx: &Context, desc: &ShellRendererDesc<'_>) -> Result<ShellRenderer> {
        let vol = desc.volume;
        if desc.modes.is_empty() {
            return Err(Error::Argument {
                field: "ShellRendererDesc::modes",
                value: "none".into(),
                allowed: "one or more of fragment, texture, floor".into(),
            });
        }
        if desc.bands == 0 || desc.bands > shaders::MAX_BANDS {
            return Err(Error::Argument {
                field: "bands",
                value: desc.bands.to_string(),
                allowed: format!("1 ..= {}", shaders::MAX_BANDS),
            });
        }
        resources::check_lod_levels("ShellRendererDesc::lod_levels", desc.lod_levels)?;
        if let Some(n) = desc.fin_slices {
            if !(1..=super::fins::MAX_FIN_SLICES).contains(&n) {
                return Err(Error::Argument {
                    field: "ShellRendererDesc::fin_slices",
                    value: n.to_string(),
                    allowed: format!("1 ..= {}", super::fins::MAX_FIN_SLICES),
                });
            }
        }
        desc.target.check(ctx)?;
        if let Some(c) = desc.compressed {
            check_compressed(desc, c)?;
        }
        if let Some(b) = desc.shell_bands {
            b.check(vol.shells, desc.bands)?;
            if desc.compressed.is_some() {
                return Err(Error::Argument {
                    field: "ShellRendererDesc::shell_bands",
                    value: "with a compressed transfer".into(),
                    allowed: "None with `compressed`".into(),
                });
            }
        }
        if vol.shells as u64 > ctx.limits().max_image_array_layers as u64 {
            return Err(Error::DeviceLimit {
                field: "volume.shells".into(),
                what: "density array layers".into(),
                needed: vol.shells as u64,
                limit: "maxImageArrayLayers",
                max: ctx.limits().max_image_array_layers as u64,
            });
        }
        let mut r = ShellRenderer {
            density: None,
            pre: None,
            lit_global: None,
            lit_mips: None,
            plain_lit: None,
            lit_storage: vk::ImageView::null(),
            filtered: None,
            filter: desc.filter,
            mip_queries: None,
            lit: None,
            staging: None,
            frames: vec![],
            sampler: vk::Sampler::null(),
            graphics_set_layout: vk::DescriptorSetLayout::null(),
            graphics_layout: vk::PipelineLayout::null(),
            skin_pipeline: vk::Pipeline::null(),
            pipelines: Default::default(),
            slot_sets: [pipelines::FILTERED; FRAMES_IN_FLIGHT],
            level_zero_views: [vk::ImageView::null(); 3],
            fin_slices: desc.fin_slices,
            lit_pipeline: None,
            pool: vk::DescriptorPool::null(),
            graphics_sets: vec![],
            lit_sets: vec![],
            dims: [vol.width as u32, vol.height as u32, vol.shells as u32],
            clip: desc.target.clip(),
            tile_size: [
                (vol.texel_size * vol.width as f64) as f32,
                (vol.texel_size * vol.height as f64) as f32,
            ],
            shell_spacing: vol.shell_spacing as f32,
            bands: desc.bands,
            modes: Mode::ALL.map(|m| desc.modes.contains(&m)),
            lod_levels: desc.lod_levels,
            tint: None,
            tangents: None,
            clusters: desc.compressed.map(|c| c.table.clone()),
            cluster_buffers: vec![],
            shell_table: None,
            shell_rows: desc
                .shell_bands
                .filter(|b| !b.is_uniform())
                .map_or(vec![], |b| b.table()),
        };
        match r.create(ctx, desc) {
            Ok(()) => Ok(r),
            Err(e) => {
                let _ = r.destroy(ctx);
                Err(e)
            }
        }
    }

    /// Whether the transfer is in the per-shell layout.
    fn per_shell(&self) -> bool {
        !self.shell_rows.is_empty()
    }

    fn images(&self) -> Result<(&Image, &Buffer)> {
        match (&self.density, &self.staging) {
            (Some(a), Some(b)) => Ok((a, b)),
            _ => Err(destroyed()),
        }
    }

    /// Refuses a frame this renderer cannot record: after [`ShellRenderer::destroy`], with a
    /// uniform slot out of range, or in a mode it did not build.
    fn check_frame(&self, frame: &FrameDesc<'_>) -> Result<()> {
        self.images()?;
        resources::check_slot("FrameDesc::frame_slot", frame.frame_slot)?;
        let fields = ("FrameDesc::lod", "ShellRendererDesc::lod_levels");
        resources::check_lod(fields, self.lod_levels, frame.lod)?;
        let fields = ("FrameDesc::mode", "ShellRendererDesc::modes");
        resources::check_mode(fields, &self.modes, frame.mode)?;
        let built = self.tangents.as_ref().is_some_and(|t| t.on);
        resources::check_specular("FrameDesc::specular", built, frame.specular.is_some())?;
        resources::check_fins(
            ("FrameDesc::fins", "ShellRendererDesc::fin_slices"),
            self.fin_slices.is_some(),
            frame.fins,
        )?;
        if let (Some(_), Some(slices)) = (frame.fins, self.fin_slices) {
            let fins = self.patch_fins(frame.half_extent, slices);
            let segments = fins.segments();
            if segments.iter().any(|&n| n > super::fins::MAX_SEGMENTS) {
                return Err(Error::Argument {
                    field: "FrameDesc::half_extent",
                    value: format!("{} ({segments:?} fin segments)", frame.half_extent),
                    allowed: format!(
                        "at most {} fin segments a side at {slices} slices a tile",
                        super::fins::MAX_SEGMENTS
                    ),
                });
            }
        }
        Ok(())
    }

    /// The patch's fins at `half_extent`, `slices` a tile.
    fn patch_fins(&self, half_extent: f32, slices: u32) -> super::fins::PatchFins {
        super::fins::PatchFins {
            half_extent,
            tile_size: self.tile_size,
            slices,
        }
    }

    /// Whether the last [`ShellRenderer::record_prepare`] of `slot` chose the level-zero
    /// pipelines ("A texel per pixel and below", docs/filtering.md).
    pub fn level_zero(&self, slot: usize) -> bool {
        self.slot_sets.get(slot) == Some(&pipelines::LEVEL_ZERO)
    }

    /// How the arrays are filtered ([`ShellRendererDesc::filter`]).
    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Makes [`ShellRenderer::record_prepare`] write timestamps `first` and `first + 1` of
    /// `pool` around the lit array's mip rebuild (both at once where there is none); `None`:
    /// no timestamps. The pool outlives the frames recorded with it.
    pub fn set_mip_timestamps(&mut self, queries: Option<(vk::QueryPool, u32)>) {
        self.mip_queries = queries;
    }

    /// Records the skin and shell draws into the host's active dynamic rendering. It sets the
    /// viewport and scissor (`frame.viewport`, else the whole `extent`), binds its own
    /// pipelines and descriptor set, and leaves them bound: the host re-binds its own state
    /// after this call. The skin writes depth; the shells test depth without writing it and
    /// blend `src·α + dst·(1 − α)` into the colour attachment, so host geometry drawn before
    /// occludes the fur and fur drawn over host geometry blends onto it.
    ///
    /// # Safety
    /// * `cmd` is inside `vkCmdBeginRendering` with one colour attachment of the
    ///   `target.colour_format` and a depth attachment of its `depth_format`, both of its
    ///   `samples`, the depth cleared to its convention's far plane (`DepthConvention::far`);
    /// * [`ShellRenderer::record_prepare`] was recorded for this frame, with the same
    ///   `frame_slot`, earlier in the same command buffer and outside the rendering.
    pub unsafe fn record_shells(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        frame: &FrameDesc<'_>,
    ) -> Result<()> {
        self.check_frame(frame)?;
        let d = &ctx.device;
        let fins = frame
            .fins
            .zip(self.fin_slices)
            .map(|(fade, slices)| (fade, slices, self.patch_fins(frame.half_extent, slices)));
        let mut push = ShellPush {
            mvp: (self.clip * frame.proj * frame.view * frame.model).to_cols_array(),
            tile_size: self.tile_size,
            half_extent: frame.half_extent,
            shell_spacing: self.shell_spacing,
            is_skin: 1,
            lod_group: lod::group(frame.lod),
            lod_offset: lod::layer_offset(frame.lod, self.dims[2]),
            shells: self.dims[2],
            fin_fade: fins.map_or(0.0, |f| f.0),
            fin_slices: fins.map_or(1, |f| f.1),
            fin_segments: fins.map_or([1, 1], |f| f.2.segments()),
            run_shell: 0,
            run_layer: 0,
        };
        // Skin, fins, then the shells over them (docs/fins-lod-shading.md).
        let mode = Mode::index(frame.mode);
        let shells = lod::shells_at(frame.lod, self.dims[2]);
        // The set `record_prepare` chose for this slot's frame.
        let set = self.slot_sets[frame.frame_slot];
        let p = &self.pipelines[set];
        // (pipeline, is_skin, vertices, instances, first instance, run shell, run layer)
        let mut draws = vec![(self.skin_pipeline, 1, 6, 1, 0, 0, 0)];
        if let Some((_, _, layout)) = fins {
            // At most MAX_SEGMENTS a side (`check_frame`): 2 · 4097 · 4096 fins fit a u32.
            let count = layout.count() as u32;
            draws.push((p.fins[mode], 0, 4, count, 0, 0, 0));
        }
        if self.per_shell() && frame.mode == Mode::Fragment {
            draws.extend(self.runs(set, frame.lod));
        } else {
            let pipeline = if frame.lod > 0 && p.lod[mode] != vk::Pipeline::null() {
                p.lod[mode]
            } else {
                p.shells[mode]
            };
            draws.push((pipeline, 0, 6, shells, 0, 0, 0));
        }
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        unsafe {
            set_viewport(d, cmd, extent, frame.viewport);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.graphics_layout,
                0,
                &[self.graphics_sets[set * FRAMES_IN_FLIGHT + frame.frame_slot]],
                &[],
            );
            for (pipeline, is_skin, vertices, instances, first, run_shell, run_layer) in draws {
                push.is_skin = is_skin;
                push.run_shell = run_shell;
                push.run_layer = run_layer;
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                d.cmd_push_constants(
                    cmd,
                    self.graphics_layout,
                    stages,
                    0,
                    bytemuck::bytes_of(&push),
                );
                d.cmd_draw(cmd, vertices, instances, 0, first);
            }
        }
        Ok(())
    }

    /// The fragment-mode shell draws of per-shell bands at level `lod`: the drawn shells in
    /// runs whose light shells (`lod.glsl`) lie in one stretch of shells of equal layer counts
    /// `L`, where shell `s`'s first layer is the stretch's plus `(s − s0)·L`; per run its
    /// pipeline (of pipeline set `set`), instances, first instance, `s0` and that first layer.
    fn runs(&self, set: usize, lod: u32) -> Vec<Draw> {
        let rows = &self.shell_rows;
        let shells = rows.len() as u32;
        // The stretch of equal layer counts holding each shell: its first shell.
        let mut stretch = vec![0u32; rows.len()];
        for s in 1..rows.len() {
            stretch[s] = if rows[s][1] == rows[s - 1][1] {
                stretch[s - 1]
            } else {
                s as u32
            };
        }
        let light = |j: u32| {
            let (a, b) = lod::group_range(lod, j, shells);
            (a + (b - a) / 2) as usize
        };
        let mut out: Vec<Draw> = vec![];
        for j in 0..lod::shells_at(lod, shells) {
            let s0 = stretch[light(j)];
            match out.last_mut() {
                Some(run) if run.5 == s0 => run.3 += 1,
                _ => {
                    let [first_layer, layers] = rows[s0 as usize];
                    let pipeline = self.pipelines[set]
                        .runs
                        .iter()
                        .find(|(l, _)| *l == layers)
                        .map_or(vk::Pipeline::null(), |(_, p)| *p);
                    out.push((pipeline, 0, 6, 1, j, s0, first_layer));
                }
            }
        }
        out
    }

    /// Destroys everything this renderer created (once the GPU is done with it).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let d = &ctx.device;
        let mut result = Ok(());
        let buffers = self
            .staging
            .take()
            .into_iter()
            .chain(self.shell_table.take())
            .chain(self.frames.drain(..));
        for b in buffers.chain(self.cluster_buffers.drain(..)) {
            result = result.and(ctx.destroy_buffer(b));
        }
        ctx.destroy_view(std::mem::replace(
            &mut self.lit_storage,
            vk::ImageView::null(),
        ));
        for v in std::mem::replace(&mut self.level_zero_views, [vk::ImageView::null(); 3]) {
            ctx.destroy_view(v);
        }
        if let Some(f) = self.filtered.take() {
            result = result.and(f.destroy(ctx));
        }
        if let Some(p) = self.pre.take() {
            result = result.and(p.destroy(ctx));
        }
        if let Some(m) = self.lit_mips.take() {
            ctx.destroy_downsample(m);
        }
        if let Some((image, pipeline)) = self.plain_lit.take() {
            ctx.destroy_compute_pipeline(pipeline);
            result = result.and(ctx.destroy_image(image));
        }
        if let Some(g) = self.lit_global.take() {
            result = result.and(ctx.destroy_image(g));
        }
        for i in [self.density.take(), self.lit.take()].into_iter().flatten() {
            result = result.and(ctx.destroy_image(i));
        }
        for mut t in self.tint.take().into_iter().chain(self.tangents.take()) {
            result = result.and(t.destroy(ctx));
        }
        if let Some(p) = self.lit_pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        // SAFETY: created by this renderer; null handles are ignored by Vulkan.
        unsafe {
            let sets = self.pipelines.iter_mut().flat_map(|p| p.take());
            for p in std::iter::once(self.skin_pipeline).chain(sets) {
                d.destroy_pipeline(p, None);
            }
            d.destroy_pipeline_layout(self.graphics_layout, None);
            d.destroy_descriptor_set_layout(self.graphics_set_layout, None);
            d.destroy_sampler(self.sampler, None);
        }
        self.skin_pipeline = vk::Pipeline::null();
        self.graphics_layout = vk::PipelineLayout::null();
        self.graphics_set_layout = vk::DescriptorSetLayout::null();
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        self.sampler = vk::Sampler::null();
        result
    }
}

impl crate::gpu::Destroy for ShellRenderer {
    fn destroy(&mut self, ctx: &Context) -> Result<()> {
        ShellRenderer::destroy(self, ctx)
    }
}
