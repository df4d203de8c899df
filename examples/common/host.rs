//! The example host engine's own Vulkan: instance (validation layer with synchronization
//! validation and its own messenger), device, queue, gpu-allocator `Allocator`, render target,
//! command buffer and fence — everything a host owns before it embeds furprt. Shared by
//! `examples/embed.rs` (the patch) and `examples/embed_mesh.rs` (a mesh).

#![allow(dead_code)] // each example uses part of it

use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context as _, Result};
use ash::vk;
use furprt::gpu::{Context, HostDesc};
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

pub const COLOUR: vk::Format = vk::Format::R8G8B8A8_UNORM;
pub const DEPTH: vk::Format = vk::Format::D32_SFLOAT;
/// The host's plane colour (the tests look for it).
pub const PLANE: [f32; 3] = [0.2, 0.45, 0.9];

pub static MESSAGES: AtomicUsize = AtomicUsize::new(0);

pub unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    if severity >= vk::DebugUtilsMessageSeverityFlagsEXT::WARNING && !data.is_null() {
        MESSAGES.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the layer passes valid callback data for the duration of the call.
        let msg = unsafe { (*data).message_as_c_str() }
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        eprintln!("host: validation: {msg}");
    }
    vk::FALSE
}

/// The examples' fur: the default scene's on a 32×32×16 tile with a quarter of the hairs,
/// 3 bands and 256 directions (a small bake).
pub fn small_fur_scene() -> furprt::Scene {
    let mut scene = furprt::Scene::default();
    scene.volume.width = 32;
    scene.volume.height = 32;
    scene.volume.shells = 16;
    scene.bake.directions = 256;
    scene.bake.bands = 3;
    for l in &mut scene.layers {
        l.count /= 4;
    }
    scene
}

/// An example's `main`: the output path from the first argument (else `default_out`), a host,
/// `run` on it, and the host's teardown and checks; `name` labels the last line.
pub fn run_example(
    name: &str,
    default_out: &str,
    run: impl FnOnce(&Host, &str, Conventions) -> Result<()>,
) -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().cloned().unwrap_or_else(|| default_out.into());
    let conventions = Conventions::parse(args.get(1..).unwrap_or_default())?;
    let host = Host::new()?;
    let result = run(&host, &out, conventions);
    host.finish(result)?;
    println!("{name}: wrote {out}; 0 validation messages; furprt left 0 allocations");
    Ok(())
}

/// The host's own depth convention and sample count, from the flags after the output path:
/// `--reverse-z` (compare GREATER, depth cleared to 0, a reverse-Z projection) and `--msaa N`.
#[derive(Clone, Copy, Debug)]
pub struct Conventions {
    pub reverse_z: bool,
    pub samples: vk::SampleCountFlags,
}

impl Conventions {
    fn parse(args: &[String]) -> Result<Conventions> {
        let mut c = Conventions {
            reverse_z: false,
            samples: vk::SampleCountFlags::TYPE_1,
        };
        let mut it = args.iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--reverse-z" => c.reverse_z = true,
                "--msaa" => {
                    let n: u32 = it
                        .next()
                        .and_then(|n| n.parse().ok())
                        .context("--msaa needs a sample count: 1, 2, 4 or 8")?;
                    c.samples = vk::SampleCountFlags::from_raw(n);
                }
                other => bail!("unknown argument {other:?} (allowed: --reverse-z, --msaa N)"),
            }
        }
        Ok(c)
    }

    /// furprt's view of the host's attachments.
    pub fn target(&self) -> furprt::render::TargetDesc {
        furprt::render::TargetDesc {
            depth: if self.reverse_z {
                furprt::render::DepthConvention::Reverse
            } else {
                furprt::render::DepthConvention::Forward
            },
            samples: self.samples,
            ..furprt::render::TargetDesc::new(COLOUR, DEPTH)
        }
    }

    /// The host's projection: forward, or followed by `z' = w − z` for reverse-Z.
    pub fn proj(&self, forward: glam::Mat4) -> glam::Mat4 {
        if self.reverse_z {
            furprt::render::reverse_z() * forward
        } else {
            forward
        }
    }
}

