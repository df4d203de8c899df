//! Buffers and images with their allocations. Every allocation carries a name (the same
//! name is the object's debug name), and every object is destroyed explicitly by the owner
//! that created it ([`Context::destroy_buffer`], [`Context::destroy_image`]).
//!
//! # Dedicated memory
//! Images, and buffers of at least [`DEDICATED_BUFFER_BYTES`], get a `VkDeviceMemory` of their
//! own; smaller buffers share gpu-allocator's blocks. Destroying a dedicated object frees its
//! memory at once, where a sub-allocation only returns its range to a block that stays
//! allocated (and, on lavapipe, whose touched pages stay resident in the process). This is
//! what lets a bake free its working buffers before it reads the transfer back, and keeps the
//! bake's peak memory near its own data (`furprt bench`'s `peak_rss_mib`). It also follows
//! what drivers prefer for large resources; a bake makes about a dozen such allocations, far
//! below `maxMemoryAllocationCount` (4096 at least).

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::Context;
use crate::error::{Error, Result};

/// Creation parameters of a [`Buffer`].
#[derive(Clone, Debug)]
pub struct BufferDesc<'a> {
    pub name: &'a str,
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub location: MemoryLocation,
}

pub struct Buffer {
    pub raw: vk::Buffer,
    pub allocation: Option<Allocation>,
    pub size: u64,
    pub name: String,
}

/// Creation parameters of a 2D-array [`Image`] (one mip level, one sample).
#[derive(Clone, Debug)]
pub struct ImageDesc<'a> {
    pub name: &'a str,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    /// Mip levels, 1 ..= `1 + log2(max(width, height))` (level `i` is `max(1, size >> i)`).
    pub levels: u32,
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
    /// `COLOR`, or `DEPTH` for depth formats.
    pub aspect: vk::ImageAspectFlags,
    /// Samples per texel (`TYPE_1` but for multisampled attachments).
    pub samples: vk::SampleCountFlags,
}

pub struct Image {
    pub raw: vk::Image,
    /// A `TYPE_2D_ARRAY` view over every layer and level.
    pub view: vk::ImageView,
    pub allocation: Option<Allocation>,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    /// Mip levels ([`ImageDesc::levels`]).
    pub levels: u32,
    pub format: vk::Format,
    pub name: String,
}

/// Buffers of at least this many bytes get a dedicated allocation (see the module note).
pub const DEDICATED_BUFFER_BYTES: u64 = 1 << 20;

fn alloc_error(name: &str, e: impl std::fmt::Display) -> Error {
    Error::Allocation {
        name: name.into(),
        message: e.to_string(),
    }
}

