//! `render.dynamics_ms`: fur that moves on a mesh (docs/dynamics.md), texture mode, the
//! scene's order and fins: renderers without and with dynamics alternating frame by frame,
//! a skinned mesh posed on the GPU every frame (so the tips swing), the scene's forces; the
//! tips' step timed by its own timestamps inside the dynamic frame.

use super::{alternate, WARM_UP};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::mesh::{GpuSkin, SkinDesc};
use crate::render::{MeshSurface, MeshView, Mode, Offscreen, OffscreenOptions, Surface};
use crate::scene::Storage;
use crate::transfer::Transfer;

/// Median GPU milliseconds.
#[derive(Clone, Debug)]
pub struct DynamicsBench {
    /// The tips' step alone, in the frames with dynamics.
    pub pass_ms: f64,
    /// The frame without and with dynamics (the step, the bent shells, the turned frames).
    pub frame_ms: [f64; 2],
    /// The vertices stepped.
    pub vertices: u32,
    pub skinned: bool,
}

/// Times `frames` rounds (after the warm-up) of `view`'s mesh at `size` without and with
/// dynamics, alternating; round `r` is at `r / 24` seconds and steps by 1/24 s.
pub fn dynamics_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &MeshView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<DynamicsBench> {
    const FPS: f32 = 24.0;
    let mut motion = view.motion;
    motion.built = true;
    motion.on = true;
    (motion.dt, motion.dt_prev) = (1.0 / FPS, 1.0 / FPS);
    let mut offs: Vec<Offscreen> = vec![];
    let mut skins: Vec<GpuSkin> = vec![];
    let built = (|| -> Result<()> {
        for dynamics in [None, motion.build()] {
            let surface = Surface::Mesh(MeshSurface {
                mesh: &view.mesh,
                uv_repeat: view.uv_repeat,
                fins: view.fins.is_some(),
                smooth_extrusion: true,
                maps: view.maps.surface(),
                dynamics,
            });
            let o = OffscreenOptions {
                order: view.order,
                order_slices: view.order_slices,
                exact_fragments: view.exact_fragments,
                lod_levels: view.lod.rule.max_level(),
                ..Default::default()
            };
            let modes = [Mode::Texture];
            offs.push(Offscreen::new_surface(
                ctx, vol, transfer, storage, size, &modes, surface, o,
            )?);
            if let Some(k) = &view.skin {
                skins.push(GpuSkin::new(
                    ctx,
                    &SkinDesc {
                        bind: &k.bind,
                        joints: &k.rig.joints,
                        weights: &k.rig.weights,
                        joint_count: k.rig.palette.len(),
                    },
                )?);
            }
        }
        Ok(())
    })();
    let mut pass = vec![];
    let mut calls = 0u32;
    let timed = built.and_then(|()| {
        alternate(frames, 2, |case| {
            let round = calls / 2;
            calls += 1;
            let off = &mut offs[case];
            let mut f = view.frame(env, Mode::Texture, size, off.mesh_buffers()?, view.model);
            f.dynamics = if case == 1 {
                motion.time = round as f32 / FPS;
                motion.frame()
            } else {
                None
            };
            let ms = match (&view.skin, skins.get_mut(case)) {
                (Some(k), Some(skin)) => {
                    let joints = k.joints(round as f32 / FPS);
                    off.render_posed(ctx, &f, false, skin, &joints)?.0
                }
                _ => off.render_mesh(ctx, &f, false)?.0,
            };
            if case == 1 && round >= WARM_UP {
                pass.push(off.last_dynamics_ms());
            }
            Ok(ms)
        })
    });
    let mut destroyed = Ok(());
    for mut s in skins {
        destroyed = destroyed.and(s.destroy(ctx));
    }
    destroyed = destroyed.and(super::destroy_all(ctx, offs));
    let t = timed?;
    destroyed?;
    Ok(DynamicsBench {
        pass_ms: crate::accuracy::median(pass),
        frame_ms: [t[0], t[1]],
        vertices: view.mesh.vertex_count() as u32,
        skinned: view.skin.is_some(),
    })
}
