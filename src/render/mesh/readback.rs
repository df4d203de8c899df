//! Reading the rotation pass's output back, for tests and tools.

use super::{destroyed, MeshRenderer};
use crate::error::Result;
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
        let bytes =
            ctx.read_storage_buffer("furprt mesh rotated light readback", light.raw, size)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}
