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
pub mod mesh;
mod resources;
pub mod shells;
mod view;

use ash::vk;
use gpu_allocator::MemoryLocation;

pub use camera::Camera;
pub use mesh::{MeshBuffers, MeshChart, MeshFrameDesc, MeshRenderer, MeshRendererDesc, MeshUpload};
pub use shells::{FrameDesc, Mode, ShellRenderer, ShellRendererDesc, FRAMES_IN_FLIGHT};
pub use view::{light_rotation, MeshView, SceneView, SurfaceView};

use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::{Buffer, BufferDesc, Image, ImageDesc};
use crate::gpu::Context;
use crate::mesh::Mesh;
use crate::scene::Storage;
use crate::transfer::{Transfer, TransferLayout};

pub const COLOUR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// A rendered frame: linear RGBA, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
}

/// What an [`Offscreen`] draws: the flat patch, or fur over a mesh it uploaded.
enum Technique {
    Patch(Box<ShellRenderer>),
    /// The renderer and the mesh it draws.
    Mesh(Box<(MeshRenderer, MeshUpload)>),
}

/// The two points at which a frame's technique records (see `Offscreen::record_frame`).
enum Phase {
    Prepare,
    Draw(vk::Extent2D),
}

fn wrong_surface(call: &'static str, wanted: &str) -> Error {
    Error::Argument {
        field: call,
        value: "an Offscreen built on the other surface".into(),
        allowed: format!("an Offscreen made with {wanted}"),
    }
}

/// What an [`Offscreen`] builds the fur on.
#[derive(Clone, Copy, Debug)]
enum Surface<'a> {
    Patch,
    Mesh(MeshSurface<'a>),
}

/// A mesh to grow fur on ([`Offscreen::new_mesh`]).
#[derive(Clone, Copy, Debug)]
pub struct MeshSurface<'a> {
    pub mesh: &'a Mesh,
    /// Tiles per unit of UV, along u and v.
    pub uv_repeat: [f32; 2],
}

