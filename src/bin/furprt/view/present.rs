//! The viewer's frames: furprt records its prepare pass and its draws into the viewer's
//! command buffer, into a linear `RGBA16F` target (the one `furprt render` reads back); the
//! viewer tone-maps that onto the acquired swapchain image and presents it.
//!
//! Frames in flight: one slot per furprt uniform slot ([`furprt::render::FRAMES_IN_FLIGHT`]),
//! each with its command buffer, fence, acquire semaphore and timestamp queries. A slot is
//! reused only after its fence, so the CPU records frame n + 1 while the GPU runs frame n and
//! no frame waits for the one before it. The colour and depth targets are shared: their
//! barriers order frame n + 1's writes after frame n's reads on the one queue.

use std::time::Instant;

use anyhow::{anyhow, Result};
use ash::vk;
use furprt::gpu::barrier::{self, Access};
use furprt::gpu::graphics::{begin_rendering, GraphicsPipelineDesc};
use furprt::gpu::memory::{BufferDesc, Image, ImageDesc};
use furprt::gpu::Context;
use furprt::render::{Camera, FRAMES_IN_FLIGHT};
use gpu_allocator::MemoryLocation;

use super::content::{self, Content};
use super::host::ViewHost;
use super::swapchain::Swapchain;

const TONEMAP_VERT: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/spv/host_tonemap_vert.spv"
));
const TONEMAP_FRAG: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/spv/host_tonemap_frag.spv"
));

/// A frame slot.
struct Slot {
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    acquired: vk::Semaphore,
    queries: vk::QueryPool,
    /// The queries hold a submitted frame's timestamps not yet read.
    pending: bool,
}

