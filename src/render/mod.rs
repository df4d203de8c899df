//! Step 4 of the paper: real-time reconstruction.
//!
//! * [`shells`]: the shell renderer that records into command buffers it is given (the part an
//!   engine embeds), on the flat patch.
//! * [`mesh`]: the same fur over a triangle mesh, lit in each surface point's frame.
//! * [`camera`]: view and projection.
//! * [`Offscreen`]: the standalone, headless wrapper used by `furprt render`, `animate` and
//!   `bench`: it uploads a baked transfer, owns a colour (`RGBA16F`, linear) and depth
//!   (`D32`) target, renders frames, times them with GPU timestamps and reads pixels back.
//! * [`tonemap`]: exposure and tone map for PNG output.
//! * [`SceneView`], [`MeshView`]: what a scene file says about the camera, colours and
//!   surface, as frame descriptions.

mod abi;
pub mod camera;
mod filtered_transfer;
pub mod fins;
pub mod lod;
pub mod mesh;
pub mod motion;
mod resources;
pub mod shells;
pub mod specular;
mod surface;
mod view;

use ash::vk;
use gpu_allocator::MemoryLocation;

pub use crate::gpu::graphics::{DepthConvention, DepthRange, TargetDesc};
pub use camera::{Camera, Orbit};
pub use mesh::{
    lit_atlas_size, MeshBuffers, MeshChart, MeshFrameDesc, MeshRenderer, MeshRendererDesc,
    MeshUpload, SurfaceMaps,
};
pub use shells::{Filter, FrameDesc, Mode, ShellRenderer, ShellRendererDesc, FRAMES_IN_FLIGHT};
pub use specular::Specular;
pub use surface::{
    MeshSurface, Surface, SurfaceFrame, SurfaceRenderer, SurfaceRendererDesc, SurfaceTransfer,
    TransferArray,
};
pub use view::{
    light_rotation, light_turn, MeshMaps, MeshView, SceneView, SkinnedView, SurfaceView,
};

use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::{Buffer, BufferDesc, Image, ImageDesc};
use crate::gpu::Context;
use crate::scene::Storage;
use crate::transfer::Transfer;

pub const COLOUR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// An [`Offscreen`] frame's timestamps: its start, after the skinning, after the preparation,
/// its end; the renderer's mip rebuild (4, 5) and the fur tips' step (6, 7).
const QUERIES: u32 = 8;

/// A rendered frame: linear RGBA, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
}

fn wrong_surface(call: &'static str, wanted: &str) -> Error {
    Error::Argument {
        field: call,
        value: "an Offscreen built on the other surface".into(),
        allowed: format!("an Offscreen made with {wanted}"),
    }
}

/// What an [`Offscreen`] builds beyond its surface and modes.
#[derive(Clone, Copy, Debug, Default)]
pub struct OffscreenOptions<'a> {
    /// Levels of detail frames may use ([`ShellRendererDesc::lod_levels`]).
    pub lod_levels: u32,
    /// Per-hair colour variation ([`ShellRendererDesc::tint`]).
    pub tint: Option<&'a crate::fur::TintVolume>,
    /// Hair tangents for the strand highlight ([`ShellRendererDesc::tangents`]).
    pub tangents: Option<&'a crate::fur::TangentVolume>,
    /// Draw this compressed form of the transfer instead ([`ShellRendererDesc::compressed`];
    /// the transfer given then only sizes the renderer). A mesh draws its reconstruction
    /// (`Compressed::reconstruct`, uploaded as a plain transfer).
    pub compressed: Option<&'a crate::compress::Compressed>,
    /// The depth convention of the target (reverse-Z: the frames' projections are followed
    /// by [`reverse_z`], as a reverse-Z host's would be built).
    pub depth: DepthConvention,
    /// The depth range of the frames' projections ([`TargetDesc::depth_range`]).
    pub depth_range: DepthRange,
    /// Samples per pixel of the target (empty: 1), resolved into the image read back.
    pub samples: vk::SampleCountFlags,
    /// Shells and fins write coverage from alpha instead of blending (with 2 or more samples).
    pub alpha_to_coverage: bool,
    /// The patch's fins per tile and axis ([`ShellRendererDesc::fin_slices`]; a mesh's are
    /// [`MeshSurface::fins`]).
    pub fin_slices: Option<u32>,
    /// Per-shell band counts ([`ShellRendererDesc::shell_bands`]); a mesh draws the truncated
    /// transfer (`ShellBands::truncate`) in the plain layout.
    pub shell_bands: Option<&'a crate::transfer::ShellBands>,
    /// How the arrays are filtered ([`ShellRendererDesc::filter`], on the patch and on
    /// meshes; docs/filtering.md).
    pub filter: Filter,
    /// [`ShellRendererDesc::filter_every_frame`] (on a mesh: no `MeshFootprint`).
    pub filter_every_frame: bool,
    /// The order a mesh's shells and fins are drawn in ([`mesh::MeshOrder`]; the patch's is
    /// always the shell order).
    pub order: crate::scene::Order,
    /// The exact order's list nodes per pixel on average (0: [`mesh::DEFAULT_EXACT_FRAGMENTS`]).
    pub exact_fragments: u32,
    /// The sorted order's depth slabs per frame (0: [`mesh::DEFAULT_SLICES`]).
    pub order_slices: u32,
}

