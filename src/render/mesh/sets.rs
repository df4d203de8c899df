//! The mesh renderer's descriptor sets as created: every binding but the host's per-frame
//! streams (those `record_prepare` writes each frame). The binding numbers are the shaders'
//! (`shaders/mesh_shell.*`, `mesh_fin.*`, `include/mesh_shade.glsl`, `extrude.glsl`,
//! `mask.glsl`, `bend.glsl`).

use ash::vk;

use super::abi::MESH_UNIFORM_BYTES;
use super::MeshRenderer;
use crate::gpu::descriptors::{whole_buffer, write};
use crate::gpu::Context;

/// The images a shells set names (bindings 0, 1, 4, 8 and 9): the renderer's own, or the
/// level-zero frames' (`level_zero.rs`).
pub(super) struct SetImages {
    pub(super) density: vk::ImageView,
    pub(super) transfer: vk::ImageView,
    /// The lit atlas as sampled; `None` without texture mode.
    pub(super) lit: Option<vk::DescriptorImageInfo>,
    pub(super) tint: vk::ImageView,
    pub(super) tangents: vk::ImageView,
}

impl MeshRenderer {
    /// `view` through the renderer's tile sampler, in shader reads.
    pub(super) fn sampled(&self, view: vk::ImageView) -> vk::DescriptorImageInfo {
        vk::DescriptorImageInfo::default()
            .sampler(self.sampler)
            .image_view(view)
            .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
    }

    /// Writes each frame slot's shell set of `sets` naming `images` and, with `rotation`, its
    /// rotation set, once the renderer's own resources exist.
    pub(super) fn write_sets(
        &self,
        ctx: &Context,
        images: &SetImages,
        sets: &[vk::DescriptorSet],
        rotation: bool,
    ) {
        use vk::DescriptorType as T;
        let d = &ctx.device;
        let Some(light) = &self.local_light else {
            return;
        };
        let tile = |view| self.sampled(view);
        let i_lit = images.lit.map(|i| [i]);
        let (i_density, i_transfer) = ([tile(images.density)], [tile(images.transfer)]);
        // Without the prefiltered shells no pipeline reads binding 14: the density then.
        let i_pairs = [tile(
            self.pre.as_ref().map_or(images.density, |p| p.pairs.0.view),
        )];
        let i_light = [vk::DescriptorBufferInfo::default()
            .buffer(light.raw)
            .range(vk::WHOLE_SIZE)];
        let i_maps: Vec<_> = self
            .maps
            .iter()
            .flat_map(|m| m.views())
            .map(|v| [tile(v)])
            .collect();
        let (i_tint, i_tangents) = ([tile(images.tint)], [tile(images.tangents)]);
        let i_welds = whole_buffer(
            self.welds
                .as_ref()
                .map_or(vk::Buffer::null(), |w| w.buffer.raw),
        );
        let i_mask = whole_buffer(
            self.maps
                .as_ref()
                .and_then(|m| m.mask.as_ref())
                .map_or(vk::Buffer::null(), |b| b.raw),
        );
        // Without dynamics nothing reads the tips (`bend.glsl`): the rotated light then.
        let i_tips = whole_buffer(
            self.dynamics
                .as_ref()
                .and_then(|(d, _)| d.state_buffer().ok())
                .unwrap_or(light.raw),
        );
        let i_fins = self.fins.as_ref().map(|f| {
            [vk::DescriptorBufferInfo::default()
                .buffer(f.buffer.raw)
                .range(vk::WHOLE_SIZE)]
        });
        for (slot, &g) in sets.iter().enumerate() {
            let i_frame = [vk::DescriptorBufferInfo::default()
                .buffer(self.frames[slot].raw)
                .range(MESH_UNIFORM_BYTES)];
            ctx.name(g, "furprt mesh shells set");
            let mut writes = vec![
                write(g, 0, T::COMBINED_IMAGE_SAMPLER).image_info(&i_density),
                write(g, 1, T::COMBINED_IMAGE_SAMPLER).image_info(&i_transfer),
                write(g, 2, T::UNIFORM_BUFFER).buffer_info(&i_frame),
                write(g, 3, T::STORAGE_BUFFER).buffer_info(&i_light),
            ];
            // Without texture mode no pipeline reads binding 4 (`lit_tex`); with
            // `Quirks::write_every_binding` it holds the density array then.
            match (&i_lit, ctx.quirks.write_every_binding) {
                (Some(lit), _) => {
                    writes.push(write(g, 4, T::COMBINED_IMAGE_SAMPLER).image_info(lit))
                }
                (None, true) => {
                    writes.push(write(g, 4, T::COMBINED_IMAGE_SAMPLER).image_info(&i_density))
                }
                (None, false) => {}
            }
            for (b, i) in i_maps.iter().enumerate() {
                writes.push(write(g, 5 + b as u32, T::COMBINED_IMAGE_SAMPLER).image_info(i));
            }
            writes.push(write(g, 8, T::COMBINED_IMAGE_SAMPLER).image_info(&i_tint));
            writes.push(write(g, 9, T::COMBINED_IMAGE_SAMPLER).image_info(&i_tangents));
            // The tangent and normal streams (10, 12) are the host's, written per frame; so are
            // the fins' streams (17 ..= 19) after their records.
            writes.push(write(g, 11, T::STORAGE_BUFFER).buffer_info(&i_welds));
            writes.push(write(g, 13, T::STORAGE_BUFFER).buffer_info(&i_mask));
            writes.push(write(g, 14, T::COMBINED_IMAGE_SAMPLER).image_info(&i_pairs));
            writes.push(write(g, 15, T::STORAGE_BUFFER).buffer_info(&i_tips));
            if let Some(i) = &i_fins {
                writes.push(write(g, 16, T::STORAGE_BUFFER).buffer_info(i));
            }
            // The normal and tangent streams (bindings 0, 1) are the host's: written per frame.
            if let Some(&r) = self.rotate_sets.get(slot).filter(|_| rotation) {
                ctx.name(r, "furprt mesh rotation set");
                writes.extend([
                    write(r, 2, T::UNIFORM_BUFFER).buffer_info(&i_frame),
                    write(r, 3, T::STORAGE_BUFFER).buffer_info(&i_light),
                ]);
            }
            // SAFETY: the sets are not in use; every info outlives the call.
            unsafe { d.update_descriptor_sets(&writes, &[]) };
        }
    }
}
