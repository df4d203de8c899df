//! The exact order's per-pixel fragment lists (`shaders/include/oit.glsl`): the heads (one per
//! pixel), the nodes, the counters the host reads back, their descriptor set (set 1 of the
//! mesh pipeline layout) and the resolve pipeline (`fullscreen.vert`, `oit_resolve.frag`).
//!
//! Per frame: [`ExactLists::record_clear`] (outside rendering, before the draws) empties the
//! lists; the shells and fins append to them; [`ExactLists::record_barrier`] (outside
//! rendering) makes the appends visible to the resolve, which draws one triangle over the
//! frame inside a second rendering of the colour target. The lists are shared by every frame
//! slot: the clear's barrier orders it after the previous frame's resolve on the queue.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::order::{ExactDesc, EXACT_NODE_BYTES};
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::graphics::{DepthConvention, GraphicsPipelineDesc, TargetDesc};
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::{shaders, Context};

/// `OitCounts` in `oit.glsl`: seven `uint`, padded to eight.
const COUNTS_BYTES: u64 = 32;

/// The node buffers (`OIT_BUFFERS` in `oit.glsl`), each within `maxStorageBufferRange`.
pub const OIT_BUFFERS: usize = 8;

/// The most fragments the resolve sorts per pixel (`OIT_MAX` in `oit.glsl`).
pub const OIT_MAX: u32 = 256;

/// What the last exact frame's lists held ([`super::MeshRenderer::exact_counts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExactCounts {
    /// Fragments appended (including those dropped).
    pub fragments: u64,
    /// Fragments dropped for want of nodes.
    pub overflow: u32,
    /// Pixels whose list was longer than the resolve sorts ([`OIT_MAX`]).
    pub deep: u32,
    /// Nodes the lists hold.
    pub capacity: u64,
}

impl ExactCounts {
    /// An error naming the setting to raise where the frame lost fragments, else `Ok`.
    pub fn check(&self, per_pixel: u32) -> Result<()> {
        if self.overflow > 0 {
            return Err(Error::Argument {
                field: "render.exact_fragments",
                value: format!(
                    "{per_pixel} per pixel ({} nodes) for a frame of {} fragments",
                    self.capacity, self.fragments
                ),
                allowed: format!(
                    "at least {} per pixel for this frame",
                    (self.fragments * per_pixel as u64).div_ceil(self.capacity)
                ),
            });
        }
        if self.deep > 0 {
            return Err(Error::Argument {
                field: "the exact order's fragments per pixel",
                value: format!("{} pixels with more than {OIT_MAX}", self.deep),
                allowed: format!("at most {OIT_MAX} in any pixel (fewer shells or layers)"),
            });
        }
        Ok(())
    }
}

pub(super) struct ExactLists {
    heads: Option<Buffer>,
    nodes: Vec<Buffer>,
    counts: Option<Buffer>,
    pub(super) set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub(super) set: vk::DescriptorSet,
    pub(super) resolve: vk::Pipeline,
    pub(super) desc: ExactDesc,
    capacity: u64,
    /// log2 of the nodes per buffer.
    shift: u32,
    far_low: bool,
}