/// The clip-space change from forward depth to reverse-Z: `z' = w − z`, so NDC depth
/// `d' = 1 − d` (near 1, far 0). Applied after a forward projection it gives the reverse-Z one.
pub fn reverse_z() -> glam::Mat4 {
    glam::Mat4::from_cols(
        glam::Vec4::X,
        glam::Vec4::Y,
        glam::Vec4::new(0.0, 0.0, -1.0, 0.0),
        glam::Vec4::new(0.0, 0.0, 1.0, 1.0),
    )
}

impl<'a> OffscreenOptions<'a> {
    /// `lod_levels` and what `extras` hold.
    pub fn new(lod_levels: u32, extras: &'a crate::fur::VoxelExtras) -> OffscreenOptions<'a> {
        OffscreenOptions {
            lod_levels,
            tint: extras.tint.as_ref(),
            tangents: extras.tangents.as_ref(),
            ..Default::default()
        }
    }

    /// The target these options state, with furprt's formats.
    pub fn target(&self) -> TargetDesc {
        TargetDesc {
            depth: self.depth,
            depth_range: self.depth_range,
            samples: if self.samples.is_empty() {
                vk::SampleCountFlags::TYPE_1
            } else {
                self.samples
            },
            alpha_to_coverage: self.alpha_to_coverage,
            ..TargetDesc::new(COLOUR_FORMAT, DEPTH_FORMAT)
        }
    }
}

/// The standalone renderer: transfer array, shell renderer and its own render target.
pub struct Offscreen {
    transfer: Option<TransferArray>,
    technique: Option<SurfaceRenderer>,
    /// The single-sampled image read back, and with MSAA the multisampled one resolved into it.
    colour: Option<Image>,
    msaa: Option<Image>,
    depth: Option<Image>,
    target: TargetDesc,
    readback: Option<Buffer>,
    queries: vk::QueryPool,
    width: u32,
    height: u32,
    frame_index: usize,
    /// GPU milliseconds of the last frame's work before its rendering (uniforms, the mesh's
    /// rotation pass and lit atlas, the patch's relighting).
    prepare_ms: f64,
    skin_ms: f64,
    mip_ms: f64,
    /// The fur tips' step in the last frame (`render.dynamics_ms`).
    dynamics_ms: f64,
    /// Whether the mesh renderer writes the dynamics timestamps (6, 7).
    dynamics_stamps: bool,
    /// The renderer writes timestamps 4 and 5 (around the lit array's mip rebuild).
    renderer_stamps: bool,
}

impl Offscreen {
    /// Uploads `transfer` (stored as `storage`) and `vol`, and creates a `width × height` target
    /// and a patch renderer for `modes` (nothing is built for the others).
    pub fn new(
        ctx: &Context,
        vol: &DensityVolume,
        transfer: &Transfer,
        storage: Storage,
        width: u32,
        height: u32,
        modes: &[Mode],
    ) -> Result<Offscreen> {
        let (size, o) = ([width, height], OffscreenOptions::default());
        Offscreen::new_surface(ctx, vol, transfer, storage, size, modes, Surface::Patch, o)
    }

