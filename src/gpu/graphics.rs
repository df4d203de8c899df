//! Graphics pipelines for dynamic rendering (one colour and one depth attachment, viewport
//! and scissor dynamic), and the descriptor-set and pipeline layouts the graphics passes
//! share. Blending, when on, is `src·α + dst·(1 − α)` (premultiplied destination alpha).
//!
//! The attachments a pipeline draws into are the host's: [`TargetDesc`] states their formats,
//! the depth convention (forward: compare `LESS_OR_EQUAL`, cleared to 1; reverse-Z:
//! `GREATER_OR_EQUAL`, cleared to 0), the sample count and whether blended draws use alpha to
//! coverage instead of blending. [`TargetDesc::check`] tests it against the device before
//! anything is created.

use ash::vk;

use super::context::Context;
use super::pipeline::{main_stage, Specialization};
use crate::error::{Error, Result};

/// Which way depth grows away from the eye (docs/embedding.md, "Conventions").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum DepthConvention {
    /// Near 0, far 1: compare `LESS_OR_EQUAL`, depth cleared to 1.
    #[default]
    Forward,
    /// Near 1, far 0 (reverse-Z): compare `GREATER_OR_EQUAL`, depth cleared to 0.
    Reverse,
}

impl DepthConvention {
    /// The compare op of a depth test that keeps the nearer fragment (or an equal one).
    pub fn compare_op(self) -> vk::CompareOp {
        match self {
            DepthConvention::Forward => vk::CompareOp::LESS_OR_EQUAL,
            DepthConvention::Reverse => vk::CompareOp::GREATER_OR_EQUAL,
        }
    }

    /// The depth the attachment is cleared to: the far plane.
    pub fn far(self) -> f32 {
        match self {
            DepthConvention::Forward => 1.0,
            DepthConvention::Reverse => 0.0,
        }
    }
}

/// The depth range of the host's projection matrices.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum DepthRange {
    /// Vulkan's: NDC depth in [0, 1] (`glam::Mat4::perspective_rh` and the like).
    #[default]
    ZeroToOne,
    /// OpenGL's: NDC depth in [−1, 1] (`glam::Mat4::perspective_rh_gl`); furprt follows the
    /// host's projection by `z' = (z + w)/2`, so the same matrices draw into Vulkan's range.
    MinusOneToOne,
}

/// The attachments a host's rendering gives furprt's draws (module note).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetDesc {
    /// A colour format the device can blend into (`COLOR_ATTACHMENT_BLEND`).
    pub colour_format: vk::Format,
    /// A depth format (`DEPTH_STENCIL_ATTACHMENT`, with a depth aspect).
    pub depth_format: vk::Format,
    pub depth: DepthConvention,
    /// The range the host's projections put depth in.
    pub depth_range: DepthRange,
    /// Samples per pixel of both attachments (the host resolves).
    pub samples: vk::SampleCountFlags,
    /// Blended draws write coverage from alpha (alpha to coverage, with MSAA) instead of
    /// blending; opaque draws are unchanged.
    pub alpha_to_coverage: bool,
}

impl TargetDesc {
    /// One sample, forward depth, blending, and these formats.
    pub fn new(colour_format: vk::Format, depth_format: vk::Format) -> TargetDesc {
        TargetDesc {
            colour_format,
            depth_format,
            depth: DepthConvention::Forward,
            depth_range: DepthRange::ZeroToOne,
            samples: vk::SampleCountFlags::TYPE_1,
            alpha_to_coverage: false,
        }
    }

    /// The clip-space change furprt applies after the host's projection: the identity for
    /// [`DepthRange::ZeroToOne`], `z' = (z + w)/2` for [`DepthRange::MinusOneToOne`].
    pub fn clip(&self) -> glam::Mat4 {
        match self.depth_range {
            DepthRange::ZeroToOne => glam::Mat4::IDENTITY,
            DepthRange::MinusOneToOne => glam::Mat4::from_cols(
                glam::Vec4::X,
                glam::Vec4::Y,
                glam::Vec4::new(0.0, 0.0, 0.5, 0.0),
                glam::Vec4::new(0.0, 0.0, 0.5, 1.0),
            ),
        }
    }

