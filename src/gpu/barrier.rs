//! Barriers as (previous access → next access) pairs, behind one helper (after kajiya's
//! `vk_sync`). An [`Access`] names how a resource was or will be used; [`Access::info`] maps
//! it to the synchronization2 stage, access mask and image layout in one place.

use ash::vk;

/// How a resource is used on one side of a barrier.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Not used before (contents may be discarded; images start `UNDEFINED`).
    Nothing,
    /// Written by a copy or fill (`ALL_TRANSFER`: validation counts fills as COPY).
    TransferWrite,
    /// Read by a copy.
    TransferRead,
    /// Read by a compute shader as a storage buffer or storage image.
    ComputeRead,
    /// Written by a compute shader as a storage buffer or storage image (`GENERAL`).
    ComputeWrite,
    /// Read and written by a compute shader (an accumulator).
    ComputeReadWrite,
    /// Read by a compute shader as a uniform buffer.
    ComputeUniformRead,
    /// Read by a compute shader as a uniform texel buffer.
    ComputeTexelRead,
    /// Read by a compute shader as a uniform texel buffer and written by it as a storage
    /// buffer (the sweep's rings: one view to read, one binding to write).
    ComputeTexelReadStorageWrite,
    /// Read as a storage buffer by vertex or compute shaders.
    StorageRead,
    /// Read as vertex attributes and as a storage buffer by vertex or compute shaders (a
    /// vertex stream a compute pass rewrites every frame).
    VertexAndStorageRead,
    /// Sampled in a fragment shader (`SHADER_READ_ONLY_OPTIMAL`).
    FragmentSampled,
    /// Sampled in compute and fragment shaders (`SHADER_READ_ONLY_OPTIMAL`).
    ShaderSampled,
    /// Sampled in vertex, fragment and compute shaders (`SHADER_READ_ONLY_OPTIMAL`).
    AnyShaderSampled,
    /// Written as a colour attachment.
    ColourAttachment,
    /// Read and written as a depth attachment (tests and writes).
    DepthAttachment,
    /// Read by the host after the GPU is done.
    HostRead,
    /// Read and written as storage buffers by fragment shaders (per-pixel lists).
    FragmentStorage,
    /// Read as indirect draw parameters.
    IndirectRead,
    /// Read as an index buffer.
    IndexRead,
}

/// Stage, access mask and image layout of an [`Access`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AccessInfo {
    pub stage: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
}

impl Access {
    pub fn info(self) -> AccessInfo {
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        let (stage, access, layout) = match self {
            Access::Nothing => (S::NONE, A::NONE, L::UNDEFINED),
            Access::TransferWrite => (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
            Access::TransferRead => (S::ALL_TRANSFER, A::TRANSFER_READ, L::TRANSFER_SRC_OPTIMAL),
            Access::ComputeRead => (S::COMPUTE_SHADER, A::SHADER_STORAGE_READ, L::GENERAL),
            Access::ComputeWrite => (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, L::GENERAL),
            Access::ComputeReadWrite => (
                S::COMPUTE_SHADER,
                A::from_raw(A::SHADER_STORAGE_READ.as_raw() | A::SHADER_STORAGE_WRITE.as_raw()),
                L::GENERAL,
            ),
            Access::ComputeUniformRead => (S::COMPUTE_SHADER, A::UNIFORM_READ, L::GENERAL),
            Access::ComputeTexelRead => (S::COMPUTE_SHADER, A::SHADER_SAMPLED_READ, L::GENERAL),
            Access::ComputeTexelReadStorageWrite => (
                S::COMPUTE_SHADER,
                A::from_raw(A::SHADER_SAMPLED_READ.as_raw() | A::SHADER_STORAGE_WRITE.as_raw()),
                L::GENERAL,
            ),
            Access::StorageRead => (
                S::from_raw(S::VERTEX_SHADER.as_raw() | S::COMPUTE_SHADER.as_raw()),
                A::SHADER_STORAGE_READ,
                L::GENERAL,
            ),
            Access::VertexAndStorageRead => (
                S::from_raw(
                    S::VERTEX_ATTRIBUTE_INPUT.as_raw()
                        | S::VERTEX_SHADER.as_raw()
                        | S::COMPUTE_SHADER.as_raw(),
                ),
                A::from_raw(A::VERTEX_ATTRIBUTE_READ.as_raw() | A::SHADER_STORAGE_READ.as_raw()),
                L::GENERAL,
            ),
            Access::FragmentSampled => (
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
            ),
            Access::ShaderSampled => (
                S::from_raw(S::COMPUTE_SHADER.as_raw() | S::FRAGMENT_SHADER.as_raw()),
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
            ),
            Access::AnyShaderSampled => (
                S::from_raw(
                    S::VERTEX_SHADER.as_raw()
                        | S::COMPUTE_SHADER.as_raw()
                        | S::FRAGMENT_SHADER.as_raw(),
                ),
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
            ),
            Access::ColourAttachment => (
                S::COLOR_ATTACHMENT_OUTPUT,
                A::from_raw(A::COLOR_ATTACHMENT_WRITE.as_raw() | A::COLOR_ATTACHMENT_READ.as_raw()),
                L::COLOR_ATTACHMENT_OPTIMAL,
            ),
            Access::DepthAttachment => (
                S::from_raw(S::EARLY_FRAGMENT_TESTS.as_raw() | S::LATE_FRAGMENT_TESTS.as_raw()),
                A::from_raw(
                    A::DEPTH_STENCIL_ATTACHMENT_READ.as_raw()
                        | A::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw(),
                ),
                L::DEPTH_ATTACHMENT_OPTIMAL,
            ),
            Access::HostRead => (S::HOST, A::HOST_READ, L::GENERAL),
            Access::FragmentStorage => (
                S::FRAGMENT_SHADER,
                A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
                L::GENERAL,
            ),
            Access::IndirectRead => (S::DRAW_INDIRECT, A::INDIRECT_COMMAND_READ, L::GENERAL),
            Access::IndexRead => (S::INDEX_INPUT, A::INDEX_READ, L::GENERAL),
        };
        AccessInfo {
            stage,
            access,
            layout,
        }
    }
}

/// A buffer barrier from `prev` to `next` over the whole buffer.
pub fn buffer(raw: vk::Buffer, prev: Access, next: Access) -> vk::BufferMemoryBarrier2<'static> {
    let (p, n) = (prev.info(), next.info());
    vk::BufferMemoryBarrier2::default()
        .src_stage_mask(p.stage)
        .src_access_mask(p.access)
        .dst_stage_mask(n.stage)
        .dst_access_mask(n.access)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(raw)
        .offset(0)
        .size(vk::WHOLE_SIZE)
}