    /// As [`Offscreen::new`], `[width, height]` = `size`, drawing fur over `surface.mesh`
    /// (uploaded here, [`MeshUpload`]).
    pub fn new_mesh(
        ctx: &Context,
        vol: &DensityVolume,
        transfer: &Transfer,
        storage: Storage,
        size: [u32; 2],
        modes: &[Mode],
        surface: MeshSurface<'_>,
    ) -> Result<Offscreen> {
        let (s, o) = (Surface::Mesh(surface), OffscreenOptions::default());
        Offscreen::new_surface(ctx, vol, transfer, storage, size, modes, s, o)
    }

    /// As [`Offscreen::new`] on either `surface`, with `options` (levels of detail, tint).
    #[allow(clippy::too_many_arguments)]
    pub fn new_surface(
        ctx: &Context,
        vol: &DensityVolume,
        transfer: &Transfer,
        storage: Storage,
        size: [u32; 2],
        modes: &[Mode],
        surface: Surface<'_>,
        options: OffscreenOptions<'_>,
    ) -> Result<Offscreen> {
        let [width, height] = size;
        let lim = ctx.limits();
        let max = lim.max_image_dimension2_d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::DeviceLimit {
                field: "--width / --height".into(),
                what: format!("a {width}×{height} render target"),
                needed: width.max(height) as u64,
                limit: "maxImageDimension2D",
                max: max as u64,
            });
        }
        let mut o = Offscreen {
            transfer: None,
            technique: None,
            colour: None,
            msaa: None,
            depth: None,
            target: options.target(),
            readback: None,
            queries: vk::QueryPool::null(),
            width,
            height,
            frame_index: 0,
            prepare_ms: 0.0,
            skin_ms: 0.0,
            mip_ms: 0.0,
            dynamics_ms: 0.0,
            dynamics_stamps: false,
            renderer_stamps: false,
        };
        match o.create(ctx, vol, transfer, storage, modes, surface, options) {
            Ok(()) => Ok(o),
            Err(e) => {
                let _ = o.destroy(ctx);
                Err(e)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn create(
        &mut self,
        ctx: &Context,
        vol: &DensityVolume,
        t: &Transfer,
        storage: Storage,
        modes: &[Mode],
        surface: Surface<'_>,
        options: OffscreenOptions<'_>,
    ) -> Result<()> {
        // Before anything is allocated.
        self.target.check(ctx)?;
        let samples = self.target.samples;
        let drawn = TransferArray::for_surface(
            ctx,
            (t, storage),
            surface,
            options.compressed,
            options.shell_bands,
        )?;
        let view = drawn.array.view();
        let transfer_format = drawn.array.format();
        self.transfer = Some(drawn.array);
        self.colour = Some(ctx.create_image(&ImageDesc {
            name: "furprt colour target",
            width: self.width,
            height: self.height,
            layers: 1,
            levels: 1,
            format: COLOUR_FORMAT,
            usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        })?);
        if samples != vk::SampleCountFlags::TYPE_1 {
            self.msaa = Some(ctx.create_image(&ImageDesc {
                name: "furprt colour target (multisampled)",
                width: self.width,
                height: self.height,
                layers: 1,
                levels: 1,
                format: COLOUR_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT,
                aspect: vk::ImageAspectFlags::COLOR,
                samples,
            })?);
        }
        self.depth = Some(ctx.create_image(&ImageDesc {
            name: "furprt depth target",
            width: self.width,
            height: self.height,
            layers: 1,
            levels: 1,
            format: DEPTH_FORMAT,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            aspect: vk::ImageAspectFlags::DEPTH,
            samples,
        })?);
        self.readback = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt colour readback",
            size: self.width as u64 * self.height as u64 * 8,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?);
        // SAFETY: a valid create info; destroyed in `destroy`.
        self.queries = unsafe {
            ctx.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(QUERIES),
                None,
            )
        }
        .map_err(Error::vk("vkCreateQueryPool"))?;
        ctx.name(self.queries, "furprt frame timestamps");
        self.technique = Some(SurfaceRenderer::new(
            ctx,
            &SurfaceRendererDesc {
                base: ShellRendererDesc {
                    volume: vol,
                    transfer_view: view,
                    bands: drawn.bands,
                    target: self.target,
                    modes,
                    lod_levels: options.lod_levels,
                    tint: options.tint,
                    tangents: options.tangents,
                    compressed: drawn.compressed,
                    shell_bands: drawn.shell_bands,
                    fin_slices: options.fin_slices,
                    filter: options.filter,
                    filter_every_frame: options.filter_every_frame,
                    transfer_format,
                },
                surface,
                order: options.order,
                slices: match options.order_slices {
                    0 => mesh::DEFAULT_SLICES,
                    n => n,
                },
                exact: mesh::ExactDesc {
                    max_pixels: self.width * self.height,
                    fragments_per_pixel: match options.exact_fragments {
                        0 => mesh::DEFAULT_EXACT_FRAGMENTS,
                        n => n,
                    },
                },
            },
        )?);
        let queries = self.queries;
        if let Some(t) = &mut self.technique {
            self.renderer_stamps = t.set_mip_timestamps(Some((queries, 4)));
            self.dynamics_stamps = t.set_dynamics_timestamps(Some((queries, 6)));
        }
        let (Some(transfer), Some(technique)) = (&self.transfer, &self.technique) else {
            return Ok(());
        };
        ctx.submit_and_wait("furprt render upload", |cmd| {
            // SAFETY: a fresh command buffer; every object is alive until the wait ends.
            unsafe {
                transfer.record_upload(ctx, cmd)?;
                technique.record_upload(ctx, cmd)
            }
        })
    }

