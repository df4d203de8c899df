//! Reading the transfer texture array back into a [`Transfer`], a few shells at a time.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::{destroyed, GpuBake};
use crate::error::Result;
use crate::gpu::memory::BufferDesc;
use crate::gpu::Context;
use crate::transfer::Transfer;

/// The most bytes [`GpuBake::read_back`] copies per submission (whole shells; at least one).
pub const READBACK_BYTES: u64 = 1 << 20;

impl GpuBake {
    /// Copies the texture array back into a [`Transfer`], a group of whole shells at a time
    /// through one host-visible buffer of at most [`READBACK_BYTES`] (one shell's layers if
    /// those are larger), each group its own submission. The image must be in
    /// `TRANSFER_SRC_OPTIMAL` after `record_finish(…, Access::TransferRead)`.
    pub fn read_back(&self, ctx: &Context) -> Result<Transfer> {
        let image = self.image.as_ref().ok_or_else(destroyed)?;
        let layout = self.layout;
        let (w, h, k, shells) = (layout.width, layout.height, layout.coeffs, layout.shells);
        let lps = layout.layers_per_shell();
        let shell_bytes = (w * h * lps) as u64 * layout.texel_bytes();
        let group = (READBACK_BYTES / shell_bytes.max(1)).clamp(1, shells.max(1) as u64) as usize;
        let readback = ctx.create_buffer(&BufferDesc {
            name: "furprt bake readback",
            size: group as u64 * shell_bytes,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?;
        let mut t = Transfer {
            width: w,
            height: h,
            shells,
            bands: self.bands,
            data: vec![0.0f64; w * h * shells * k],
        };
        let mut copy_group = |first: usize| -> Result<()> {
            let count = group.min(shells - first);
            ctx.submit_and_wait("furprt bake readback", |cmd| {
                let mut region = image.whole_copy();
                region.image_subresource.base_array_layer = (first * lps) as u32;
                region.image_subresource.layer_count = (count * lps) as u32;
                // SAFETY: both objects are alive; the image is in TRANSFER_SRC_OPTIMAL by
                // contract, and the region's layers fit the buffer (`group` shells at most).
                unsafe {
                    crate::gpu::memory::record_image_to_host(
                        &ctx.device,
                        cmd,
                        image,
                        region,
                        &readback,
                    )
                };
                Ok(())
            })?;
            let plane = w * h;
            let out = &mut t.data[first * plane * k..(first + count) * plane * k];
            layout.unpack_shells(readback.read()?, out);
            Ok(())
        };
        let copied = (0..shells).step_by(group).try_for_each(&mut copy_group);
        let freed = ctx.destroy_buffer(readback);
        copied?;
        freed?;
        Ok(t)
    }
}