/// Drops furprt's adopted context after checking it left no allocation behind.
pub fn release(ctx: Context) -> Result<()> {
    let live = ctx.live_allocations();
    if !live.is_empty() {
        bail!("furprt left allocations behind: {live:?}");
    }
    drop(ctx);
    Ok(())
}

/// The host's instance, device, queue and allocator.
pub struct Host {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    debug: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    pub pd: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub family: u32,
    pub allocator: Arc<Mutex<Allocator>>,
    /// `shaderClipDistance` was enabled.
    pub clip_distance: bool,
}

impl Host {
    pub fn new() -> Result<Host> {
        // ---- The host's instance, device, queue and allocator. ----
        // SAFETY: loading the system Vulkan loader.
        let entry = unsafe { ash::Entry::load() }.context("loading Vulkan")?;
        let layer = c"VK_LAYER_KHRONOS_validation";
        let layers = [layer.as_ptr()];
        let exts = [
            ash::ext::debug_utils::NAME.as_ptr(),
            ash::ext::validation_features::NAME.as_ptr(),
        ];
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts)
            .push_next(&mut features);
        // SAFETY: every pointer in `info` outlives the call.
        let instance = unsafe { entry.create_instance(&info, None) }.context("vkCreateInstance")?;
        let debug = ash::ext::debug_utils::Instance::new(&entry, &instance);
        let messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_message));
        // SAFETY: valid create info.
        let messenger = unsafe { debug.create_debug_utils_messenger(&messenger_info, None) }?;
        // SAFETY: enumerating this instance's devices and queues.
        let pd = *unsafe { instance.enumerate_physical_devices() }?
            .first()
            .context("no Vulkan device")?;
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let family = families
            .iter()
            .position(|f| f.queue_flags.contains(furprt::gpu::required_queue_flags()))
            .context("no graphics + compute queue")? as u32;
        // The host enables what furprt asks for (plus whatever it needs itself).
        let mut f13 = furprt::gpu::required_device_features();
        let ext_names: Vec<*const i8> = furprt::gpu::required_device_extensions()
            .iter()
            .map(|c| c.as_ptr())
            .collect();
        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        // Clip distances, which furprt's sorted order needs (`HostDesc::shader_clip_distance`).
        let offered = unsafe { instance.get_physical_device_features(pd) };
        let clip_distance = offered.shader_clip_distance == vk::TRUE;
        let core = vk::PhysicalDeviceFeatures::default().shader_clip_distance(clip_distance);
        let dinfo = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_extension_names(&ext_names)
            .enabled_features(&core)
            .push_next(&mut f13);
        // SAFETY: `pd` supports Vulkan 1.3 (checked by furprt below before it uses anything).
        let device =
            unsafe { instance.create_device(pd, &dinfo, None) }.context("vkCreateDevice")?;
        let queue = unsafe { device.get_device_queue(family, 0) };
        let allocator = Arc::new(Mutex::new(Allocator::new(
            &gpu_allocator::vulkan::AllocatorCreateDesc {
                instance: instance.clone(),
                device: device.clone(),
                physical_device: pd,
                debug_settings: Default::default(),
                buffer_device_address: false,
                allocation_sizes: Default::default(),
            },
        )?));

        Ok(Host {
            entry,
            instance,
            debug,
            messenger,
            pd,
            device,
            queue,
            family,
            allocator,
            clip_distance,
        })
    }

    /// furprt adopting the host's objects, allocating from the host's allocator.
    ///
    /// # Safety
    /// * The returned context is dropped before [`Host::finish`].
    pub unsafe fn adopt(&self) -> Result<Context> {
        // SAFETY: the handles are valid, enabled as stated, and outlive the context.
        Ok(unsafe {
            Context::from_host(HostDesc {
                entry: self.entry.clone(),
                instance: self.instance.clone(),
                physical_device: self.pd,
                device: self.device.clone(),
                queue_family: self.family,
                queue_index: 0,
                allocator: Some(self.allocator.clone()),
                debug_utils: true,
                enabled_features: furprt::gpu::required_device_features(),
                sampler_anisotropy: false,
                fragment_stores_and_atomics: false,
                shader_clip_distance: self.clip_distance,
                enabled_extensions: vec![],
                pipeline_cache: vk::PipelineCache::null(),
            })
        }?)
    }

    /// Tears the host down (only after furprt's context is gone) and fails on `result`, on an
    /// allocation left in the host's allocator, or on any validation message.
    pub fn finish(self, result: Result<()>) -> Result<()> {
        let Host {
            instance,
            debug,
            messenger,
            device,
            allocator,
            ..
        } = self;

        // SAFETY: everything below is the host's own and idle.
        unsafe { device.device_wait_idle() }?;
        let host_live = allocator
            .lock()
            .map(|a| a.generate_report().allocations.len())
            .unwrap_or(usize::MAX);
        drop(allocator);
        unsafe {
            device.destroy_device(None);
            debug.destroy_debug_utils_messenger(messenger, None);
            instance.destroy_instance(None);
        }
        result?;
        if host_live != 0 {
            bail!("the host's allocator still holds {host_live} allocations at teardown");
        }
        let n = MESSAGES.load(Ordering::SeqCst);
        if n > 0 {
            bail!("{n} validation messages");
        }
        Ok(())
    }
}

