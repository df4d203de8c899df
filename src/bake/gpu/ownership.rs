//! Handing the transfer image from the bake's queue family to the renderer's: the two halves
//! of a queue-family ownership transfer (docs/embedding.md, "Conventions", bake queue).

use ash::vk;

use super::{destroyed, GpuBake};
use crate::error::Result;
use crate::gpu::barrier::{self, Access};
use crate::gpu::Context;

impl GpuBake {
    /// As [`GpuBake::record_finish`] on a queue of `transfer.from` (e.g. a compute-only family),
    /// releasing the image to `transfer.to`: the release half of the ownership transfer
    /// (`barrier::release`). The host then records [`GpuBake::record_acquire`] (or the
    /// barrier [`GpuBake::acquire_barrier`] gives) on a queue of `transfer.to`, after a
    /// semaphore this submission signals. With equal families this is `record_finish` and the
    /// acquire records nothing.
    ///
    /// # Safety
    /// * As for [`GpuBake::record_finish`]; `cmd` belongs to a pool of family `transfer.from`.
    pub unsafe fn record_release(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        next: Access,
        transfer: barrier::QueueTransfer,
    ) -> Result<()> {
        let image = self.image.as_ref().ok_or_else(destroyed)?;
        let b = barrier::release(image.raw, Access::ComputeWrite, next, transfer);
        unsafe { barrier::record(&ctx.device, cmd, &[], &[b]) };
        Ok(())
    }

    /// The acquire half of [`GpuBake::record_release`], for a host that records its own
    /// barriers: `None` with equal families.
    pub fn acquire_barrier(
        &self,
        next: Access,
        transfer: barrier::QueueTransfer,
    ) -> Result<Option<vk::ImageMemoryBarrier2<'static>>> {
        let image = self.image.as_ref().ok_or_else(destroyed)?;
        Ok(barrier::acquire(
            image.raw,
            Access::ComputeWrite,
            next,
            transfer,
        ))
    }

    /// Records the acquire half of [`GpuBake::record_release`] (nothing with equal families).
    ///
    /// # Safety
    /// * `cmd` is recording, from a pool of family `transfer.to`, and is submitted after the
    ///   release's submission signalled a semaphore it waits on.
    pub unsafe fn record_acquire(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        next: Access,
        transfer: barrier::QueueTransfer,
    ) -> Result<()> {
        if let Some(b) = self.acquire_barrier(next, transfer)? {
            unsafe { barrier::record(&ctx.device, cmd, &[], &[b]) };
        }
        Ok(())
    }
}