impl ExactLists {
    /// The buffers and the set (the resolve pipeline comes once the layout exists:
    /// [`ExactLists::create_resolve`]). Refuses a device without fragment stores, or lists
    /// past the device's storage range.
    pub(super) fn new(ctx: &Context, desc: ExactDesc, target: &TargetDesc) -> Result<ExactLists> {
        if !ctx.fragment_stores_and_atomics {
            return Err(Error::DeviceLimit {
                field: "render.order".into(),
                what: "the exact order's per-pixel lists (fragment stores and atomics)".into(),
                needed: 1,
                limit: "fragmentStoresAndAtomics",
                max: 0,
            });
        }
        if target.samples != vk::SampleCountFlags::TYPE_1 {
            return Err(Error::Argument {
                field: "render.order",
                value: format!("exact with {} samples", target.samples.as_raw()),
                allowed: "exact on a single-sampled target (`--msaa 1`, `TargetDesc::samples` 1)"
                    .into(),
            });
        }
        if desc.max_pixels == 0 || desc.fragments_per_pixel == 0 {
            return Err(Error::Argument {
                field: "ExactDesc",
                value: format!("{desc:?}"),
                allowed: "at least one pixel and one fragment per pixel".into(),
            });
        }
        let capacity = desc.max_pixels as u64 * desc.fragments_per_pixel as u64;
        // Nodes per buffer: the largest power of two within the device's storage range.
        let range = ctx.limits().max_storage_buffer_range as u64;
        let shift = (range / EXACT_NODE_BYTES).max(1).ilog2().min(31);
        let per_buffer = 1u64 << shift;
        // Node indices are 32-bit, the end marker excluded.
        let max = (OIT_BUFFERS as u64 * per_buffer).min(u32::MAX as u64);
        if capacity > max {
            return Err(Error::DeviceLimit {
                field: "render.exact_fragments".into(),
                what: format!(
                    "{} pixels × {} fragments ({EXACT_NODE_BYTES} bytes each, in at most \
                     {OIT_BUFFERS} buffers)",
                    desc.max_pixels, desc.fragments_per_pixel
                ),
                needed: capacity * EXACT_NODE_BYTES,
                limit: "maxStorageBufferRange × 8",
                max: max * EXACT_NODE_BYTES,
            });
        }
        let mut lists = ExactLists {
            heads: None,
            nodes: vec![],
            counts: None,
            set_layout: vk::DescriptorSetLayout::null(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            resolve: vk::Pipeline::null(),
            desc,
            capacity,
            shift,
            far_low: target.depth == DepthConvention::Reverse,
        };
        match lists.create(ctx, per_buffer) {
            Ok(()) => Ok(lists),
            Err(e) => {
                let _ = lists.destroy(ctx);
                Err(e)
            }
        }
    }

    fn create(&mut self, ctx: &Context, per_buffer: u64) -> Result<()> {
        use vk::BufferUsageFlags as U;
        let storage = U::STORAGE_BUFFER | U::TRANSFER_DST;
        let heads = self.heads.insert(ctx.create_buffer(&BufferDesc {
            name: "furprt exact order list heads",
            size: self.desc.max_pixels as u64 * 4,
            usage: storage,
            location: MemoryLocation::GpuOnly,
        })?);
        let heads = heads.raw;
        let counts = self.counts.insert(ctx.create_buffer(&BufferDesc {
            name: "furprt exact order counts",
            size: COUNTS_BYTES,
            usage: storage,
            location: MemoryLocation::GpuToCpu,
        })?);
        let counts = counts.raw;
        let mut left = self.capacity;
        while left > 0 {
            let n = left.min(per_buffer);
            self.nodes.push(ctx.create_buffer(&BufferDesc {
                name: "furprt exact order list nodes",
                size: n * EXACT_NODE_BYTES,
                usage: U::STORAGE_BUFFER,
                location: MemoryLocation::GpuOnly,
            })?);
            left -= n;
        }
        use vk::DescriptorType as T;
        let f = vk::ShaderStageFlags::FRAGMENT;
        let bindings = 2 + OIT_BUFFERS;
        self.set_layout = ctx.create_set_layout(
            "furprt exact order lists set layout",
            &vec![(T::STORAGE_BUFFER, f); bindings],
        )?;
        self.pool = ctx.create_descriptor_pool(
            "furprt exact order descriptors",
            1,
            &[(T::STORAGE_BUFFER, bindings as u32)],
        )?;
        self.set = ctx.allocate_descriptor_sets(self.pool, &[self.set_layout])?[0];
        ctx.name(self.set, "furprt exact order lists set");
        // The node buffers past those made alias the first: no index reaches them.
        let first = self.nodes.first().map_or(heads, |b| b.raw);
        let buffers: Vec<_> = [heads, counts]
            .into_iter()
            .chain((0..OIT_BUFFERS).map(|k| self.nodes.get(k).map_or(first, |b| b.raw)))
            .collect();
        let infos: Vec<_> = buffers
            .iter()
            .map(|b| crate::gpu::descriptors::whole_buffer(*b))
            .collect();
        let writes: Vec<_> = infos
            .iter()
            .enumerate()
            .map(|(b, i)| {
                crate::gpu::descriptors::write(self.set, b as u32, T::STORAGE_BUFFER).buffer_info(i)
            })
            .collect();
        // SAFETY: the set was just allocated and is in use by nothing.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// The resolve pipeline in `layout` (whose set 1 is [`ExactLists::set_layout`]), blending
    /// into `target`'s colour format, single-sampled, without depth.
    pub(super) fn create_resolve(
        &mut self,
        ctx: &Context,
        target: &TargetDesc,
        layout: vk::PipelineLayout,
    ) -> Result<()> {
        let target = TargetDesc {
            depth_format: vk::Format::UNDEFINED,
            samples: vk::SampleCountFlags::TYPE_1,
            alpha_to_coverage: false,
            ..*target
        };
        self.resolve = ctx.create_graphics_pipeline(&GraphicsPipelineDesc {
            name: "furprt exact order resolve",
            vert: shaders::FULLSCREEN_VERT,
            frag: shaders::OIT_RESOLVE,
            specialization: &[],
            vertex_bindings: &[],
            vertex_attributes: &[],
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            cull: vk::CullModeFlags::NONE,
            blended: true,
            target,
            layout,
        })?;
        Ok(())
    }

    /// Empties the lists for a frame of `extent` (outside rendering, before the draws).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; the buffers are alive.
    pub(super) unsafe fn record_clear(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
    ) -> Result<()> {
        let (Some(heads), Some(counts)) = (&self.heads, &self.counts) else {
            return Err(super::destroyed());
        };
        let pixels = extent.width as u64 * extent.height as u64;
        if pixels > self.desc.max_pixels as u64 {
            return Err(Error::Argument {
                field: "record_prepare extent",
                value: format!("{}×{}", extent.width, extent.height),
                allowed: format!(
                    "at most {} pixels (ExactDesc::max_pixels)",
                    self.desc.max_pixels
                ),
            });
        }
        let header: [u32; 8] = [
            0,
            0,
            0,
            extent.width,
            self.capacity.min(u32::MAX as u64) as u32,
            u32::from(self.far_low),
            self.shift,
            0,
        ];
        let d = &ctx.device;
        let buffers = |from, to| [heads.raw, counts.raw].map(|b| barrier::buffer(b, from, to));
        unsafe {
            // The previous frame's appends, resolve and host read are done with them.
            barrier::record(
                d,
                cmd,
                &buffers(Access::FragmentStorage, Access::TransferWrite),
                &[],
            );
            d.cmd_fill_buffer(cmd, heads.raw, 0, pixels.max(1) * 4, u32::MAX);
            d.cmd_update_buffer(cmd, counts.raw, 0, bytemuck::bytes_of(&header));
            barrier::record(
                d,
                cmd,
                &buffers(Access::TransferWrite, Access::FragmentStorage),
                &[],
            );
        }
        Ok(())
    }

    /// Makes the draws' appends visible to the resolve (outside rendering, after the draws).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering.
    pub(super) unsafe fn record_barrier(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        let bufs: Vec<_> = [&self.heads, &self.counts]
            .into_iter()
            .flatten()
            .chain(&self.nodes)
            .map(|b| barrier::buffer(b.raw, Access::FragmentStorage, Access::FragmentStorage))
            .collect();
        unsafe { barrier::record(&ctx.device, cmd, &bufs, &[]) };
    }

    /// Makes the resolve's counts visible to the host (outside rendering, after the resolve).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering.
    pub(super) unsafe fn record_host_read(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        if let Some(c) = &self.counts {
            let b = [barrier::buffer(
                c.raw,
                Access::FragmentStorage,
                Access::HostRead,
            )];
            unsafe { barrier::record(&ctx.device, cmd, &b, &[]) };
        }
    }

    /// The counters of the last frame whose submission completed.
    pub(super) fn counts(&self) -> Result<ExactCounts> {
        let c = self.counts.as_ref().ok_or_else(super::destroyed)?;
        let raw = c.read()?;
        let word = |i: usize| {
            u32::from_le_bytes([raw[4 * i], raw[4 * i + 1], raw[4 * i + 2], raw[4 * i + 3]])
        };
        Ok(ExactCounts {
            fragments: word(0) as u64,
            overflow: word(1),
            deep: word(2),
            capacity: self.capacity,
        })
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        for b in [self.heads.take(), self.counts.take()]
            .into_iter()
            .flatten()
            .chain(self.nodes.drain(..))
        {
            result = result.and(ctx.destroy_buffer(b));
        }
        // SAFETY: created here (or null); the GPU is done with them.
        unsafe {
            ctx.device.destroy_pipeline(self.resolve, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
        self.resolve = vk::Pipeline::null();
        self.set_layout = vk::DescriptorSetLayout::null();
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        result
    }
}