impl Context {
    fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        scheme: AllocationScheme,
    ) -> Result<Allocation> {
        self.with_allocator(|a| {
            a.allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: scheme,
            })
        })?
        .map_err(|e| alloc_error(name, e))
    }

    pub fn create_buffer(&self, desc: &BufferDesc<'_>) -> Result<Buffer> {
        let d = &self.device;
        let info = vk::BufferCreateInfo::default()
            .size(desc.size.max(4))
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: a valid create info for this device.
        let raw = unsafe { d.create_buffer(&info, None) }.map_err(Error::vk("vkCreateBuffer"))?;
        let req = unsafe { d.get_buffer_memory_requirements(raw) };
        let scheme = if desc.size >= DEDICATED_BUFFER_BYTES {
            AllocationScheme::DedicatedBuffer(raw)
        } else {
            AllocationScheme::GpuAllocatorManaged
        };
        let allocation = match self.allocate(desc.name, req, desc.location, true, scheme) {
            Ok(a) => a,
            Err(e) => {
                unsafe { d.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: the allocation was made for this buffer's requirements.
        if let Err(e) =
            unsafe { d.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }
        {
            let _ = self.with_allocator(|a| a.free(allocation));
            unsafe { d.destroy_buffer(raw, None) };
            return Err(Error::vk("vkBindBufferMemory")(e));
        }
        self.name(raw, desc.name);
        Ok(Buffer {
            raw,
            allocation: Some(allocation),
            size: desc.size,
            name: desc.name.into(),
        })
    }

    /// A host-visible buffer of `usage` holding exactly `bytes` (staging and small inputs).
    pub fn create_upload(
        &self,
        name: &str,
        usage: vk::BufferUsageFlags,
        bytes: &[u8],
    ) -> Result<Buffer> {
        let mut buffer = self.create_buffer(&BufferDesc {
            name,
            size: bytes.len() as u64,
            usage,
            location: MemoryLocation::CpuToGpu,
        })?;
        match buffer.write(0, bytes) {
            Ok(()) => Ok(buffer),
            Err(e) => {
                let _ = self.destroy_buffer(buffer);
                Err(e)
            }
        }
    }

    pub fn destroy_buffer(&self, mut buffer: Buffer) -> Result<()> {
        let freed = match buffer.allocation.take() {
            Some(a) => self
                .with_allocator(|al| al.free(a))?
                .map_err(|e| alloc_error(&buffer.name, e)),
            None => Ok(()),
        };
        // SAFETY: the buffer was created by this context and is no longer in use.
        unsafe { self.device.destroy_buffer(buffer.raw, None) };
        freed
    }

    /// A texel view of the whole of `buffer` (which needs a texel-buffer usage), named `name`.
    /// The caller destroys it with [`Context::destroy_texel_view`] before the buffer.
    pub fn create_texel_view(
        &self,
        buffer: &Buffer,
        format: vk::Format,
        name: &str,
    ) -> Result<vk::BufferView> {
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(format)
            .offset(0)
            .range(vk::WHOLE_SIZE);
        // SAFETY: valid create info for a live buffer of this device.
        let view = unsafe { self.device.create_buffer_view(&info, None) }
            .map_err(Error::vk("vkCreateBufferView"))?;
        self.name(view, name);
        Ok(view)
    }

    /// Destroys a view made by [`Context::create_texel_view`] (a null handle is ignored).
    pub fn destroy_texel_view(&self, view: vk::BufferView) {
        if view != vk::BufferView::null() {
            // SAFETY: created by this context; the caller's GPU work with it is done.
            unsafe { self.device.destroy_buffer_view(view, None) };
        }
    }

    pub fn create_image(&self, desc: &ImageDesc<'_>) -> Result<Image> {
        let d = &self.device;
        let most = full_levels(desc.width, desc.height);
        if desc.levels == 0 || desc.levels > most {
            return Err(Error::Argument {
                field: "ImageDesc::levels",
                value: format!(
                    "{} for {}×{} ({})",
                    desc.levels, desc.width, desc.height, desc.name
                ),
                allowed: format!("1 ..= {most}"),
            });
        }
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.width,
                height: desc.height,
                depth: 1,
            })
            .mip_levels(desc.levels)
            .array_layers(desc.layers)
            .samples(desc.samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: a valid create info; sizes were checked against the device limits by callers.
        let raw = unsafe { d.create_image(&info, None) }.map_err(Error::vk("vkCreateImage"))?;
        let req = unsafe { d.get_image_memory_requirements(raw) };
        // `Quirks::dedicated_images`: images get their own VkDeviceMemory.
        let scheme = if self.quirks.dedicated_images {
            AllocationScheme::DedicatedImage(raw)
        } else {
            AllocationScheme::GpuAllocatorManaged
        };
        let allocation = match self.allocate(desc.name, req, MemoryLocation::GpuOnly, false, scheme)
        {
            Ok(a) => a,
            Err(e) => {
                unsafe { d.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let cleanup = |allocation: Allocation| {
            let _ = self.with_allocator(|a| a.free(allocation));
            unsafe { d.destroy_image(raw, None) };
        };
        if let Err(e) =
            unsafe { d.bind_image_memory(raw, allocation.memory(), allocation.offset()) }
        {
            cleanup(allocation);
            return Err(Error::vk("vkBindImageMemory")(e));
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(
                if desc.layers == 1 && desc.aspect != vk::ImageAspectFlags::COLOR {
                    vk::ImageViewType::TYPE_2D
                } else {
                    vk::ImageViewType::TYPE_2D_ARRAY
                },
            )
            .format(desc.format)
            .subresource_range(
                vk::ImageSubresourceRange::default()
                    .aspect_mask(desc.aspect)
                    .level_count(desc.levels)
                    .layer_count(desc.layers),
            );
        let view = match unsafe { d.create_image_view(&view_info, None) } {
            Ok(v) => v,
            Err(e) => {
                cleanup(allocation);
                return Err(Error::vk("vkCreateImageView")(e));
            }
        };
        self.name(raw, desc.name);
        self.name(view, desc.name);
        Ok(Image {
            raw,
            view,
            allocation: Some(allocation),
            width: desc.width,
            height: desc.height,
            layers: desc.layers,
            levels: desc.levels,
            format: desc.format,
            name: desc.name.into(),
        })
    }

    /// A view of level `level` alone of `image`, all its layers (what a storage image
    /// descriptor needs of an image with a mip chain). The caller destroys it
    /// ([`Context::destroy_view`]) before the image.
    pub fn create_level_view(&self, image: &Image, level: u32) -> Result<vk::ImageView> {
        let info = vk::ImageViewCreateInfo::default()
            .image(image.raw)
            .view_type(vk::ImageViewType::TYPE_2D_ARRAY)
            .format(image.format)
            .subresource_range(
                vk::ImageSubresourceRange::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .base_mip_level(level)
                    .level_count(1)
                    .layer_count(image.layers),
            );
        // SAFETY: a valid create info for an image of this device.
        let view = unsafe { self.device.create_image_view(&info, None) }
            .map_err(Error::vk("vkCreateImageView"))?;
        self.name(view, &format!("{} level {level}", image.name));
        Ok(view)
    }

    /// Destroys a view made by [`Context::create_level_view`] (null: nothing).
    pub fn destroy_view(&self, view: vk::ImageView) {
        // SAFETY: created by this context; the caller's GPU work with it is done.
        unsafe { self.device.destroy_image_view(view, None) };
    }

    /// Refuses `format` for a mip chain built on the GPU ([`record_mip_chain`]): it needs
    /// blits from and to it with a linear filter, on optimal tiling.
    pub fn check_mip_format(&self, field: &'static str, format: vk::Format) -> Result<()> {
        use vk::FormatFeatureFlags as F;
        let need = F::BLIT_SRC | F::BLIT_DST | F::SAMPLED_IMAGE_FILTER_LINEAR;
        // SAFETY: a plain query of this context's physical device.
        let have = unsafe {
            self.instance
                .get_physical_device_format_properties(self.physical_device, format)
        }
        .optimal_tiling_features;
        if !have.contains(need) {
            return Err(Error::Unsupported {
                device: self.device_name.clone(),
                missing: vec![format!(
                    "{field}: blits with a linear filter of {format:?} (a mip chain built each \
                     frame)"
                )],
            });
        }
        Ok(())
    }

    pub fn destroy_image(&self, mut image: Image) -> Result<()> {
        // SAFETY: created by this context and no longer in use.
        unsafe { self.device.destroy_image_view(image.view, None) };
        let freed = match image.allocation.take() {
            Some(a) => self
                .with_allocator(|al| al.free(a))?
                .map_err(|e| alloc_error(&image.name, e)),
            None => Ok(()),
        };
        unsafe { self.device.destroy_image(image.raw, None) };
        freed
    }
}

impl Image {
    /// Level `level`'s width and height.
    pub fn level_size(&self, level: u32) -> [u32; 2] {
        [(self.width >> level).max(1), (self.height >> level).max(1)]
    }

    /// Buffer ↔ image copies of every level, each of every layer tightly packed (layer-major,
    /// then rows), the levels one after another from offset 0, each starting where the one
    /// before ends; `texel_bytes` is the format's size of a texel.
    pub fn level_copies(&self, texel_bytes: u64) -> Vec<vk::BufferImageCopy> {
        let mut offset = 0;
        (0..self.levels)
            .map(|level| {
                let [w, h] = self.level_size(level);
                let region = vk::BufferImageCopy::default()
                    .buffer_offset(offset)
                    .image_subresource(
                        vk::ImageSubresourceLayers::default()
                            .aspect_mask(vk::ImageAspectFlags::COLOR)
                            .mip_level(level)
                            .layer_count(self.layers),
                    )
                    .image_extent(vk::Extent3D {
                        width: w,
                        height: h,
                        depth: 1,
                    });
                offset += w as u64 * h as u64 * self.layers as u64 * texel_bytes;
                region
            })
            .collect()
    }

    /// A buffer ↔ image copy of every layer of level 0, tightly packed (layer-major, then
    /// rows).
    pub fn whole_copy(&self) -> vk::BufferImageCopy {
        vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .layer_count(self.layers),
            )
            .image_extent(vk::Extent3D {
                width: self.width,
                height: self.height,
                depth: 1,
            })
    }
}

/// The levels of a whole mip chain of a `width × height` image, down to 1×1
/// (`1 + floor(log2(max(width, height)))`, the most [`ImageDesc::levels`] allows).
pub fn full_levels(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// Records the upload of `src` into every layer of `dst`'s level 0 (a mip chain:
/// [`record_levels_to_image`]): `dst` goes from nothing (contents discarded) to
/// `TRANSFER_DST_OPTIMAL` and is written by the copy. The caller records the
/// barrier from `Access::TransferWrite` to the image's next use.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a render pass.
/// * `src` holds at least `dst`'s tightly packed size and both are alive until `cmd` completes.
pub unsafe fn record_buffer_to_image(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    dst: &Image,
) {
    // SAFETY: the caller's contract.
    unsafe { record_copies_to_image(device, cmd, src, dst, &[dst.whole_copy()]) }
}

/// Records the upload of a whole mip chain, `src` holding the levels as
/// [`Image::level_copies`] lays them out (`texel_bytes` a texel): as
/// [`record_buffer_to_image`], for every level.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a render pass.
/// * `src` holds at least the chain's tightly packed size and both are alive until `cmd`
///   completes.
pub unsafe fn record_levels_to_image(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    dst: &Image,
    texel_bytes: u64,
) {
    // SAFETY: the caller's contract.
    unsafe { record_copies_to_image(device, cmd, src, dst, &dst.level_copies(texel_bytes)) }
}

/// `dst` from nothing to `TRANSFER_DST_OPTIMAL`, then `regions` copied in from `src`.
///
/// # Safety
/// As [`record_buffer_to_image`], `src` holding every region.
unsafe fn record_copies_to_image(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    dst: &Image,
    regions: &[vk::BufferImageCopy],
) {
    use super::barrier::{self, Access};
    unsafe {
        barrier::record(
            device,
            cmd,
            &[],
            &[barrier::image(
                dst.raw,
                Access::Nothing,
                Access::TransferWrite,
            )],
        );
        device.cmd_copy_buffer_to_image(
            cmd,
            src.raw,
            dst.raw,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            regions,
        );
    }
}

/// Records the rebuild of levels `1 ..` of `image` from its level 0, each the linear-filtered
/// halving of the level above (for even sizes the mean of each 2×2 block: a box filter):
/// level 0 goes from `prev.0` (its last write) to a blit source, the other levels from
/// `prev.1` (their last use; their contents are discarded) to blit destinations, each level is
/// written then read in turn, and every level ends in `next`. One level: only the
/// `prev.0 → next` barrier.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a render pass.
/// * `image` was made with `TRANSFER_SRC | TRANSFER_DST` usage in a format that
///   [`Context::check_mip_format`] accepts, is alive until `cmd` completes, and its levels
///   above 0 may be discarded.
pub unsafe fn record_mip_chain(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    image: &Image,
    (prev, rest): (super::barrier::Access, super::barrier::Access),
    next: super::barrier::Access,
) {
    use super::barrier::{self, Access};
    let raw = image.raw;
    if image.levels == 1 {
        let b = barrier::image_levels(raw, prev, next, 0, 1);
        unsafe { barrier::record(device, cmd, &[], &[b]) };
        return;
    }
    let layers = |level| {
        vk::ImageSubresourceLayers::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .mip_level(level)
            .layer_count(image.layers)
    };
    let corner = |[w, h]: [u32; 2]| vk::Offset3D {
        x: w as i32,
        y: h as i32,
        z: 1,
    };
    let n = image.levels;
    // SAFETY: the caller's contract; each blit reads a level made a source and writes one
    // made a destination by the barrier before it.
    unsafe {
        barrier::record(
            device,
            cmd,
            &[],
            &[
                barrier::image_levels(raw, prev, Access::TransferRead, 0, 1),
                barrier::image_levels(raw, rest, Access::TransferWrite, 1, n - 1),
            ],
        );
        for level in 1..n {
            let blit = vk::ImageBlit::default()
                .src_subresource(layers(level - 1))
                .src_offsets([vk::Offset3D::default(), corner(image.level_size(level - 1))])
                .dst_subresource(layers(level))
                .dst_offsets([vk::Offset3D::default(), corner(image.level_size(level))]);
            device.cmd_blit_image(
                cmd,
                raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[blit],
                vk::Filter::LINEAR,
            );
            let done =
                barrier::image_levels(raw, Access::TransferWrite, Access::TransferRead, level, 1);
            barrier::record(device, cmd, &[], &[done]);
        }
        barrier::record(
            device,
            cmd,
            &[],
            &[barrier::image_levels(raw, Access::TransferRead, next, 0, n)],
        );
    }
}

/// Records the copy of `region` of `src` (in `TRANSFER_SRC_OPTIMAL`) into `dst`, then the
/// barrier that makes the copy visible to host reads (after the submission's fence).
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a render pass.
/// * `src` is in `TRANSFER_SRC_OPTIMAL` when the copy runs, `region` lies inside it and fits
///   `dst` tightly packed, and both are alive until `cmd` completes.
pub unsafe fn record_image_to_host(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: &Image,
    region: vk::BufferImageCopy,
    dst: &Buffer,
) {
    use super::barrier::{self, Access};
    unsafe {
        device.cmd_copy_image_to_buffer(
            cmd,
            src.raw,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            dst.raw,
            &[region],
        );
        barrier::record(
            device,
            cmd,
            &[barrier::buffer(
                dst.raw,
                Access::TransferWrite,
                Access::HostRead,
            )],
            &[],
        );
    }
}

impl Context {
    /// The first `size` bytes of `src`, a storage buffer whose shader writes were made
    /// visible to storage reads (`Access::StorageRead`), copied to the host in a submission
    /// of its own and waited for: for tests and tools. `src` needs `TRANSFER_SRC` usage.
    pub fn read_storage_buffer(&self, name: &str, src: vk::Buffer, size: u64) -> Result<Vec<u8>> {
        use super::barrier::{self, Access};
        let readback = self.create_buffer(&BufferDesc {
            name,
            size: size.max(4),
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?;
        let copied = self.submit_and_wait(name, |cmd| {
            let d = &self.device;
            // SAFETY: a fresh command buffer; both buffers live until the wait ends.
            unsafe {
                let read = [barrier::buffer(
                    src,
                    Access::StorageRead,
                    Access::TransferRead,
                )];
                barrier::record(d, cmd, &read, &[]);
                let whole = [vk::BufferCopy::default().size(size.max(4))];
                d.cmd_copy_buffer(cmd, src, readback.raw, &whole);
                let host = [barrier::buffer(
                    readback.raw,
                    Access::TransferWrite,
                    Access::HostRead,
                )];
                barrier::record(d, cmd, &host, &[]);
            }
            Ok(())
        });
        let bytes = copied.and_then(|()| Ok(readback.read()?[..size as usize].to_vec()));
        let freed = self.destroy_buffer(readback);
        let bytes = bytes?;
        freed?;
        Ok(bytes)
    }
}

impl Buffer {
    /// Copies `bytes` into a host-visible buffer at `offset`.
    pub fn write(&mut self, offset: usize, bytes: &[u8]) -> Result<()> {
        let name = self.name.clone();
        let slice = self
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| alloc_error(&name, "the buffer is not host-visible"))?;
        let end = offset
            .checked_add(bytes.len())
            .filter(|e| *e <= slice.len());
        match end {
            Some(end) => {
                slice[offset..end].copy_from_slice(bytes);
                Ok(())
            }
            None => Err(alloc_error(
                &name,
                format!(
                    "write of {} bytes at {offset} overruns the buffer",
                    bytes.len()
                ),
            )),
        }
    }

    /// The mapped contents of a host-visible buffer.
    pub fn read(&self) -> Result<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| alloc_error(&self.name, "the buffer is not host-visible"))
    }
}