/// An image barrier (with the layout transition the accesses imply) over all colour layers.
pub fn image(raw: vk::Image, prev: Access, next: Access) -> vk::ImageMemoryBarrier2<'static> {
    image_aspect(raw, prev, next, vk::ImageAspectFlags::COLOR)
}

/// [`image`](fn@image) over the colour levels `first .. first + count` only (a mip chain
/// built level by level).
pub fn image_levels(
    raw: vk::Image,
    prev: Access,
    next: Access,
    first: u32,
    count: u32,
) -> vk::ImageMemoryBarrier2<'static> {
    let mut b = image(raw, prev, next);
    b.subresource_range.base_mip_level = first;
    b.subresource_range.level_count = count;
    b
}

/// [`image`](fn@image) for a given aspect (depth images).
pub fn image_aspect(
    raw: vk::Image,
    prev: Access,
    next: Access,
    aspect: vk::ImageAspectFlags,
) -> vk::ImageMemoryBarrier2<'static> {
    let (p, n) = (prev.info(), next.info());
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(p.stage)
        .src_access_mask(p.access)
        .dst_stage_mask(n.stage)
        .dst_access_mask(n.access)
        .old_layout(p.layout)
        .new_layout(n.layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(raw)
        .subresource_range(
            vk::ImageSubresourceRange::default()
                .aspect_mask(aspect)
                .base_mip_level(0)
                .level_count(vk::REMAINING_MIP_LEVELS)
                .base_array_layer(0)
                .layer_count(vk::REMAINING_ARRAY_LAYERS),
        )
}

/// A queue-family ownership transfer of a resource: from the family that used it last to the
/// family that uses it next (docs/embedding.md, "Async compute").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QueueTransfer {
    pub from: u32,
    pub to: u32,
}

impl QueueTransfer {
    /// Whether the families differ (equal families transfer nothing).
    pub fn transfers(self) -> bool {
        self.from != self.to
    }
}

/// The release half of `transfer` for `raw` (recorded on a queue of `transfer.from`): waits
/// for `prev`, performs the layout change to `next`'s, gives up ownership. With equal
/// families it is the whole barrier (`prev → next`), as [`image`](fn@image).
pub fn release(
    raw: vk::Image,
    prev: Access,
    next: Access,
    transfer: QueueTransfer,
) -> vk::ImageMemoryBarrier2<'static> {
    let b = image(raw, prev, next);
    if !transfer.transfers() {
        return b;
    }
    // The destination scope of a release is ignored: nothing runs after it on this queue.
    b.dst_stage_mask(vk::PipelineStageFlags2::NONE)
        .dst_access_mask(vk::AccessFlags2::NONE)
        .src_queue_family_index(transfer.from)
        .dst_queue_family_index(transfer.to)
}

/// The acquire half of `transfer` for `raw` (recorded on a queue of `transfer.to`, after a
/// semaphore the release's submission signals): the same layout change, then `next` may use
/// it. With equal families: `None`, since the release did it all.
pub fn acquire(
    raw: vk::Image,
    prev: Access,
    next: Access,
    transfer: QueueTransfer,
) -> Option<vk::ImageMemoryBarrier2<'static>> {
    transfer.transfers().then(|| {
        image(raw, prev, next)
            .src_stage_mask(vk::PipelineStageFlags2::NONE)
            .src_access_mask(vk::AccessFlags2::NONE)
            .src_queue_family_index(transfer.from)
            .dst_queue_family_index(transfer.to)
    })
}

/// Records one `vkCmdPipelineBarrier2` with the given barriers.
///
/// # Safety
/// * `cmd` must be a command buffer of `device` in the recording state.
/// * Every handle in the barriers must be a live object of `device`.
pub unsafe fn record(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    buffers: &[vk::BufferMemoryBarrier2<'_>],
    images: &[vk::ImageMemoryBarrier2<'_>],
) {
    let dep = vk::DependencyInfo::default()
        .buffer_memory_barriers(buffers)
        .image_memory_barriers(images);
    unsafe { device.cmd_pipeline_barrier2(cmd, &dep) };
}
