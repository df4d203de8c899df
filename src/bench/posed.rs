//! A bench's texture-mode renderer of a view's mesh, posed on the GPU every frame where the
//! mesh is rigged (as a host skins it), so what follows the pose (the sorted order's slabs,
//! the fur's dynamics) is timed as it runs.

use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::mesh::{GpuSkin, SkinDesc};
use crate::render::Surface;
use crate::render::{MeshFrameDesc, MeshSurface, MeshView, Mode, Offscreen, OffscreenOptions};
use crate::scene::Storage;
use crate::transfer::Transfer;

pub(super) struct PosedMesh {
    pub(super) off: Offscreen,
    skin: Option<GpuSkin>,
}

impl PosedMesh {
    /// `surface` (of `view`'s mesh) in texture mode at `size` with `options`, and a skinning
    /// pass where `view` plays a rig.
    pub(super) fn new(
        ctx: &Context,
        (vol, transfer, storage): (&DensityVolume, &Transfer, Storage),
        view: &MeshView,
        (surface, options): (MeshSurface<'_>, OffscreenOptions<'_>),
        size: [u32; 2],
    ) -> Result<PosedMesh> {
        let s = Surface::Mesh(surface);
        let modes = [Mode::Texture];
        let mut off =
            Offscreen::new_surface(ctx, vol, transfer, storage, size, &modes, s, options)?;
        let skin = match &view.skin {
            Some(k) => {
                let desc = SkinDesc {
                    bind: &k.bind,
                    joints: &k.rig.joints,
                    weights: &k.rig.weights,
                    joint_count: k.rig.palette.len(),
                };
                match GpuSkin::new(ctx, &desc) {
                    Ok(s) => Some(s),
                    Err(e) => {
                        let _ = off.destroy(ctx);
                        return Err(e);
                    }
                }
            }
            None => None,
        };
        Ok(PosedMesh { off, skin })
    }

    /// A bench's renderer options for `view` drawn in `order`: its slabs, lists and levels.
    pub(super) fn options(
        view: &MeshView,
        order: crate::scene::Order,
    ) -> OffscreenOptions<'static> {
        OffscreenOptions {
            order,
            order_slices: view.order_slices,
            exact_fragments: view.exact_fragments,
            lod_levels: view.lod.rule.max_level(),
            ..Default::default()
        }
    }

    /// Renders `frame` (nothing read back), posed at `t` seconds where the mesh is rigged: its
    /// GPU milliseconds.
    pub(super) fn render(
        &mut self,
        ctx: &Context,
        view: &MeshView,
        frame: &MeshFrameDesc<'_>,
        t: f32,
    ) -> Result<f64> {
        Ok(match (&view.skin, &mut self.skin) {
            (Some(k), Some(skin)) => {
                let joints = k.joints(t);
                self.off.render_posed(ctx, frame, false, skin, &joints)?.0
            }
            _ => self.off.render_mesh(ctx, frame, false)?.0,
        })
    }

    /// Destroys every posed renderer of a bench, the first error kept.
    pub(super) fn destroy_all(ctx: &Context, all: Vec<PosedMesh>) -> Result<()> {
        let mut r = Ok(());
        for mut p in all {
            if let Some(mut s) = p.skin.take() {
                r = r.and(s.destroy(ctx));
            }
            r = r.and(p.off.destroy(ctx));
        }
        r
    }
}