/// The host's own image with its own allocation.
pub struct HostImage {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub allocation: Option<Allocation>,
}

/// The host's render target, readback buffer, command buffer and fence.
pub struct Target {
    /// The single-sampled image read back; with MSAA `msaa` is drawn and resolved into it.
    pub colour: HostImage,
    pub msaa: Option<HostImage>,
    pub depth: HostImage,
    pub conventions: Conventions,
    pub readback: HostBuffer,
    pub pool: vk::CommandPool,
    pub cmd: vk::CommandBuffer,
    pub fence: vk::Fence,
    pub width: u32,
    pub height: u32,
}

impl Target {
    pub fn new(host: &Host, width: u32, height: u32, conventions: Conventions) -> Result<Target> {
        let (device, allocator) = (&host.device, &host.allocator);
        let samples = conventions.samples;
        let colour = host_image(
            device,
            [width, height],
            allocator,
            COLOUR,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
            "host colour",
            vk::SampleCountFlags::TYPE_1,
        )?;
        let msaa = if samples == vk::SampleCountFlags::TYPE_1 {
            None
        } else {
            Some(host_image(
                device,
                [width, height],
                allocator,
                COLOUR,
                vk::ImageUsageFlags::COLOR_ATTACHMENT,
                vk::ImageAspectFlags::COLOR,
                "host colour (multisampled)",
                samples,
            )?)
        };
        let depth = host_image(
            device,
            [width, height],
            allocator,
            DEPTH,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
            "host depth",
            samples,
        )?;
        let bytes = (width * height * 4) as u64;
        let readback = host_buffer(
            device,
            allocator,
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            "host readback",
        )?;
        // SAFETY: valid create infos on the host's own device; destroyed in `destroy`.
        let pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(host.family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }?;
        let cmd = unsafe {
            device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .command_buffer_count(1),
            )
        }?[0];
        let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }?;
        Ok(Target {
            colour,
            msaa,
            depth,
            conventions,
            readback,
            pool,
            cmd,
            fence,
            width,
            height,
        })
    }

    /// Records `record` into the command buffer, submits it and waits for the fence.
    pub fn submit(
        &self,
        host: &Host,
        record: &mut dyn FnMut(vk::CommandBuffer) -> Result<()>,
    ) -> Result<()> {
        let (device, cmd, fence) = (&host.device, self.cmd, self.fence);
        // SAFETY: the host's own command buffer and fence; the wait ends every use.
        unsafe {
            device.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
            device.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
        }
        record(cmd)?;
        unsafe {
            device.end_command_buffer(cmd)?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
            device.queue_submit2(host.queue, &submit, fence)?;
            device.wait_for_fences(&[fence], true, u64::MAX)?;
            device.reset_fences(&[fence])?;
        }
        Ok(())
    }

    /// The last frame's pixels, saved as a PNG.
    pub fn save(&self, out: &str) -> Result<()> {
        let pixels = self
            .readback
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .context("readback not mapped")?
            .to_vec();
        image::RgbaImage::from_raw(self.width, self.height, pixels)
            .context("image size")?
            .save(out)
            .with_context(|| format!("writing {out}"))
    }

    /// Destroys the target (the device idle).
    pub fn destroy(self, host: &Host) -> Result<()> {
        let device = &host.device;
        let free = |a: Allocation| -> Result<()> {
            host.allocator
                .lock()
                .map_err(|_| anyhow::anyhow!("lock"))?
                .free(a)?;
            Ok(())
        };
        // SAFETY: the host's own objects, no longer in use.
        unsafe {
            device.device_wait_idle()?;
            device.destroy_fence(self.fence, None);
            device.destroy_command_pool(self.pool, None);
        }
        for img in [Some(self.colour), self.msaa, Some(self.depth)]
            .into_iter()
            .flatten()
        {
            unsafe {
                device.destroy_image_view(img.view, None);
                device.destroy_image(img.image, None);
            }
            if let Some(a) = img.allocation {
                free(a)?;
            }
        }
        destroy_buffer(host, self.readback)
    }
}

