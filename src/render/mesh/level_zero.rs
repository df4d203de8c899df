//! A filtered mesh renderer's level-zero frames (docs/filtering.md, "Meshes"): where
//! [`super::footprint::MeshFootprint`]'s bound is at most
//! [`crate::render::shells::pipelines::LEVEL_ZERO_BOUND`], every trilinear sample would read
//! level 0, where the filtered shells are the unfiltered ones. Such a frame is drawn by the
//! unfiltered shells (MIPS and PREFILTER off) over one-level views of the arrays and the
//! bake's transfer, in texture mode over a plain `RG16F` atlas relit for it: the `none`
//! frame, at its cost. What this holds beside the renderer's own resources.

use ash::vk;

use super::lit::LitAtlas;
use crate::error::Result;
use crate::gpu::memory::Image;
use crate::gpu::Context;

pub(super) struct LevelZero {
    /// One-level views of the density, tint and tangent arrays (null where an array has one
    /// level: its own view serves).
    pub(super) views: [vk::ImageView; 3],
    /// Texture mode: the plain atlas and its relighting.
    pub(super) atlas: Option<LitAtlas>,
    /// As the renderer's: per mode the shells, texture mode's shells at a level of detail,
    /// per mode the fins.
    pub(super) shell_pipelines: [vk::Pipeline; 3],
    pub(super) texture_lod_pipeline: vk::Pipeline,
    pub(super) fin_pipelines: [vk::Pipeline; 3],
    /// Per frame slot, from the renderer's pool.
    pub(super) sets: Vec<vk::DescriptorSet>,
}

impl LevelZero {
    pub(super) fn empty() -> LevelZero {
        LevelZero {
            views: [vk::ImageView::null(); 3],
            atlas: None,
            shell_pipelines: [vk::Pipeline::null(); 3],
            texture_lod_pipeline: vk::Pipeline::null(),
            fin_pipelines: [vk::Pipeline::null(); 3],
            sets: vec![],
        }
    }

    /// Level 0's view of each of `images` with more than one level (in the order of
    /// [`LevelZero::views`]), kept as each is made.
    pub(super) fn make_views(&mut self, ctx: &Context, images: [Option<&Image>; 3]) -> Result<()> {
        for (v, i) in self.views.iter_mut().zip(images) {
            if let Some(i) = i.filter(|i| i.levels > 1) {
                *v = ctx.create_level_view(i, 0)?;
            }
        }
        Ok(())
    }

    /// `own` where this holds no one-level view at `k`, else that view.
    pub(super) fn view(&self, k: usize, own: vk::ImageView) -> vk::ImageView {
        if self.views[k] == vk::ImageView::null() {
            own
        } else {
            self.views[k]
        }
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        if let Some(mut a) = self.atlas.take() {
            r = a.destroy(ctx);
        }
        for v in std::mem::replace(&mut self.views, [vk::ImageView::null(); 3]) {
            ctx.destroy_view(v);
        }
        let pipelines = self
            .shell_pipelines
            .into_iter()
            .chain([self.texture_lod_pipeline])
            .chain(self.fin_pipelines);
        // SAFETY: created by the renderer for this (or null); the GPU is done with them.
        unsafe {
            for p in pipelines {
                ctx.device.destroy_pipeline(p, None);
            }
        }
        *self = LevelZero::empty();
        r
    }
}