    /// Refuses a target the device cannot draw into, naming the format and what it lacks or
    /// the sample count and the device's counts: a colour format without optimal-tiling
    /// `COLOR_ATTACHMENT_BLEND`, a depth format without `DEPTH_STENCIL_ATTACHMENT` or without
    /// a depth aspect, a sample count that is not one power of two the device supports for
    /// framebuffers and for both formats as attachments (`sampleCounts` of
    /// `vkGetPhysicalDeviceImageFormatProperties`), alpha to coverage without MSAA.
    pub fn check(&self, ctx: &Context) -> Result<()> {
        let features = |f: vk::Format| unsafe {
            // SAFETY: the context's own instance and physical device.
            ctx.instance
                .get_physical_device_format_properties(ctx.physical_device, f)
                .optimal_tiling_features
        };
        let lacks = |what: String| Error::Unsupported {
            device: ctx.device_name.clone(),
            missing: vec![what],
        };
        let colour = features(self.colour_format);
        if !colour.contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND) {
            return Err(lacks(format!(
                "TargetDesc::colour_format {:?} as a blended colour attachment (COLOR_ATTACHMENT_BLEND; it has {colour:?})",
                self.colour_format
            )));
        }
        let depth = features(self.depth_format);
        if !has_depth(self.depth_format)
            || !depth.contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
        {
            return Err(lacks(format!(
                "TargetDesc::depth_format {:?} as a depth attachment (DEPTH_STENCIL_ATTACHMENT with a depth aspect; it has {depth:?})",
                self.depth_format
            )));
        }
        let l = ctx.limits();
        // The device's framebuffer counts, and each format's own as an attachment.
        let format_counts = |f: vk::Format, usage: vk::ImageUsageFlags| {
            // SAFETY: a plain query on the context's physical device.
            unsafe {
                ctx.instance.get_physical_device_image_format_properties(
                    ctx.physical_device,
                    f,
                    vk::ImageType::TYPE_2D,
                    vk::ImageTiling::OPTIMAL,
                    usage,
                    vk::ImageCreateFlags::empty(),
                )
            }
            .map_or(vk::SampleCountFlags::TYPE_1, |p| p.sample_counts)
        };
        let supported = l.framebuffer_color_sample_counts
            & l.framebuffer_depth_sample_counts
            & format_counts(self.colour_format, vk::ImageUsageFlags::COLOR_ATTACHMENT)
            & format_counts(
                self.depth_format,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            );
        let n = self.samples.as_raw();
        if n.count_ones() != 1 || !supported.contains(self.samples) {
            let counts: Vec<String> = (0..7)
                .map(|b| 1u32 << b)
                .filter(|c| supported.contains(vk::SampleCountFlags::from_raw(*c)))
                .map(|c| c.to_string())
                .collect();
            return Err(lacks(format!(
                "TargetDesc::samples = {n}: the device draws {} samples per pixel into these two formats (framebufferColorSampleCounts & framebufferDepthSampleCounts & each format's sampleCounts)",
                counts.join(", ")
            )));
        }
        if self.alpha_to_coverage && n == 1 {
            return Err(Error::Argument {
                field: "TargetDesc::alpha_to_coverage",
                value: "with 1 sample".into(),
                allowed: "alpha to coverage with 2 or more samples".into(),
            });
        }
        Ok(())
    }
}

/// Whether `f` has a depth aspect.
fn has_depth(f: vk::Format) -> bool {
    matches!(
        f,
        vk::Format::D16_UNORM
            | vk::Format::X8_D24_UNORM_PACK32
            | vk::Format::D32_SFLOAT
            | vk::Format::D16_UNORM_S8_UINT
            | vk::Format::D24_UNORM_S8_UINT
            | vk::Format::D32_SFLOAT_S8_UINT
    )
}

/// Creation parameters of a graphics pipeline.
#[derive(Clone, Debug)]
pub struct GraphicsPipelineDesc<'a> {
    pub name: &'a str,
    /// Vertex and fragment SPIR-V (any alignment).
    pub vert: &'a [u8],
    pub frag: &'a [u8],
    /// Specialization constants `constant_id = 0, 1, …` of both stages (a stage that declares
    /// no constant of an id ignores it).
    pub specialization: &'a [u32],
    pub vertex_bindings: &'a [vk::VertexInputBindingDescription],
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    /// `TRIANGLE_LIST`, or `TRIANGLE_STRIP` for quads drawn as 4 vertices.
    pub topology: vk::PrimitiveTopology,
    /// Faces culled; front faces wind counter-clockwise in the framebuffer.
    pub cull: vk::CullModeFlags,
    /// Blend (or with [`TargetDesc::alpha_to_coverage`], write coverage from alpha) and test
    /// depth without writing it; otherwise opaque with depth writes.
    pub blended: bool,
    /// The attachments, the depth test and the samples.
    pub target: TargetDesc,
    pub layout: vk::PipelineLayout,
}