    /// The mesh renderer and its mesh; for a call (`call`) only a mesh renderer answers.
    fn mesh(&self, call: &'static str) -> Result<(&MeshRenderer, &MeshUpload)> {
        self.technique
            .as_ref()
            .and_then(SurfaceRenderer::mesh)
            .ok_or_else(|| wrong_surface(call, "Offscreen::new_mesh"))
    }

    /// The renderer, for a [`SurfaceView::frame`] (`None` after [`Offscreen::destroy`]).
    pub fn surface(&self) -> Option<&SurfaceRenderer> {
        self.technique.as_ref()
    }

    /// The uploaded mesh's position, normal and tangent streams, for a [`mesh::GpuSkin`]; an
    /// error on the patch.
    pub fn mesh_skin_targets(&self) -> Result<mesh::SkinTargets> {
        self.mesh("Offscreen::mesh_skin_targets")?.1.skin_targets()
    }

    /// The uploaded mesh's buffers, for a [`MeshFrameDesc`]; an error on the patch.
    pub fn mesh_buffers(&self) -> Result<MeshBuffers> {
        self.mesh("Offscreen::mesh_buffers")?.1.buffers()
    }

    /// GPU milliseconds of the last frame's work before its rendering: on a mesh, the rotation
    /// pass (fragment mode) or the rotation pass and the lit atlas (texture mode).
    pub fn last_prepare_ms(&self) -> f64 {
        self.prepare_ms
    }

    /// GPU milliseconds of the last frame's mip rebuild of the lit array (texture mode with
    /// mips, inside [`Offscreen::last_prepare_ms`]; about 0 otherwise).
    pub fn last_mip_ms(&self) -> f64 {
        self.mip_ms
    }

    /// GPU milliseconds of the last frame's fur tips' step (0 without fur dynamics).
    pub fn last_dynamics_ms(&self) -> f64 {
        self.dynamics_ms
    }

    /// GPU milliseconds of the last [`Offscreen::render_posed`]'s skinning pass (about 0
    /// after a frame without one).
    pub fn last_skin_ms(&self) -> f64 {
        self.skin_ms
    }

    /// The lit atlas's size in texels (`[0, 0]` on the patch or without texture mode).
    pub fn atlas_size(&self) -> [u32; 2] {
        self.mesh("Offscreen::atlas_size")
            .map_or([0, 0], |m| m.0.atlas_size())
    }

    /// The mesh renderer's rotated light after the last frame (see
    /// [`MeshRenderer::read_rotated_light`]); an error on the patch.
    pub fn rotated_light(&self, ctx: &Context) -> Result<Vec<f32>> {
        let (renderer, upload) = self.mesh("Offscreen::rotated_light")?;
        renderer.read_rotated_light(ctx, upload.vertex_count())
    }

    /// Renders one frame on the patch; returns the GPU time in milliseconds (timestamps around
    /// the frame's commands) and, with `read`, the pixels.
    pub fn render(
        &mut self,
        ctx: &Context,
        frame: &FrameDesc<'_>,
        read: bool,
    ) -> Result<(f64, Option<Frame>)> {
        self.render_surface(ctx, &SurfaceFrame::Patch(frame.clone()), read)
    }

