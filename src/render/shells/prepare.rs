//! What [`ShellRenderer`] records outside the host's rendering: the uploads once, then per
//! frame the uniforms and, in texture mode, the relighting pass and the lit array's mip
//! rebuild (see the recording contract in the parent module).

use ash::vk;

use super::{destroyed, lod, FrameDesc, Mode, ShellRenderer, FRAMES_IN_FLIGHT};
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::Context;
use crate::render::abi::FrameUniform;

impl ShellRenderer {
    /// Records the density upload (see the recording contract).
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `ctx.device` in the recording state, outside a render pass.
    pub unsafe fn record_upload(&self, ctx: &Context, cmd: vk::CommandBuffer) -> Result<()> {
        let (density, staging) = self.images()?;
        let d = &ctx.device;
        let mut images = vec![barrier::image(
            density.raw,
            Access::TransferWrite,
            Access::ShaderSampled,
        )];
        if let Some(g) = &self.lit_global {
            // Its last use each frame is the mip rebuild that reads it.
            images.push(barrier::image(g.raw, Access::Nothing, Access::ComputeRead));
        }
        for lit in self.lit.iter().chain(self.plain_lit.iter().map(|(i, _)| i)) {
            images.push(barrier::image(
                lit.raw,
                Access::Nothing,
                Access::ShaderSampled,
            ));
        }
        use crate::gpu::memory::record_levels_to_image;
        unsafe {
            record_levels_to_image(d, cmd, staging, density, 2);
            if let Some(p) = &self.pre {
                p.record_upload(d, cmd);
            }
            barrier::record(d, cmd, &[], &images);
            for t in self.tint.iter().chain(&self.tangents) {
                t.record_upload(d, cmd);
            }
            if let Some(f) = &self.filtered {
                // After the pairs' upload above.
                f.record_upload(d, cmd);
            }
        }
        Ok(())
    }

    /// Writes the frame's uniforms, chooses the frame's pipelines for a rendering of `extent`
    /// (`frame.viewport`'s size where given; [`super::pipelines`]) and, in texture mode,
    /// records the relighting pass, and the lit array's mip rebuild where the frame is drawn
    /// filtered.
    ///
    /// # Safety
    /// * As for [`ShellRenderer::record_upload`], after it; `frame.frame_slot`'s uniforms must
    ///   not be read by a frame still in flight.
    pub unsafe fn record_prepare(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        frame: &FrameDesc<'_>,
        extent: vk::Extent2D,
    ) -> Result<()> {
        self.check_frame(frame)?;
        let k = self.bands * self.bands;
        // `check_frame` has refused a slot out of range.
        if frame.env.len() != k {
            return Err(Error::Argument {
                field: "frame",
                value: format!(
                    "{} coefficients, slot {}",
                    frame.env.len(),
                    frame.frame_slot
                ),
                allowed: format!("{k} coefficients, slot < {FRAMES_IN_FLIGHT}"),
            });
        }
        // The viewport `record_shells` will set; its height is negative where flipped.
        let vp = crate::gpu::graphics::viewport_or(frame.viewport, extent);
        let pixels = glam::Vec2::new(vp.width, vp.height.abs());
        let set = self.frame_set(frame, pixels);
        self.slot_sets[frame.frame_slot] = set;
        let eye = crate::render::specular::eye_in(frame.view * frame.model);
        let mut u = FrameUniform::new(frame.env, frame.fur_colour, frame.skin_colour)
            .with_specular(frame.env, frame.specular.as_ref());
        // The fins' view angle and the highlight's view vector.
        u.eye = eye;
        self.frames[frame.frame_slot].write(0, bytemuck::bytes_of(&u))?;
        if let (Some(c), Mode::Texture | Mode::Fragment) = (&self.clusters, frame.mode) {
            let p = c.projections(frame.env);
            self.cluster_buffers[frame.frame_slot].write(0, bytemuck::cast_slice(&p))?;
        }
        let d = &ctx.device;
        let stamp = |i: u32| {
            if let Some((pool, first)) = self.mip_queries {
                let all = vk::PipelineStageFlags2::ALL_COMMANDS;
                // SAFETY: `cmd` is recording (the caller's contract); the pool is the caller's.
                unsafe { d.cmd_write_timestamp2(cmd, all, pool, first + i) };
            }
        };
        if frame.mode != Mode::Texture {
            stamp(0);
            stamp(1);
            return Ok(());
        }
        // Texture mode was built (checked above), so these are gone only after `destroy`.
        let (Some(lit), Some(lp)) = (&self.lit, &self.lit_pipeline) else {
            return Err(destroyed());
        };
        let [w, h, shells] = self.dims;
        let push = [lod::group(frame.lod), lod::layer_offset(frame.lod, shells)];
        let groups = [
            w.div_ceil(8),
            h.div_ceil(8),
            lod::shells_at(frame.lod, shells),
        ];
        use crate::gpu::downsample::record_level0_and_chain;
        let sampled = Access::ShaderSampled;
        let dispatch = |p: &crate::gpu::pipeline::ComputePipeline, set| {
            p.record_dispatch(d, cmd, set, bytemuck::cast_slice(&push), groups);
            stamp(0);
        };
        // SAFETY: the caller's contract; each pass writes level 0 of its lit array and the
        // second output alone.
        unsafe {
            if let (Some((plain, pp)), super::pipelines::LEVEL_ZERO) = (&self.plain_lit, set) {
                // A level-zero frame of a prefiltered renderer: the unfiltered relighting
                // alone, into its own lit array; the prefiltered arrays keep their state.
                let set = self.lit_sets[FRAMES_IN_FLIGHT + frame.frame_slot];
                record_level0_and_chain(d, cmd, (plain, None), None, sampled, || dispatch(pp, set));
            } else {
                // Levels 1.. were last sampled by the previous frame's fragments; a
                // level-zero frame reads level 0 alone and rebuilds none of them.
                let level_zero = set == super::pipelines::LEVEL_ZERO;
                let rebuild = self.lit_mips.as_ref().filter(|_| !level_zero);
                let set = self.lit_sets[frame.frame_slot];
                let images = (lit, self.lit_global.as_ref());
                record_level0_and_chain(d, cmd, images, rebuild, sampled, || dispatch(lp, set));
            }
            stamp(1);
        }
        Ok(())
    }
}
