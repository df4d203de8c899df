//! Reading the rotation pass's output back, for tests and tools.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::{destroyed, MeshRenderer};
use crate::error::Result;
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::BufferDesc;
use crate::gpu::Context;
use crate::transfer::layers_per_shell;

impl MeshRenderer {
    /// The rotated light of the first `vertices` vertices as the last rotation pass left it,
    /// `ceil(K/4)·4` floats per vertex (zero past K): for tests and tools. Submits a copy and
    /// waits.
    pub fn read_rotated_light(&self, ctx: &Context, vertices: u32) -> Result<Vec<f32>> {
        let light = self.local_light.as_ref().ok_or_else(destroyed)?;
        let per = layers_per_shell(self.bands * self.bands) as u64 * 16;
        let size = (vertices.min(self.max_vertices) as u64 * per).max(4);
        let readback = ctx.create_buffer(&BufferDesc {
            name: "furprt mesh rotated light readback",
            size,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?;
        let copied = ctx.submit_and_wait("furprt mesh light readback", |cmd| {
            let d = &ctx.device;
            // SAFETY: a fresh command buffer; both buffers live until the wait ends.
            unsafe {
                barrier::record(
                    d,
                    cmd,
                    &[barrier::buffer(
                        light.raw,
                        Access::StorageRead,
                        Access::TransferRead,
                    )],
                    &[],
                );
                d.cmd_copy_buffer(
                    cmd,
                    light.raw,
                    readback.raw,
                    &[vk::BufferCopy::default().size(size)],
                );
                barrier::record(
                    d,
                    cmd,
                    &[barrier::buffer(
                        readback.raw,
                        Access::TransferWrite,
                        Access::HostRead,
                    )],
                    &[],
                );
            }
            Ok(())
        });
        let out = copied.and_then(|()| {
            Ok(readback
                .read()?
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        });
        ctx.destroy_buffer(readback)?;
        out
    }
}