/// Destroys a host buffer and frees its allocation.
pub fn destroy_buffer(host: &Host, b: HostBuffer) -> Result<()> {
    // SAFETY: the host's own buffer, no longer in use.
    unsafe { host.device.destroy_buffer(b.buffer, None) };
    if let Some(a) = b.allocation {
        host.allocator
            .lock()
            .map_err(|_| anyhow::anyhow!("lock"))?
            .free(a)?;
    }
    Ok(())
}

/// Barriers into attachment layouts, the host's dynamic rendering around `draw`, and a copy of
/// the colour image to the readback buffer.
///
/// # Safety
/// * `cmd` is recording; the images and buffer are the host's and alive.
pub unsafe fn record_frame(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    target: &Target,
    draw: impl FnOnce(vk::CommandBuffer) -> Result<()>,
) -> Result<()> {
    let (colour, depth, readback) = (&target.colour, &target.depth, &target.readback);
    let (width, height) = (target.width, target.height);
    let range = |aspect| {
        vk::ImageSubresourceRange::default()
            .aspect_mask(aspect)
            .level_count(1)
            .layer_count(1)
    };
    let to_colour = |image| {
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .src_access_mask(vk::AccessFlags2::TRANSFER_READ)
            .dst_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
            .dst_access_mask(
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE | vk::AccessFlags2::COLOR_ATTACHMENT_READ,
            )
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .image(image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR))
    };
    let msaa = target.msaa.as_ref();
    let mut to_attachments = vec![
        to_colour(colour.image),
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .src_access_mask(vk::AccessFlags2::TRANSFER_READ)
            .dst_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
            .dst_access_mask(
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE | vk::AccessFlags2::COLOR_ATTACHMENT_READ,
            )
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .image(colour.image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR)),
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS)
            .src_access_mask(vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(
                vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                    | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
            )
            .dst_access_mask(
                vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE
                    | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ,
            )
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .image(depth.image)
            .subresource_range(range(vk::ImageAspectFlags::DEPTH)),
    ];
    to_attachments.extend(msaa.map(|m| to_colour(m.image)));
    unsafe {
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_attachments),
        );
        let mut colour_att = [vk::RenderingAttachmentInfo::default()
            .image_view(msaa.map_or(colour.view, |m| m.view))
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                color: vk::ClearColorValue {
                    float32: [0.05, 0.05, 0.05, 1.0],
                },
            })];
        let depth_att = vk::RenderingAttachmentInfo::default()
            .image_view(depth.view)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    // The far plane: 0 with reverse-Z.
                    depth: if target.conventions.reverse_z {
                        0.0
                    } else {
                        1.0
                    },
                    stencil: 0,
                },
            });
        if msaa.is_some() {
            // The host's resolve: the samples averaged into the image it reads back.
            colour_att[0] = colour_att[0]
                .resolve_mode(vk::ResolveModeFlags::AVERAGE)
                .resolve_image_view(colour.view)
                .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL);
        }
        let extent = vk::Extent2D { width, height };
        device.cmd_begin_rendering(
            cmd,
            &vk::RenderingInfo::default()
                .render_area(vk::Rect2D {
                    offset: vk::Offset2D::default(),
                    extent,
                })
                .layer_count(1)
                .color_attachments(&colour_att)
                .depth_attachment(&depth_att),
        );
        let drawn = draw(cmd);
        device.cmd_end_rendering(cmd);
        drawn?;
        let to_copy = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
            .src_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_READ)
            .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .image(colour.image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR))];
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
        );
        let region = vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width,
                height,
                depth: 1,
            });
        device.cmd_copy_image_to_buffer(
            cmd,
            colour.image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            readback.buffer,
            &[region],
        );
        let to_host = [vk::BufferMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ)
            .buffer(readback.buffer)
            .size(vk::WHOLE_SIZE)];
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
pub fn host_image(
    device: &ash::Device,
    [width, height]: [u32; 2],
    allocator: &Arc<Mutex<Allocator>>,
    format: vk::Format,
    usage: vk::ImageUsageFlags,
    aspect: vk::ImageAspectFlags,
    name: &str,
    samples: vk::SampleCountFlags,
) -> Result<HostImage> {
    let info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D {
            width,
            height,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(1)
        .samples(samples)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(usage);
    // SAFETY: valid create info; bound to a fresh allocation below.
    let image = unsafe { device.create_image(&info, None) }?;
    let req = unsafe { device.get_image_memory_requirements(image) };
    let allocation = allocator
        .lock()
        .map_err(|_| anyhow::anyhow!("lock"))?
        .allocate(&AllocationCreateDesc {
            name,
            requirements: req,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::DedicatedImage(image),
        })?;
    unsafe { device.bind_image_memory(image, allocation.memory(), allocation.offset()) }?;
    let view = unsafe {
        device.create_image_view(
            &vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format)
                .subresource_range(
                    vk::ImageSubresourceRange::default()
                        .aspect_mask(aspect)
                        .level_count(1)
                        .layer_count(1),
                ),
            None,
        )
    }?;
    Ok(HostImage {
        image,
        view,
        allocation: Some(allocation),
    })
}

