//! `render.character`: a skinned character's frame (`furprt bench --mesh creature`, or a
//! rigged file with `mesh.animation`), posed on the GPU every frame.

use super::{median, WARM_UP};
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::mesh::{GpuSkin, SkinDesc};
use crate::render::{MeshSurface, MeshView, Mode, Offscreen, Surface};
use crate::scene::Storage;
use crate::transfer::Transfer;

/// Median GPU milliseconds of a skinned character's frames.
#[derive(Clone, Debug)]
pub struct CharacterBench {
    pub vertices: usize,
    pub joints: usize,
    /// The skinning pass alone (texture-mode frames).
    pub skin_ms: f64,
    /// The rotation pass alone (fragment-mode frames' pre-rendering work after the pass).
    pub rotation_ms: f64,
    /// The rotation pass and the lit atlas's relighting (texture-mode frames').
    pub rotation_and_atlas_ms: f64,
    /// A texture-mode frame, the skinning pass included.
    pub frame_ms: f64,
    /// A texture-mode frame of the same mesh without the pass (its last pose kept).
    pub unskinned_frame_ms: f64,
}

/// Times `frames` rounds (after the warm-up) of `view`'s character at `size`, alternating a
/// posed texture-mode frame, a posed fragment-mode frame and an unposed texture-mode frame;
/// round `r` poses the animation at `r / 24` seconds. `env` is the light at the transfer's
/// bands. `view.skin` must be set.
pub fn character_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &MeshView,
    size: [u32; 2],
    frames: u32,
    env: &[f64],
) -> Result<CharacterBench> {
    let skinned = view.skin.as_ref().ok_or_else(|| Error::Argument {
        field: "render.character",
        value: "a mesh without an animation".into(),
        allowed: "a rigged mesh with mesh.animation (the creature, or a file)".into(),
    })?;
    let surface = MeshSurface {
        dynamics: None,
        mesh: &view.mesh,
        uv_repeat: view.uv_repeat,
        fins: false,
        smooth_extrusion: true,
        maps: view.maps.surface(),
    };
    let modes = [Mode::Texture, Mode::Fragment];
    let mut off = Offscreen::new_surface(
        ctx,
        vol,
        transfer,
        storage,
        size,
        &modes,
        Surface::Mesh(surface),
        crate::render::OffscreenOptions {
            lod_levels: view.lod.rule.max_level(),
            ..Default::default()
        },
    )?;
    let desc = SkinDesc {
        bind: &skinned.bind,
        joints: &skinned.rig.joints,
        weights: &skinned.rig.weights,
        joint_count: skinned.rig.palette.len(),
    };
    let mut skin = match GpuSkin::new(ctx, &desc) {
        Ok(s) => s,
        Err(e) => {
            let _ = off.destroy(ctx);
            return Err(e);
        }
    };
    let mut t = [vec![], vec![], vec![], vec![], vec![]];
    let timed = (|| -> Result<()> {
        for round in 0..WARM_UP + frames {
            let joints = skinned.joints(round as f32 / 24.0);
            let mut f = view.frame(env, Mode::Texture, size, off.mesh_buffers()?, view.model);
            f.fins = None;
            let (posed, _) = off.render_posed(ctx, &f, false, &mut skin, &joints)?;
            let (skin_ms, atlas_ms) = (off.last_skin_ms(), off.last_prepare_ms());
            f.mode = Mode::Fragment;
            off.render_posed(ctx, &f, false, &mut skin, &joints)?;
            let rotation_ms = off.last_prepare_ms();
            f.mode = Mode::Texture;
            let (still, _) = off.render_mesh(ctx, &f, false)?;
            if round >= WARM_UP {
                for (v, x) in t
                    .iter_mut()
                    .zip([posed, skin_ms, atlas_ms, rotation_ms, still])
                {
                    v.push(x);
                }
            }
        }
        Ok(())
    })();
    let destroyed = skin.destroy(ctx).and(off.destroy(ctx));
    timed?;
    destroyed?;
    let [posed, skin_ms, atlas, rotation, still] = t.map(median);
    Ok(CharacterBench {
        vertices: view.mesh.vertex_count(),
        joints: skinned.rig.palette.len(),
        skin_ms,
        rotation_ms: rotation,
        rotation_and_atlas_ms: atlas,
        frame_ms: posed,
        unskinned_frame_ms: still,
    })
}