impl Context {
    /// A descriptor-set layout of sequential bindings `0, 1, …`, one descriptor each.
    pub fn create_set_layout(
        &self,
        name: &str,
        bindings: &[(vk::DescriptorType, vk::ShaderStageFlags)],
    ) -> Result<vk::DescriptorSetLayout> {
        let bindings: Vec<_> = bindings
            .iter()
            .enumerate()
            .map(|(i, (t, s))| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(*t)
                    .descriptor_count(1)
                    .stage_flags(*s)
            })
            .collect();
        // SAFETY: a valid create info for this device; the caller destroys the layout.
        let l = unsafe {
            self.device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .map_err(Error::vk("vkCreateDescriptorSetLayout"))?;
        self.name(l, name);
        Ok(l)
    }

    /// A pipeline layout of `sets` and one push-constant range of `push_bytes` for `stages`
    /// (none when 0).
    pub fn create_pipeline_layout(
        &self,
        name: &str,
        sets: &[vk::DescriptorSetLayout],
        push_bytes: u32,
        stages: vk::ShaderStageFlags,
    ) -> Result<vk::PipelineLayout> {
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(stages)
            .size(push_bytes)];
        let ranges = if push_bytes == 0 {
            &[][..]
        } else {
            &ranges[..]
        };
        // SAFETY: a valid create info for this device; the caller destroys the layout.
        let l = unsafe {
            self.device.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(sets)
                    .push_constant_ranges(ranges),
                None,
            )
        }
        .map_err(Error::vk("vkCreatePipelineLayout"))?;
        self.name(l, name);
        Ok(l)
    }

    /// A graphics pipeline (see the module note); the caller destroys it.
    pub fn create_graphics_pipeline(
        &self,
        desc: &GraphicsPipelineDesc<'_>,
    ) -> Result<vk::Pipeline> {
        let d = &self.device;
        let vert = self.create_shader_module(desc.name, desc.vert)?;
        let frag = match self.create_shader_module(desc.name, desc.frag) {
            Ok(f) => f,
            Err(e) => {
                // SAFETY: created above, used by nothing.
                unsafe { d.destroy_shader_module(vert, None) };
                return Err(e);
            }
        };
        let spec = Specialization::new(desc.specialization);
        let spec_info = spec.info();
        let stages = [
            main_stage(vk::ShaderStageFlags::VERTEX, vert, spec_info.as_ref()),
            main_stage(vk::ShaderStageFlags::FRAGMENT, frag, spec_info.as_ref()),
        ];
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(desc.vertex_bindings)
            .vertex_attribute_descriptions(desc.vertex_attributes);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(desc.topology);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let t = &desc.target;
        let coverage = desc.blended && t.alpha_to_coverage;
        let msaa = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(t.samples)
            .alpha_to_coverage_enable(coverage);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(!desc.blended)
            .depth_compare_op(t.depth.compare_op());
        let attachment = [vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(desc.blended && !coverage)
            .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)
            .color_write_mask(vk::ColorComponentFlags::RGBA)];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachment);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let formats = [t.colour_format];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&formats)
            .depth_attachment_format(t.depth_format);
        let info = [vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&msaa)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(desc.layout)
            .push_next(&mut rendering)];
        // SAFETY: every pointer in `info` lives until the call returns; the modules are
        // destroyed after creation, which Vulkan allows.
        let created = unsafe { d.create_graphics_pipelines(self.pipeline_cache, &info, None) };
        unsafe {
            d.destroy_shader_module(vert, None);
            d.destroy_shader_module(frag, None);
        }
        let p = created.map_err(|(_, e)| Error::vk("vkCreateGraphicsPipelines")(e))?[0];
        self.name(p, desc.name);
        Ok(p)
    }
}

impl Context {
    /// A bilinear sampler of one mip level with `wrap` in u and v and clamping across layers:
    /// what the shell renderers sample their tiles and arrays with. The caller destroys it.
    pub fn create_linear_sampler(
        &self,
        name: &str,
        wrap: vk::SamplerAddressMode,
    ) -> Result<vk::Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .max_lod(0.0);
        self.tile_sampler(name, wrap, info)
    }

    /// A trilinear sampler over every mip level, anisotropic where the device allows
    /// ([`Context::sampler_anisotropy`]), with `wrap` in u and v and clamping across layers:
    /// what the shell renderers sample filtered arrays with (docs/filtering.md). The caller
    /// destroys it.
    pub fn create_mip_sampler(
        &self,
        name: &str,
        wrap: vk::SamplerAddressMode,
    ) -> Result<vk::Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .anisotropy_enable(self.sampler_anisotropy.is_some())
            .max_anisotropy(self.sampler_anisotropy.unwrap_or(1.0))
            .max_lod(vk::LOD_CLAMP_NONE);
        self.tile_sampler(name, wrap, info)
    }

    /// `info`'s levels and anisotropy with linear filtering, `wrap` in u and v and clamping
    /// across layers.
    fn tile_sampler(
        &self,
        name: &str,
        wrap: vk::SamplerAddressMode,
        info: vk::SamplerCreateInfo<'_>,
    ) -> Result<vk::Sampler> {
        let info = info
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .address_mode_u(wrap)
            .address_mode_v(wrap)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        // SAFETY: a valid create info for this device (anisotropy only where enabled).
        let s = unsafe { self.device.create_sampler(&info, None) }
            .map_err(Error::vk("vkCreateSampler"))?;
        self.name(s, name);
        Ok(s)
    }
}

