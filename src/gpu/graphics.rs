//! Graphics pipelines for dynamic rendering (one colour and one depth attachment, viewport
//! and scissor dynamic), and the descriptor-set and pipeline layouts the graphics passes
//! share. Blending, when on, is `src·α + dst·(1 − α)` (premultiplied destination alpha).

use ash::vk;

use super::context::Context;
use super::pipeline::{main_stage, Specialization};
use crate::error::{Error, Result};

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
    /// Faces culled; front faces wind counter-clockwise in the framebuffer.
    pub cull: vk::CullModeFlags,
    /// Blend and test depth without writing it; otherwise opaque with depth writes.
    pub blended: bool,
    pub colour_format: vk::Format,
    pub depth_format: vk::Format,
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
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let msaa = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(!desc.blended)
            .depth_compare_op(vk::CompareOp::LESS_OR_EQUAL);
        let attachment = [vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(desc.blended)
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
        let formats = [desc.colour_format];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&formats)
            .depth_attachment_format(desc.depth_format);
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
        let created =
            unsafe { d.create_graphics_pipelines(vk::PipelineCache::null(), &info, None) };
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
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(wrap)
            .address_mode_v(wrap)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        // SAFETY: a valid create info for this device.
        let s = unsafe { self.device.create_sampler(&info, None) }
            .map_err(Error::vk("vkCreateSampler"))?;
        self.name(s, name);
        Ok(s)
    }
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
    let vp = viewport.unwrap_or(vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: extent.width as f32,
        height: extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    });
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
/// (`DEPTH_ATTACHMENT_OPTIMAL`, cleared to 1, not stored).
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
    depth: Option<vk::ImageView>,
) {
    let colour_att = [vk::RenderingAttachmentInfo::default()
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
    let depth_att = depth.map(|view| {
        vk::RenderingAttachmentInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 1.0,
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