pub struct HostBuffer {
    pub buffer: vk::Buffer,
    pub allocation: Option<Allocation>,
}

pub fn host_buffer(
    device: &ash::Device,
    allocator: &Arc<Mutex<Allocator>>,
    size: u64,
    usage: vk::BufferUsageFlags,
    location: MemoryLocation,
    name: &str,
) -> Result<HostBuffer> {
    // SAFETY: valid create info; bound to a fresh allocation below.
    let buffer = unsafe {
        device.create_buffer(
            &vk::BufferCreateInfo::default().size(size).usage(usage),
            None,
        )
    }?;
    let req = unsafe { device.get_buffer_memory_requirements(buffer) };
    let allocation = allocator
        .lock()
        .map_err(|_| anyhow::anyhow!("lock"))?
        .allocate(&AllocationCreateDesc {
            name,
            requirements: req,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::DedicatedBuffer(buffer),
        })?;
    unsafe { device.bind_buffer_memory(buffer, allocation.memory(), allocation.offset()) }?;
    Ok(HostBuffer {
        buffer,
        allocation: Some(allocation),
    })
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct PlanePush {
    mvp: [f32; 16],
    colour: [f32; 4],
    half_size: f32,
    height: f32,
    pad: [f32; 2],
}

/// Destroys the plane's pipeline and layout once the device is idle.
pub fn destroy_plane(
    device: &ash::Device,
    (pipeline, layout): (vk::Pipeline, vk::PipelineLayout),
) -> Result<()> {
    // SAFETY: the host's own pipeline, no longer in use after the wait.
    unsafe {
        device.device_wait_idle()?;
        device.destroy_pipeline(pipeline, None);
        device.destroy_pipeline_layout(layout, None);
    }
    Ok(())
}

/// The host's own draw: a checkered ground plane at z = 0 (world → clip `view_proj`), over
/// a `width × height` viewport.
pub fn draw_plane(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    (pipeline, layout): (vk::Pipeline, vk::PipelineLayout),
    view_proj: glam::Mat4,
    [width, height]: [u32; 2],
    half_size: f32,
) {
    let push = PlanePush {
        mvp: view_proj.to_cols_array(),
        colour: [PLANE[0], PLANE[1], PLANE[2], 1.0],
        half_size,
        height: 0.0,
        pad: [0.0; 2],
    };
    // SAFETY: the host's pipeline on the host's command buffer inside its rendering; the
    // push struct is `#[repr(C)]` of 4-byte fields, no padding.
    unsafe {
        let bytes = std::slice::from_raw_parts(
            &push as *const PlanePush as *const u8,
            std::mem::size_of::<PlanePush>(),
        );
        device.cmd_set_viewport(
            cmd,
            0,
            &[vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: width as f32,
                height: height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            }],
        );
        device.cmd_set_scissor(
            cmd,
            0,
            &[vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D { width, height },
            }],
        );
        device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
        device.cmd_push_constants(
            cmd,
            layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            bytes,
        );
        device.cmd_draw(cmd, 6, 1, 0, 0);
    }
}