    /// Renders one frame of fur on the mesh; as [`Offscreen::render`]. `frame.mesh` is
    /// normally [`Offscreen::mesh_buffers`].
    pub fn render_mesh(
        &mut self,
        ctx: &Context,
        frame: &MeshFrameDesc<'_>,
        read: bool,
    ) -> Result<(f64, Option<Frame>)> {
        self.render_surface(ctx, &SurfaceFrame::Mesh(frame.clone()), read)
    }

    /// Renders one frame of either surface (the frame's uniform slot is the Offscreen's own);
    /// as [`Offscreen::render`].
    pub fn render_surface(
        &mut self,
        ctx: &Context,
        frame: &SurfaceFrame<'_>,
        read: bool,
    ) -> Result<(f64, Option<Frame>)> {
        self.render_inner(ctx, frame, read, None)
    }

    /// [`Offscreen::render_mesh`] after `skin` poses the uploaded mesh with `joints` in the
    /// same submission (its recording contract: before the rotation pass); the frame's time
    /// includes the pass, [`Offscreen::last_skin_ms`] gives the pass's own.
    pub fn render_posed(
        &mut self,
        ctx: &Context,
        frame: &MeshFrameDesc<'_>,
        read: bool,
        skin: &mut mesh::GpuSkin,
        joints: &[glam::Mat4],
    ) -> Result<(f64, Option<Frame>)> {
        let frame = SurfaceFrame::Mesh(frame.clone());
        self.render_inner(ctx, &frame, read, Some((skin, joints)))
    }