impl Slot {
    /// The GPU milliseconds of the slot's last frame, once (`None` if read already).
    ///
    /// The slot's fence must have signalled.
    fn take_ms(&mut self, d: &ash::Device, period_ms: f64) -> Result<Option<f64>> {
        if !self.pending {
            return Ok(None);
        }
        let mut stamps = [0u64; 2];
        // SAFETY: both queries were written by the submission the signalled fence covers.
        unsafe {
            d.get_query_pool_results(
                self.queries,
                0,
                &mut stamps,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(vk_err("vkGetQueryPoolResults"))?;
        self.pending = false;
        Ok(Some(stamps[1].wrapping_sub(stamps[0]) as f64 * period_ms))
    }
}

/// What a frame did.
pub enum Drawn {
    /// Presented; the swapchain is still optimal.
    Presented,
    /// Presented, but the swapchain no longer matches the window (suboptimal, or out of date
    /// at present): recreate it.
    Stale,
    /// Nothing drawn: no swapchain (the window has no area) or it was out of date at acquire.
    Skipped,
}

/// The tone map onto the swapchain: set layout, pipeline, one set reading the colour target.
struct Tonemap {
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    sampler: vk::Sampler,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
}

pub struct Presenter {
    pub swapchain: Option<Swapchain>,
    colour: Option<Image>,
    /// With MSAA, the multisampled colour furprt draws into, resolved into `colour`.
    msaa: Option<Image>,
    depth: Option<Image>,
    /// The attachments' conventions (`--reverse-z`, `--msaa`), as furprt's renderers were
    /// built for.
    target: furprt::render::TargetDesc,
    tonemap: Tonemap,
    /// The format and encoding the tone-map pipeline was built for.
    built_for: (vk::Format, bool),
    pool: vk::CommandPool,
    slots: Vec<Slot>,
    frame: u64,
    /// The targets were written by an earlier frame (their next barrier waits on it).
    targets_used: bool,
    timestamp_period_ms: f64,
    /// GPU milliseconds of furprt's work per frame (prepare and draws), oldest first.
    pub gpu_ms: Vec<f64>,
    /// Milliseconds from one present to the next.
    pub present_ms: Vec<f64>,
    last_present: Option<Instant>,
    pub recreations: u32,
    /// The last swapchain's present-mode fallback, if any.
    pub present_message: Option<String>,
}

fn vk_err(call: &'static str) -> impl Fn(vk::Result) -> anyhow::Error {
    move |e| match e {
        vk::Result::ERROR_DEVICE_LOST => anyhow!("{call}: the device was lost"),
        vk::Result::ERROR_SURFACE_LOST_KHR => anyhow!("{call}: the window's surface was lost"),
        e => anyhow!("{call}: {e}"),
    }
}

impl Presenter {
    /// Frame slots, and (when the window has an area) the swapchain and targets.
    pub fn new(
        host: &ViewHost,
        ctx: &Context,
        size: [u32; 2],
        present: vk::PresentModeKHR,
        target: furprt::render::TargetDesc,
    ) -> Result<Presenter> {
        let d = &host.device;
        // SAFETY: valid create infos on the viewer's device; destroyed in `destroy`.
        let pool = unsafe {
            d.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(host.family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .map_err(vk_err("vkCreateCommandPool"))?;
        let mut p = Presenter {
            swapchain: None,
            colour: None,
            msaa: None,
            depth: None,
            target,
            tonemap: Tonemap {
                set_layout: vk::DescriptorSetLayout::null(),
                layout: vk::PipelineLayout::null(),
                pipeline: vk::Pipeline::null(),
                sampler: vk::Sampler::null(),
                pool: vk::DescriptorPool::null(),
                set: vk::DescriptorSet::null(),
            },
            built_for: (vk::Format::UNDEFINED, false),
            pool,
            slots: vec![],
            frame: 0,
            targets_used: false,
            timestamp_period_ms: ctx.limits().timestamp_period as f64 * 1e-6,
            gpu_ms: vec![],
            present_ms: vec![],
            last_present: None,
            recreations: 0,
            present_message: None,
        };
        match p.create(host, ctx, size, present) {
            Ok(()) => Ok(p),
            Err(e) => {
                p.destroy(host, ctx);
                Err(e)
            }
        }
    }

    fn create(
        &mut self,
        host: &ViewHost,
        ctx: &Context,
        size: [u32; 2],
        present: vk::PresentModeKHR,
    ) -> Result<()> {
        let d = &host.device;
        // SAFETY: valid create and allocate infos; everything is destroyed in `destroy`.
        let cmds = unsafe {
            d.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(self.pool)
                    .command_buffer_count(FRAMES_IN_FLIGHT as u32),
            )
        }
        .map_err(vk_err("vkAllocateCommandBuffers"))?;
        for cmd in cmds {
            let signalled = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
            let fence =
                unsafe { d.create_fence(&signalled, None) }.map_err(vk_err("vkCreateFence"))?;
            let acquired = unsafe { d.create_semaphore(&Default::default(), None) };
            let acquired = match acquired {
                Ok(s) => s,
                Err(e) => {
                    unsafe { d.destroy_fence(fence, None) };
                    return Err(vk_err("vkCreateSemaphore")(e));
                }
            };
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(2);
            let queries = match unsafe { d.create_query_pool(&info, None) } {
                Ok(q) => q,
                Err(e) => {
                    unsafe {
                        d.destroy_fence(fence, None);
                        d.destroy_semaphore(acquired, None);
                    }
                    return Err(vk_err("vkCreateQueryPool")(e));
                }
            };
            self.slots.push(Slot {
                cmd,
                fence,
                acquired,
                queries,
                pending: false,
            });
        }
        let t = &mut self.tonemap;
        t.set_layout = ctx.create_set_layout(
            "furprt view tone map",
            &[(
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                vk::ShaderStageFlags::FRAGMENT,
            )],
        )?;
        t.layout = ctx.create_pipeline_layout(
            "furprt view tone map",
            &[t.set_layout],
            4,
            vk::ShaderStageFlags::FRAGMENT,
        )?;
        t.sampler = ctx.create_linear_sampler(
            "furprt view tone map",
            vk::SamplerAddressMode::CLAMP_TO_EDGE,
        )?;
        t.pool = ctx.create_descriptor_pool(
            "furprt view tone map",
            1,
            &[(vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 1)],
        )?;
        t.set = ctx.allocate_descriptor_sets(t.pool, &[t.set_layout])?[0];
        self.present_message = self.recreate(host, ctx, size, present)?;
        Ok(())
    }

    /// (Re)creates the swapchain for the window's `size`, and the targets and tone map that
    /// depend on it; the device is made idle first. A window without area keeps no swapchain.
    /// Returns the present mode's fallback message, if any.
    pub fn recreate(
        &mut self,
        host: &ViewHost,
        ctx: &Context,
        size: [u32; 2],
        present: vk::PresentModeKHR,
    ) -> Result<Option<String>> {
        // SAFETY: waiting has no precondition; afterwards nothing below is in use.
        unsafe { host.device.device_wait_idle() }.map_err(vk_err("vkDeviceWaitIdle"))?;
        let old = self.swapchain.take();
        let new = Swapchain::new(
            host,
            size,
            present,
            old.as_ref().map_or(vk::SwapchainKHR::null(), |s| s.raw),
        );
        if let Some(mut old) = old {
            old.destroy(host);
            self.recreations += 1;
        }
        self.destroy_targets(ctx)?;
        let Some((swapchain, message)) = new? else {
            return Ok(None);
        };
        let extent = swapchain.extent;
        let key = (swapchain.format, swapchain.srgb);
        self.swapchain = Some(swapchain);
        let samples = self.target.samples;
        let target = |name: &str, format, usage, aspect, samples| {
            ctx.create_image(&ImageDesc {
                name,
                width: extent.width,
                height: extent.height,
                layers: 1,
                levels: 1,
                format,
                usage,
                aspect,
                samples,
            })
        };
        self.colour = Some(target(
            "furprt view colour",
            furprt::render::COLOUR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
            vk::ImageAspectFlags::COLOR,
            vk::SampleCountFlags::TYPE_1,
        )?);
        if samples != vk::SampleCountFlags::TYPE_1 {
            self.msaa = Some(target(
                "furprt view colour (multisampled)",
                furprt::render::COLOUR_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT,
                vk::ImageAspectFlags::COLOR,
                samples,
            )?);
        }
        self.depth = Some(target(
            "furprt view depth",
            furprt::render::DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
            samples,
        )?);
        self.targets_used = false;
        let t = &mut self.tonemap;
        if let Some(colour) = &self.colour {
            let info = [vk::DescriptorImageInfo::default()
                .sampler(t.sampler)
                .image_view(colour.view)
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
            let write = furprt::gpu::descriptors::write(
                t.set,
                0,
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            )
            .image_info(&info);
            // SAFETY: the set is not in use (the device is idle).
            unsafe { host.device.update_descriptor_sets(&[write], &[]) };
        }
        if self.built_for != key {
            if t.pipeline != vk::Pipeline::null() {
                // SAFETY: not in use (the device is idle).
                unsafe { host.device.destroy_pipeline(t.pipeline, None) };
                t.pipeline = vk::Pipeline::null();
            }
            t.pipeline = ctx.create_graphics_pipeline(&GraphicsPipelineDesc {
                name: "furprt view tone map",
                vert: TONEMAP_VERT,
                frag: TONEMAP_FRAG,
                specialization: &[u32::from(!key.1)],
                vertex_bindings: &[],
                vertex_attributes: &[],
                topology: vk::PrimitiveTopology::TRIANGLE_LIST,
                cull: vk::CullModeFlags::NONE,
                blended: false,
                target: furprt::gpu::graphics::TargetDesc::new(key.0, vk::Format::UNDEFINED),
                layout: t.layout,
            })?;
            self.built_for = key;
        }
        Ok(message)
    }

    fn destroy_targets(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        for i in [self.colour.take(), self.msaa.take(), self.depth.take()]
            .into_iter()
            .flatten()
        {
            r = r.and(ctx.destroy_image(i));
        }
        Ok(r?)
    }

    /// Waits for every frame in flight and reads the timestamps not yet read.
    pub fn settle(&mut self, host: &ViewHost) -> Result<()> {
        let d = &host.device;
        // SAFETY: waiting has no precondition; afterwards every slot's queries are written.
        unsafe { d.device_wait_idle() }.map_err(vk_err("vkDeviceWaitIdle"))?;
        // Oldest first: the slots after the next one to be used, in order.
        let n = self.slots.len();
        for k in 0..n {
            let slot = &mut self.slots[(self.frame as usize + k) % n];
            if let Some(ms) = slot.take_ms(d, self.timestamp_period_ms)? {
                self.gpu_ms.push(ms);
            }
        }
        Ok(())
    }

    /// The swapchain's extent (zero while the window has no area).
    pub fn extent(&self) -> [u32; 2] {
        self.swapchain
            .as_ref()
            .map_or([0, 0], |s| [s.extent.width, s.extent.height])
    }

    /// Draws and presents one frame of `content` through `camera`; with `shot`, also copies
    /// the presented image back and returns it as RGB8 (waiting for it).
    pub fn draw(
        &mut self,
        host: &ViewHost,
        ctx: &Context,
        content: &mut Content,
        camera: Camera,
        shot: bool,
    ) -> Result<(Drawn, Option<image::RgbImage>)> {
        let (Some(sc), Some(colour), Some(depth)) = (&self.swapchain, &self.colour, &self.depth)
        else {
            return Ok((Drawn::Skipped, None));
        };
        let msaa = self.msaa.as_ref();
        let d = &host.device;
        let index = (self.frame % FRAMES_IN_FLIGHT as u64) as usize;
        let slot = &mut self.slots[index];
        // SAFETY: the slot's own fence; after it the slot's objects are idle.
        unsafe { d.wait_for_fences(&[slot.fence], true, u64::MAX) }
            .map_err(vk_err("vkWaitForFences"))?;
        if let Some(ms) = slot.take_ms(d, self.timestamp_period_ms)? {
            self.gpu_ms.push(ms);
        }
        // SAFETY: the swapchain is alive; the semaphore is unsignalled (its last wait is done).
        let acquired = unsafe {
            host.swapchain_fn
                .acquire_next_image(sc.raw, u64::MAX, slot.acquired, vk::Fence::null())
        };
        let (image_index, suboptimal) = match acquired {
            Ok(r) => r,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => return Ok((Drawn::Skipped, None)),
            Err(e) => return Err(vk_err("vkAcquireNextImageKHR")(e)),
        };
        let image = sc.images[image_index as usize];
        let extent = sc.extent;
        let size = [extent.width, extent.height];
        let readback = if shot {
            Some(ctx.create_buffer(&BufferDesc {
                name: "furprt view screenshot",
                size: extent.width as u64 * extent.height as u64 * 4,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuToCpu,
            })?)
        } else {
            None
        };
        let exposure = content.exposure();
        let content::ViewFrame {
            renderer,
            frame,
            mut skin,
        } = content.frame(camera, size, index)?;
        let recorded = (|| -> Result<()> {
            // SAFETY: the slot's command buffer is idle (its fence); every object recorded is
            // alive until the frame's fence, and the swapchain image is acquired.
            unsafe {
                d.reset_command_buffer(slot.cmd, vk::CommandBufferResetFlags::empty())
                    .map_err(vk_err("vkResetCommandBuffer"))?;
                d.begin_command_buffer(
                    slot.cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .map_err(vk_err("vkBeginCommandBuffer"))?;
                let cmd = slot.cmd;
                d.cmd_reset_query_pool(cmd, slot.queries, 0, 2);
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::NONE, slot.queries, 0);
                // The pose first: its exit barrier makes the streams ready for the rotation
                // pass and the draws (`GpuSkin`'s contract).
                if let Some((pass, joints, targets)) = &mut skin {
                    pass.record(ctx, cmd, joints, targets, index)?;
                }
                renderer.record_prepare(ctx, cmd, &frame, extent)?;
                let (prev_colour, prev_msaa, prev_depth) = if self.targets_used {
                    (
                        Access::FragmentSampled,
                        Access::ColourAttachment,
                        Access::DepthAttachment,
                    )
                } else {
                    (Access::Nothing, Access::Nothing, Access::Nothing)
                };
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[
                        barrier::image(colour.raw, prev_colour, Access::ColourAttachment),
                        barrier::image(
                            msaa.map_or(colour.raw, |m| m.raw),
                            prev_msaa,
                            Access::ColourAttachment,
                        ),
                        barrier::image_aspect(
                            depth.raw,
                            prev_depth,
                            Access::DepthAttachment,
                            vk::ImageAspectFlags::DEPTH,
                        ),
                    ],
                );
                // With MSAA the multisampled image is drawn and resolved into `colour`.
                begin_rendering(
                    d,
                    cmd,
                    extent,
                    msaa.map_or(colour.view, |m| m.view),
                    Some([0.0, 0.0, 0.0, 1.0]),
                    Some((depth.view, self.target.depth)),
                    msaa.map(|_| colour.view),
                );
                let drawn = renderer.record_draw(ctx, cmd, extent, &frame);
                d.cmd_end_rendering(cmd);
                drawn?;
                d.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, slot.queries, 1);
                // The swapchain image: after the acquire semaphore's wait (colour output).
                let to_attachment =
                    barrier::image(image, Access::Nothing, Access::ColourAttachment)
                        .src_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT);
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[
                        barrier::image(
                            colour.raw,
                            Access::ColourAttachment,
                            Access::FragmentSampled,
                        ),
                        to_attachment,
                    ],
                );
                let view = sc.views[image_index as usize];
                begin_rendering(d, cmd, extent, view, None, None, None);
                let t = &self.tonemap;
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, t.pipeline);
                furprt::gpu::graphics::set_viewport(d, cmd, extent, None);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    t.layout,
                    0,
                    &[t.set],
                    &[],
                );
                d.cmd_push_constants(
                    cmd,
                    t.layout,
                    vk::ShaderStageFlags::FRAGMENT,
                    0,
                    &exposure.to_le_bytes(),
                );
                d.cmd_draw(cmd, 3, 1, 0, 0);
                d.cmd_end_rendering(cmd);
                // To presentation (the semaphore the present waits on orders it), through a
                // copy for a screenshot.
                let mut last = Access::ColourAttachment;
                if let Some(buf) = &readback {
                    barrier::record(
                        d,
                        cmd,
                        &[],
                        &[barrier::image(image, last, Access::TransferRead)],
                    );
                    let region = vk::BufferImageCopy::default()
                        .image_subresource(
                            vk::ImageSubresourceLayers::default()
                                .aspect_mask(vk::ImageAspectFlags::COLOR)
                                .layer_count(1),
                        )
                        .image_extent(vk::Extent3D {
                            width: extent.width,
                            height: extent.height,
                            depth: 1,
                        });
                    d.cmd_copy_image_to_buffer(
                        cmd,
                        image,
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        buf.raw,
                        &[region],
                    );
                    barrier::record(
                        d,
                        cmd,
                        &[barrier::buffer(
                            buf.raw,
                            Access::TransferWrite,
                            Access::HostRead,
                        )],
                        &[],
                    );
                    last = Access::TransferRead;
                }
                let to_present = barrier::image(image, last, Access::Nothing)
                    .new_layout(vk::ImageLayout::PRESENT_SRC_KHR);
                barrier::record(d, cmd, &[], &[to_present]);
                d.end_command_buffer(cmd)
                    .map_err(vk_err("vkEndCommandBuffer"))?;
                d.reset_fences(&[slot.fence])
                    .map_err(vk_err("vkResetFences"))?;
                let cmd_info = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
                let wait = [vk::SemaphoreSubmitInfo::default()
                    .semaphore(slot.acquired)
                    .stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)];
                let signal = [vk::SemaphoreSubmitInfo::default()
                    .semaphore(sc.rendered[image_index as usize])
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
                let submit = [vk::SubmitInfo2::default()
                    .wait_semaphore_infos(&wait)
                    .command_buffer_infos(&cmd_info)
                    .signal_semaphore_infos(&signal)];
                d.queue_submit2(host.queue, &submit, slot.fence)
                    .map_err(vk_err("vkQueueSubmit2"))?;
            }
            Ok(())
        })();
        if let Err(e) = recorded {
            if let Some(b) = readback {
                // SAFETY: nothing of this frame may be in flight once the device is idle.
                let _ = unsafe { d.device_wait_idle() };
                let _ = ctx.destroy_buffer(b);
            }
            return Err(e);
        }
        slot.pending = true;
        self.targets_used = true;
        self.frame += 1;
        let waits = [sc.rendered[image_index as usize]];
        let swapchains = [sc.raw];
        let indices = [image_index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: the image was acquired and its frame submitted, signalling `waits`.
        let presented = unsafe { host.swapchain_fn.queue_present(host.queue, &info) };
        let now = Instant::now();
        if let Some(t) = self.last_present.replace(now) {
            self.present_ms.push((now - t).as_secs_f64() * 1e3);
        }
        let shot = match readback {
            Some(b) => {
                // SAFETY: the slot's fence covers the copy.
                let waited = unsafe { d.wait_for_fences(&[slot.fence], true, u64::MAX) }
                    .map_err(vk_err("vkWaitForFences"));
                let pixels = waited.and_then(|()| Ok(rgb(b.read()?, extent, sc.format)));
                ctx.destroy_buffer(b)?;
                Some(pixels?)
            }
            None => None,
        };
        let drawn = match presented {
            Ok(false) if !suboptimal => Drawn::Presented,
            Ok(_) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Drawn::Stale,
            Err(e) => return Err(vk_err("vkQueuePresentKHR")(e)),
        };
        Ok((drawn, shot))
    }

    /// Frees everything (the device is made idle first).
    pub fn destroy(&mut self, host: &ViewHost, ctx: &Context) {
        let d = &host.device;
        // SAFETY: after the wait nothing below is in use; each handle was made here (or null).
        unsafe {
            let _ = d.device_wait_idle();
            if let Some(mut s) = self.swapchain.take() {
                s.destroy(host);
            }
            let _ = self.destroy_targets(ctx);
            for s in self.slots.drain(..) {
                d.destroy_fence(s.fence, None);
                d.destroy_semaphore(s.acquired, None);
                d.destroy_query_pool(s.queries, None);
            }
            let t = &mut self.tonemap;
            d.destroy_pipeline(t.pipeline, None);
            d.destroy_pipeline_layout(t.layout, None);
            d.destroy_descriptor_set_layout(t.set_layout, None);
            d.destroy_sampler(t.sampler, None);
            ctx.destroy_descriptor_pool(t.pool);
            t.pool = vk::DescriptorPool::null();
            d.destroy_command_pool(self.pool, None);
            self.pool = vk::CommandPool::null();
        }
    }
}

/// The copied swapchain pixels as RGB8 (BGRA formats swapped).
fn rgb(raw: &[u8], extent: vk::Extent2D, format: vk::Format) -> image::RgbImage {
    let bgr = matches!(
        format,
        vk::Format::B8G8R8A8_SRGB | vk::Format::B8G8R8A8_UNORM
    );
    let px: Vec<u8> = raw
        .chunks_exact(4)
        .flat_map(|p| {
            if bgr {
                [p[2], p[1], p[0]]
            } else {
                [p[0], p[1], p[2]]
            }
        })
        .collect();
    image::RgbImage::from_raw(extent.width, extent.height, px)
        .unwrap_or_else(|| image::RgbImage::new(extent.width, extent.height))
}
