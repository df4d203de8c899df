//! What a [`MeshRenderer`] says of its order, and the exact order's calls after `record_draw`
//! (the recording contract in the module doc; docs/meshes.md, "Three orders").

use ash::vk;

use super::exact::ExactCounts;
use super::MeshRenderer;
use crate::error::Result;
use crate::gpu::graphics::set_viewport;
use crate::gpu::Context;

/// What a renderer says of its order, and the exact order's calls after `record_draw` (the
/// recording contract in the module doc).
impl MeshRenderer {
    /// The order this renderer draws in ([`MeshOrder`]).
    pub fn order(&self) -> crate::scene::Order {
        match (&self.sorted, &self.exact) {
            (Some(_), _) => crate::scene::Order::Sorted,
            (_, Some(_)) => crate::scene::Order::Exact,
            _ => crate::scene::Order::Shell,
        }
    }

    /// The sorted order's clusters (0 in the other orders).
    pub fn cluster_count(&self) -> u32 {
        self.sorted.as_ref().map_or(0, |s| s.count)
    }

    /// The sorted order's depth slabs per frame (0 in the other orders).
    pub fn slice_count(&self) -> u32 {
        self.sorted.as_ref().map_or(0, |s| s.slices)
    }

    /// The exact order only: makes the draws' list appends visible to the resolve. Recorded
    /// after the rendering of [`MeshRenderer::record_draw`] ends and before the one of
    /// [`MeshRenderer::record_resolve`] begins; nothing in the other orders.
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering, after `record_draw`'s rendering.
    pub unsafe fn record_exact_barrier(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        if let Some(e) = &self.exact {
            unsafe { e.record_barrier(ctx, cmd) };
        }
    }

    /// The exact order only: composites every pixel's list over the colour target, inside a
    /// dynamic rendering of the single-sampled colour attachment alone (loaded, stored; no
    /// depth), after [`MeshRenderer::record_exact_barrier`]. It sets viewport and scissor and
    /// binds its pipeline and set 1. Nothing in the other orders.
    ///
    /// # Safety
    /// * `cmd` is inside such a rendering; this frame's `record_prepare` and `record_draw`
    ///   were recorded before it in the same command buffer.
    pub unsafe fn record_resolve(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        viewport: Option<vk::Viewport>,
    ) {
        let Some(e) = &self.exact else {
            return;
        };
        let d = &ctx.device;
        unsafe {
            set_viewport(d, cmd, extent, viewport);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, e.resolve);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                1,
                &[e.set],
                &[],
            );
            d.cmd_draw(cmd, 3, 1, 0, 0);
        }
    }

    /// The exact order only: makes the lists' counters visible to the host, after the
    /// resolve's rendering (then [`MeshRenderer::exact_counts`] once the submission is done).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering.
    pub unsafe fn record_exact_readback(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        if let Some(e) = &self.exact {
            unsafe { e.record_host_read(ctx, cmd) };
        }
    }

    /// The exact order's counters after the last completed frame, and the fragments per pixel
    /// it was built with; `None` in the other orders. [`ExactCounts::check`] refuses a frame
    /// that lost fragments.
    pub fn exact_counts(&self) -> Result<Option<(ExactCounts, u32)>> {
        match &self.exact {
            Some(e) => Ok(Some((e.counts()?, e.desc.fragments_per_pixel))),
            None => Ok(None),
        }
    }
}