    fn render_inner(
        &mut self,
        ctx: &Context,
        frame: &SurfaceFrame<'_>,
        read: bool,
        mut skin: Option<(&mut mesh::GpuSkin, &[glam::Mat4])>,
    ) -> Result<(f64, Option<Frame>)> {
        let targets = match skin {
            Some(_) => Some(self.mesh_skin_targets()?),
            None => None,
        };
        let (w, h) = (self.width, self.height);
        let mut frame = frame.with_slot(self.frame_index % FRAMES_IN_FLIGHT);
        if self.target.depth == DepthConvention::Reverse {
            // In Vulkan's depth range, after the renderer's own change from the host's.
            let to_vulkan = self.target.clip();
            frame = frame.with_clip(to_vulkan.inverse() * reverse_z() * to_vulkan);
        }
        let (msaa, convention) = (self.msaa.as_ref(), self.target.depth);
        self.frame_index += 1;
        let queries = self.queries;
        let renderer_stamps = self.renderer_stamps;
        let dynamics_stamps = self.dynamics_stamps;
        let (Some(colour), Some(depth), Some(readback), Some(technique)) = (
            &self.colour,
            &self.depth,
            &self.readback,
            &mut self.technique,
        ) else {
            return Err(Error::Argument {
                field: "Offscreen",
                value: "destroyed".into(),
                allowed: "a renderer whose resources are alive".into(),
            });
        };
        let extent = vk::Extent2D {
            width: w,
            height: h,
        };
        ctx.submit_and_wait("furprt frame", |cmd| {
            let d = &ctx.device;
            // SAFETY: a fresh command buffer; every object is alive until the wait ends.
            unsafe {
                d.cmd_reset_query_pool(cmd, queries, 0, QUERIES);
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::NONE, queries, 0);
                if let (Some((pass, joints)), Some(targets)) = (&mut skin, &targets) {
                    pass.record(ctx, cmd, joints, targets, frame.slot())?;
                }
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, 1);
                technique.record_prepare(ctx, cmd, &frame, extent)?;
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, 2);
                let own = [(!renderer_stamps, [4, 5]), (!dynamics_stamps, [6, 7])];
                for q in own.into_iter().filter(|o| o.0).flat_map(|o| o.1) {
                    d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, q);
                }
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[
                        barrier::image(colour.raw, Access::Nothing, Access::ColourAttachment),
                        barrier::image(
                            msaa.map_or(colour.raw, |m| m.raw),
                            Access::Nothing,
                            Access::ColourAttachment,
                        ),
                        barrier::image_aspect(
                            depth.raw,
                            Access::Nothing,
                            Access::DepthAttachment,
                            vk::ImageAspectFlags::DEPTH,
                        ),
                    ],
                );
                // With MSAA the multisampled image is drawn and resolved into `colour`.
                crate::gpu::graphics::begin_rendering(
                    d,
                    cmd,
                    extent,
                    msaa.map_or(colour.view, |m| m.view),
                    Some([0.0, 0.0, 0.0, 1.0]),
                    Some((depth.view, convention)),
                    msaa.map(|_| colour.view),
                );
                let drawn = technique.record_draw(ctx, cmd, extent, &frame);
                d.cmd_end_rendering(cmd);
                drawn?;
                if let Some((m, _)) = technique
                    .mesh()
                    .filter(|(m, _)| m.order() == crate::scene::Order::Exact)
                {
                    // The exact order's resolve over the finished frame (single-sampled).
                    m.record_exact_barrier(ctx, cmd);
                    barrier::record(
                        d,
                        cmd,
                        &[],
                        &[barrier::image(
                            colour.raw,
                            Access::ColourAttachment,
                            Access::ColourAttachment,
                        )],
                    );
                    crate::gpu::graphics::begin_rendering_over(d, cmd, extent, colour.view);
                    m.record_resolve(ctx, cmd, extent, frame.viewport());
                    d.cmd_end_rendering(cmd);
                    m.record_exact_readback(ctx, cmd);
                }
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, 3);
                if read {
                    barrier::record(
                        d,
                        cmd,
                        &[],
                        &[barrier::image(
                            colour.raw,
                            Access::ColourAttachment,
                            Access::TransferRead,
                        )],
                    );
                    crate::gpu::memory::record_image_to_host(
                        d,
                        cmd,
                        colour,
                        colour.whole_copy(),
                        readback,
                    );
                }
            }
            Ok(())
        })?;
        if let Some((counts, per_pixel)) = technique_counts(self.technique.as_ref())? {
            counts.check(per_pixel)?;
        }
        let mut stamps = [0u64; QUERIES as usize];
        // SAFETY: every query was written by the submission that just completed.
        unsafe {
            ctx.device.get_query_pool_results(
                queries,
                0,
                &mut stamps,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(Error::vk("vkGetQueryPoolResults"))?;
        let period = ctx.limits().timestamp_period as f64 * 1e-6;
        let ms = stamps[3].wrapping_sub(stamps[0]) as f64 * period;
        self.skin_ms = stamps[1].wrapping_sub(stamps[0]) as f64 * period;
        self.prepare_ms = stamps[2].wrapping_sub(stamps[1]) as f64 * period;
        self.mip_ms = stamps[5].wrapping_sub(stamps[4]) as f64 * period;
        self.dynamics_ms = stamps[7].wrapping_sub(stamps[6]) as f64 * period;
        let pixels = if read {
            let raw = readback.read()?;
            let rgba = raw
                .chunks_exact(2)
                .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                .collect();
            Some(Frame {
                width: w,
                height: h,
                rgba,
            })
        } else {
            None
        };
        Ok((ms, pixels))
    }

    /// Destroys everything this renderer created.
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        if let Some(mut t) = self.technique.take() {
            result = result.and(t.destroy(ctx));
        }
        if let Some(mut t) = self.transfer.take() {
            result = result.and(t.destroy(ctx));
        }
        for i in [self.colour.take(), self.msaa.take(), self.depth.take()]
            .into_iter()
            .flatten()
        {
            result = result.and(ctx.destroy_image(i));
        }
        if let Some(b) = self.readback.take() {
            result = result.and(ctx.destroy_buffer(b));
        }
        // SAFETY: created by this renderer (or null).
        unsafe { ctx.device.destroy_query_pool(self.queries, None) };
        self.queries = vk::QueryPool::null();
        result
    }
}

/// The exact order's counters after a frame (`None`: another order or the patch).
fn technique_counts(t: Option<&SurfaceRenderer>) -> Result<Option<(mesh::ExactCounts, u32)>> {
    match t.and_then(SurfaceRenderer::mesh) {
        Some((m, _)) => m.exact_counts(),
        None => Ok(None),
    }
}

/// Exposure, then the tone map `1 − exp(−x)` per channel, then sRGB encoding, to 8 bits.
pub fn tonemap(frame: &Frame, exposure: f32) -> image::RgbImage {
    let enc = |v: f32| -> u8 {
        let x = 1.0 - (-(v.max(0.0) * exposure)).exp();
        let s = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (s.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    };
    image::RgbImage::from_fn(frame.width, frame.height, |x, y| {
        let i = ((y * frame.width + x) * 4) as usize;
        image::Rgb([
            enc(frame.rgba[i]),
            enc(frame.rgba[i + 1]),
            enc(frame.rgba[i + 2]),
        ])
    })
}