/// The standalone renderer: transfer array, shell renderer and its own render target.
pub struct Offscreen {
    transfer: Option<Image>,
    transfer_staging: Option<Buffer>,
    technique: Option<Technique>,
    colour: Option<Image>,
    depth: Option<Image>,
    readback: Option<Buffer>,
    queries: vk::QueryPool,
    width: u32,
    height: u32,
    frame_index: usize,
    /// GPU milliseconds of the last frame's work before its rendering (uniforms, the mesh's
    /// rotation pass and lit atlas, the patch's relighting).
    prepare_ms: f64,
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
        Offscreen::build(
            ctx,
            vol,
            transfer,
            storage,
            [width, height],
            modes,
            Surface::Patch,
        )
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
        let s = Surface::Mesh(surface);
        Offscreen::build(ctx, vol, transfer, storage, size, modes, s)
    }

    fn build(
        ctx: &Context,
        vol: &DensityVolume,
        transfer: &Transfer,
        storage: Storage,
        [width, height]: [u32; 2],
        modes: &[Mode],
        surface: Surface<'_>,
    ) -> Result<Offscreen> {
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
            transfer_staging: None,
            technique: None,
            colour: None,
            depth: None,
            readback: None,
            queries: vk::QueryPool::null(),
            width,
            height,
            frame_index: 0,
            prepare_ms: 0.0,
        };
        match o.create(ctx, vol, transfer, storage, modes, surface) {
            Ok(()) => Ok(o),
            Err(e) => {
                let _ = o.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(
        &mut self,
        ctx: &Context,
        vol: &DensityVolume,
        t: &Transfer,
        storage: Storage,
        modes: &[Mode],
        surface: Surface<'_>,
    ) -> Result<()> {
        let layout = TransferLayout::of(t, storage);
        let layers = layout.layers() as u32;
        if layers > ctx.limits().max_image_array_layers {
            return Err(Error::DeviceLimit {
                field: "volume.shells × ceil(bake.bands² / 4)".into(),
                what: "texture-array layers".into(),
                needed: layers as u64,
                limit: "maxImageArrayLayers",
                max: ctx.limits().max_image_array_layers as u64,
            });
        }
        let bytes = layout.pack(t);
        self.transfer_staging = Some(ctx.create_upload(
            "furprt transfer staging",
            vk::BufferUsageFlags::TRANSFER_SRC,
            &bytes,
        )?);
        let transfer = ctx.create_image(&ImageDesc {
            name: "furprt transfer array",
            width: t.width as u32,
            height: t.height as u32,
            layers,
            format: layout.format(),
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            aspect: vk::ImageAspectFlags::COLOR,
        })?;
        let view = transfer.view;
        self.transfer = Some(transfer);
        self.colour = Some(ctx.create_image(&ImageDesc {
            name: "furprt colour target",
            width: self.width,
            height: self.height,
            layers: 1,
            format: COLOUR_FORMAT,
            usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
        })?);
        self.depth = Some(ctx.create_image(&ImageDesc {
            name: "furprt depth target",
            width: self.width,
            height: self.height,
            layers: 1,
            format: DEPTH_FORMAT,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            aspect: vk::ImageAspectFlags::DEPTH,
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
                    .query_count(3),
                None,
            )
        }
        .map_err(Error::vk("vkCreateQueryPool"))?;
        ctx.name(self.queries, "furprt frame timestamps");
        self.technique = Some(match surface {
            Surface::Patch => Technique::Patch(Box::new(ShellRenderer::new(
                ctx,
                &ShellRendererDesc {
                    volume: vol,
                    transfer_view: view,
                    bands: t.bands,
                    colour_format: COLOUR_FORMAT,
                    depth_format: DEPTH_FORMAT,
                    modes,
                },
            )?)),
            Surface::Mesh(MeshSurface { mesh, uv_repeat }) => {
                let mut upload = MeshUpload::new(ctx, mesh)?;
                let r = MeshRenderer::new(
                    ctx,
                    &MeshRendererDesc {
                        volume: vol,
                        transfer_view: view,
                        bands: t.bands,
                        colour_format: COLOUR_FORMAT,
                        depth_format: DEPTH_FORMAT,
                        modes,
                        layout: MeshUpload::LAYOUT,
                        max_vertices: upload.vertex_count(),
                        uv_repeat,
                        chart: Some(MeshChart {
                            uvs: &mesh.uvs,
                            indices: &mesh.indices,
                        }),
                    },
                );
                match r {
                    Ok(r) => Technique::Mesh(Box::new((r, upload))),
                    Err(e) => {
                        let _ = upload.destroy(ctx);
                        return Err(e);
                    }
                }
            }
        });
        let (Some(transfer), Some(staging), Some(technique)) =
            (&self.transfer, &self.transfer_staging, &self.technique)
        else {
            return Ok(());
        };
        ctx.submit_and_wait("furprt render upload", |cmd| {
            let d = &ctx.device;
            // SAFETY: a fresh command buffer; every object is alive until the wait ends.
            unsafe {
                crate::gpu::memory::record_buffer_to_image(d, cmd, staging, transfer);
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[barrier::image(
                        transfer.raw,
                        Access::TransferWrite,
                        Access::ShaderSampled,
                    )],
                );
                match technique {
                    Technique::Patch(s) => s.record_upload(ctx, cmd),
                    Technique::Mesh(m) => m.0.record_upload(ctx, cmd),
                }
            }
        })
    }

    /// The mesh renderer and its mesh; for a call (`call`) only a mesh renderer answers.
    fn mesh(&self, call: &'static str) -> Result<&(MeshRenderer, MeshUpload)> {
        match &self.technique {
            Some(Technique::Mesh(m)) => Ok(m),
            _ => Err(wrong_surface(call, "Offscreen::new_mesh")),
        }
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

    /// The lit atlas's size in texels (`[0, 0]` on the patch or without texture mode).
    pub fn atlas_size(&self) -> [u32; 2] {
        match &self.technique {
            Some(Technique::Mesh(m)) => m.0.atlas_size(),
            _ => [0, 0],
        }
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
        let frame = FrameDesc {
            frame_slot: self.frame_index % FRAMES_IN_FLIGHT,
            ..frame.clone()
        };
        self.record_frame(ctx, read, |t, cmd, phase| {
            let Technique::Patch(s) = t else {
                return Err(wrong_surface("Offscreen::render", "Offscreen::new"));
            };
            // SAFETY: `record_frame` calls the prepare phase outside and the draw phase inside
            // its rendering, in one fresh command buffer.
            unsafe {
                match phase {
                    Phase::Prepare => s.record_prepare(ctx, cmd, &frame),
                    Phase::Draw(extent) => s.record_shells(ctx, cmd, extent, &frame),
                }
            }
        })
    }

    /// Renders one frame of fur on the mesh; as [`Offscreen::render`]. `frame.mesh` is
    /// normally [`Offscreen::mesh_buffers`].
    pub fn render_mesh(
        &mut self,
        ctx: &Context,
        frame: &MeshFrameDesc<'_>,
        read: bool,
    ) -> Result<(f64, Option<Frame>)> {
        let frame = MeshFrameDesc {
            frame_slot: self.frame_index % FRAMES_IN_FLIGHT,
            ..frame.clone()
        };
        self.record_frame(ctx, read, |t, cmd, phase| {
            let Technique::Mesh(m) = t else {
                return Err(wrong_surface(
                    "Offscreen::render_mesh",
                    "Offscreen::new_mesh",
                ));
            };
            // SAFETY: as in `render`.
            unsafe {
                match phase {
                    Phase::Prepare => m.0.record_prepare(ctx, cmd, &frame),
                    Phase::Draw(extent) => m.0.record_draw(ctx, cmd, extent, &frame),
                }
            }
        })
    }

    /// Records and submits one frame: `record` is called with [`Phase::Prepare`] before the
    /// rendering and with [`Phase::Draw`] inside it; returns the GPU time and the pixels.
    fn record_frame(
        &mut self,
        ctx: &Context,
        read: bool,
        mut record: impl FnMut(&mut Technique, vk::CommandBuffer, Phase) -> Result<()>,
    ) -> Result<(f64, Option<Frame>)> {
        let (w, h) = (self.width, self.height);
        self.frame_index += 1;
        let queries = self.queries;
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
                d.cmd_reset_query_pool(cmd, queries, 0, 3);
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::NONE, queries, 0);
                record(technique, cmd, Phase::Prepare)?;
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, 1);
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[
                        barrier::image(colour.raw, Access::Nothing, Access::ColourAttachment),
                        barrier::image_aspect(
                            depth.raw,
                            Access::Nothing,
                            Access::DepthAttachment,
                            vk::ImageAspectFlags::DEPTH,
                        ),
                    ],
                );
                let colour_att = [vk::RenderingAttachmentInfo::default()
                    .image_view(colour.view)
                    .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .load_op(vk::AttachmentLoadOp::CLEAR)
                    .store_op(vk::AttachmentStoreOp::STORE)
                    .clear_value(vk::ClearValue {
                        color: vk::ClearColorValue {
                            float32: [0.0, 0.0, 0.0, 1.0],
                        },
                    })];
                let depth_att = vk::RenderingAttachmentInfo::default()
                    .image_view(depth.view)
                    .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                    .load_op(vk::AttachmentLoadOp::CLEAR)
                    .store_op(vk::AttachmentStoreOp::DONT_CARE)
                    .clear_value(vk::ClearValue {
                        depth_stencil: vk::ClearDepthStencilValue {
                            depth: 1.0,
                            stencil: 0,
                        },
                    });
                let info = vk::RenderingInfo::default()
                    .render_area(vk::Rect2D {
                        offset: vk::Offset2D::default(),
                        extent,
                    })
                    .layer_count(1)
                    .color_attachments(&colour_att)
                    .depth_attachment(&depth_att);
                d.cmd_begin_rendering(cmd, &info);
                let drawn = record(technique, cmd, Phase::Draw(extent));
                d.cmd_end_rendering(cmd);
                drawn?;
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, queries, 2);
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
        let mut stamps = [0u64; 3];
        // SAFETY: the three queries were written by the submission that just completed.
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
        let ms = stamps[2].wrapping_sub(stamps[0]) as f64 * period;
        self.prepare_ms = stamps[1].wrapping_sub(stamps[0]) as f64 * period;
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
        match self.technique.take() {
            Some(Technique::Patch(mut s)) => result = result.and(s.destroy(ctx)),
            Some(Technique::Mesh(mut m)) => {
                result = result.and(m.0.destroy(ctx)).and(m.1.destroy(ctx));
            }
            None => {}
        }
        for i in [self.transfer.take(), self.colour.take(), self.depth.take()]
            .into_iter()
            .flatten()
        {
            result = result.and(ctx.destroy_image(i));
        }
        for b in [self.transfer_staging.take(), self.readback.take()]
            .into_iter()
            .flatten()
        {
            result = result.and(ctx.destroy_buffer(b));
        }
        // SAFETY: created by this renderer (or null).
        unsafe { ctx.device.destroy_query_pool(self.queries, None) };
        self.queries = vk::QueryPool::null();
        result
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
