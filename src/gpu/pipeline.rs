//! Compute pipelines from embedded SPIR-V: one descriptor set of sequential bindings and
//! one push-constant range, each pipeline owning its layouts; and the packing of 32-bit
//! specialization constants, which the shell renderer's graphics pipelines use too.

use ash::vk;

use super::context::Context;
use crate::error::{Error, Result};

/// Creation parameters of a [`ComputePipeline`].
#[derive(Clone, Debug)]
pub struct ComputePipelineDesc<'a> {
    pub name: &'a str,
    /// SPIR-V bytes (any alignment: read with `ash::util::read_spv`).
    pub spirv: &'a [u8],
    /// Descriptor type of binding 0, 1, … of set 0.
    pub bindings: &'a [vk::DescriptorType],
    pub push_constant_bytes: u32,
    /// Values of specialization constants `constant_id = 0, 1, …` (32-bit each).
    pub specialization: &'a [u32],
}

pub struct ComputePipeline {
    pub raw: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub set_layout: vk::DescriptorSetLayout,
}

impl ComputePipeline {
    /// Binds this pipeline and `set`, pushes `push` (at offset 0) and dispatches `groups`
    /// workgroups: the one way furprt records a compute pass.
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `device` in the recording state, outside a render pass.
    /// * `set` was allocated with this pipeline's set layout, and what it points to stays alive
    ///   until the dispatch completes.
    /// * `push` is no longer than the layout's push-constant range.
    pub unsafe fn record_dispatch(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        push: &[u8],
        groups: [u32; 3],
    ) {
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.raw);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout,
                0,
                &[set],
                &[],
            );
            if !push.is_empty() {
                device.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::COMPUTE, 0, push);
            }
            device.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}

/// 32-bit specialization constants `constant_id = 0, 1, …`, packed in order.
pub struct Specialization {
    entries: Vec<vk::SpecializationMapEntry>,
    data: Vec<u8>,
}

impl Specialization {
    pub fn new(values: &[u32]) -> Specialization {
        Specialization {
            entries: (0..values.len() as u32)
                .map(|i| {
                    vk::SpecializationMapEntry::default()
                        .constant_id(i)
                        .offset(i * 4)
                        .size(4)
                })
                .collect(),
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    /// The info to chain into a stage ([`main_stage`]); `None` without constants.
    pub fn info(&self) -> Option<vk::SpecializationInfo<'_>> {
        (!self.entries.is_empty()).then(|| {
            vk::SpecializationInfo::default()
                .map_entries(&self.entries)
                .data(&self.data)
        })
    }
}

/// The `main` entry point of `module` as a `stage`, specialized by `spec` when given.
pub fn main_stage<'a>(
    stage: vk::ShaderStageFlags,
    module: vk::ShaderModule,
    spec: Option<&'a vk::SpecializationInfo<'a>>,
) -> vk::PipelineShaderStageCreateInfo<'a> {
    let s = vk::PipelineShaderStageCreateInfo::default()
        .stage(stage)
        .module(module)
        .name(c"main");
    match spec {
        Some(info) => s.specialization_info(info),
        None => s,
    }
}

/// SPIR-V bytes (any alignment) as the words Vulkan takes.
fn spirv_words(name: &str, spirv: &[u8]) -> Result<Vec<u32>> {
    ash::util::read_spv(&mut std::io::Cursor::new(spirv)).map_err(|e| Error::Argument {
        field: "SPIR-V",
        value: name.to_string(),
        allowed: format!("a valid SPIR-V module ({e})"),
    })
}

impl Context {
    /// A shader module from SPIR-V bytes: the one loader every pipeline uses. The caller
    /// destroys it.
    pub fn create_shader_module(&self, name: &str, spirv: &[u8]) -> Result<vk::ShaderModule> {
        let words = spirv_words(name, spirv)?;
        // SAFETY: a valid create info for this device; the words are whole SPIR-V words.
        unsafe {
            self.device
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
        }
        .map_err(Error::vk("vkCreateShaderModule"))
    }

    pub fn create_compute_pipeline(
        &self,
        desc: &ComputePipelineDesc<'_>,
    ) -> Result<ComputePipeline> {
        let d = &self.device;
        let limit = self.limits().max_push_constants_size;
        if desc.push_constant_bytes > limit {
            return Err(Error::DeviceLimit {
                field: format!("pipeline {}", desc.name),
                what: "push-constant bytes".into(),
                needed: desc.push_constant_bytes as u64,
                limit: "maxPushConstantsSize",
                max: limit as u64,
            });
        }
        let bindings: Vec<_> = desc
            .bindings
            .iter()
            .enumerate()
            .map(|(i, t)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(*t)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        // Each step's handle is destroyed again if a later step fails.
        let set_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .map_err(Error::vk("vkCreateDescriptorSetLayout"))?;
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(desc.push_constant_bytes)];
        let set_layouts = [set_layout];
        let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if desc.push_constant_bytes > 0 {
            layout_info = layout_info.push_constant_ranges(&ranges);
        }
        let layout = match unsafe { d.create_pipeline_layout(&layout_info, None) } {
            Ok(l) => l,
            Err(e) => {
                unsafe { d.destroy_descriptor_set_layout(set_layout, None) };
                return Err(Error::vk("vkCreatePipelineLayout")(e));
            }
        };
        // Invalid SPIR-V fails here, and the layouts made so far are destroyed again.
        let module = match self.create_shader_module(desc.name, desc.spirv) {
            Ok(m) => m,
            Err(e) => {
                unsafe {
                    d.destroy_pipeline_layout(layout, None);
                    d.destroy_descriptor_set_layout(set_layout, None);
                }
                return Err(e);
            }
        };
        let spec = Specialization::new(desc.specialization);
        let spec_info = spec.info();
        let stage = main_stage(vk::ShaderStageFlags::COMPUTE, module, spec_info.as_ref());
        let info = [vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(layout)];
        let created = unsafe { d.create_compute_pipelines(self.pipeline_cache, &info, None) };
        // SAFETY: the module is only needed during pipeline creation.
        unsafe { d.destroy_shader_module(module, None) };
        let raw = match created {
            Ok(p) => p[0],
            Err((_, e)) => {
                unsafe {
                    d.destroy_pipeline_layout(layout, None);
                    d.destroy_descriptor_set_layout(set_layout, None);
                }
                return Err(Error::vk("vkCreateComputePipelines")(e));
            }
        };
        self.name(raw, desc.name);
        self.name(layout, desc.name);
        self.name(set_layout, desc.name);
        Ok(ComputePipeline {
            raw,
            layout,
            set_layout,
        })
    }

    pub fn destroy_compute_pipeline(&self, p: ComputePipeline) {
        // SAFETY: created by this context; callers ensure the GPU is done with it.
        unsafe {
            self.device.destroy_pipeline(p.raw, None);
            self.device.destroy_pipeline_layout(p.layout, None);
            self.device
                .destroy_descriptor_set_layout(p.set_layout, None);
        }
    }
}