/// `viewport`, else the whole `extent` (depth 0 to 1): what [`set_viewport`] sets.
pub fn viewport_or(viewport: Option<vk::Viewport>, extent: vk::Extent2D) -> vk::Viewport {
    viewport.unwrap_or(vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: extent.width as f32,
        height: extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    })
}

/// Sets the viewport (`viewport`, else the whole `extent`) and the scissor to match.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state.
pub unsafe fn set_viewport(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    viewport: Option<vk::Viewport>,
) {
    let vp = viewport_or(viewport, extent);
    let scissor = match viewport {
        None => vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        },
        Some(v) => vk::Rect2D {
            offset: vk::Offset2D {
                x: v.x.max(0.0) as i32,
                y: v.y.max(0.0) as i32,
            },
            extent: vk::Extent2D {
                width: v.width.max(0.0) as u32,
                height: v.height.max(0.0) as u32,
            },
        },
    };
    unsafe {
        device.cmd_set_viewport(cmd, 0, &[vp]);
        device.cmd_set_scissor(cmd, 0, &[scissor]);
    }
}

/// Begins dynamic rendering over `extent` into `colour` (`COLOR_ATTACHMENT_OPTIMAL`, stored;
/// cleared to `clear`, or with `None` its old contents not loaded) and, when given, `depth`
/// (`DEPTH_ATTACHMENT_OPTIMAL`, cleared to its convention's far plane, not stored). With
/// `resolve`, the (multisampled) colour is averaged into that single-sampled view
/// (`COLOR_ATTACHMENT_OPTIMAL`) at the end.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a rendering.
/// * The views are live, cover `extent` and are in the layouts named when the commands run.
pub unsafe fn begin_rendering(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    colour: vk::ImageView,
    clear: Option<[f32; 4]>,
    depth: Option<(vk::ImageView, DepthConvention)>,
    resolve: Option<vk::ImageView>,
) {
    let mut colour_att = [vk::RenderingAttachmentInfo::default()
        .image_view(colour)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(match clear {
            Some(_) => vk::AttachmentLoadOp::CLEAR,
            None => vk::AttachmentLoadOp::DONT_CARE,
        })
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue {
            color: vk::ClearColorValue {
                float32: clear.unwrap_or_default(),
            },
        })];
    if let Some(r) = resolve {
        colour_att[0] = colour_att[0]
            .resolve_mode(vk::ResolveModeFlags::AVERAGE)
            .resolve_image_view(r)
            .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL);
    }
    let depth_att = depth.map(|(view, convention)| {
        vk::RenderingAttachmentInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: convention.far(),
                    stencil: 0,
                },
            })
    });
    let mut info = vk::RenderingInfo::default()
        .render_area(vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        })
        .layer_count(1)
        .color_attachments(&colour_att);
    if let Some(d) = &depth_att {
        info = info.depth_attachment(d);
    }
    // SAFETY: the caller's contract.
    unsafe { device.cmd_begin_rendering(cmd, &info) };
}

/// Begins dynamic rendering over `extent` into `colour` alone (`COLOR_ATTACHMENT_OPTIMAL`), its
/// contents loaded and stored, without depth: a pass that blends over a finished frame.
///
/// # Safety
/// * As for [`begin_rendering`].
pub unsafe fn begin_rendering_over(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    colour: vk::ImageView,
) {
    let colour_att = [vk::RenderingAttachmentInfo::default()
        .image_view(colour)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::LOAD)
        .store_op(vk::AttachmentStoreOp::STORE)];
    let info = vk::RenderingInfo::default()
        .render_area(vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        })
        .layer_count(1)
        .color_attachments(&colour_att);
    // SAFETY: the caller's contract.
    unsafe { device.cmd_begin_rendering(cmd, &info) };
}