pub fn plane_pipeline(
    device: &ash::Device,
    conventions: Conventions,
) -> Result<(vk::Pipeline, vk::PipelineLayout)> {
    let vert = ash::util::read_spv(&mut std::io::Cursor::new(
        &include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/shaders/spv/host_plane_vert.spv"
        ))[..],
    ))?;
    let frag = ash::util::read_spv(&mut std::io::Cursor::new(
        &include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/shaders/spv/host_plane_frag.spv"
        ))[..],
    ))?;
    // SAFETY: valid SPIR-V from shaders/spv and valid create infos; modules are destroyed after
    // the pipeline is made.
    unsafe {
        let vm = device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&vert), None)?;
        let fm = device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&frag), None)?;
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(std::mem::size_of::<PlanePush>() as u32)];
        let layout = device.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&ranges),
            None,
        )?;
        let main: &CStr = c"main";
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vm)
                .name(main),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fm)
                .name(main),
        ];
        let vertex = vk::PipelineVertexInputStateCreateInfo::default();
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(vk::CullModeFlags::NONE)
            .line_width(1.0);
        let ms = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(conventions.samples);
        let ds = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(true)
            .depth_compare_op(if conventions.reverse_z {
                vk::CompareOp::GREATER
            } else {
                vk::CompareOp::LESS
            });
        let blend_att = [vk::PipelineColorBlendAttachmentState::default()
            .color_write_mask(vk::ColorComponentFlags::RGBA)];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_att);
        let dyn_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dyn_states);
        let formats = [COLOUR];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&formats)
            .depth_attachment_format(DEPTH);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&ms)
            .depth_stencil_state(&ds)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout)
            .push_next(&mut rendering);
        let pipeline = device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None);
        device.destroy_shader_module(vm, None);
        device.destroy_shader_module(fm, None);
        match pipeline {
            Ok(p) => Ok((p[0], layout)),
            Err((_, e)) => {
                device.destroy_pipeline_layout(layout, None);
                Err(e.into())
            }
        }
    }
}
