//! `render.dynamics_ms`: fur that moves on a mesh (docs/dynamics.md), texture mode, the
//! scene's order and fins: renderers without and with dynamics alternating frame by frame,
//! a skinned mesh posed on the GPU every frame (so the tips swing), the scene's forces; the
//! tips' step timed by its own timestamps inside the dynamic frame.

use super::posed::PosedMesh;
use super::{alternate, WARM_UP};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::{MeshSurface, MeshView, Mode};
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
    let mut posed: Vec<PosedMesh> = vec![];
    let built = (|| -> Result<()> {
        for dynamics in [None, motion.build()] {
            let surface = MeshSurface {
                mesh: &view.mesh,
                uv_repeat: view.uv_repeat,
                fins: view.fins.is_some(),
                smooth_extrusion: true,
                maps: view.maps.surface(),
                dynamics,
            };
            let o = PosedMesh::options(view, view.order);
            let inputs = (vol, transfer, storage);
            posed.push(PosedMesh::new(ctx, inputs, view, (surface, o), size)?);
        }
        Ok(())
    })();
    let mut pass = vec![];
    let mut calls = 0u32;
    let timed = built.and_then(|()| {
        alternate(frames, 2, |case| {
            let round = calls / 2;
            calls += 1;
            let p = &mut posed[case];
            let mut f = view.frame(env, Mode::Texture, size, p.off.mesh_buffers()?, view.model);
            f.dynamics = if case == 1 {
                motion.time = round as f32 / FPS;
                motion.frame()
            } else {
                None
            };
            let ms = p.render(ctx, view, &f, round as f32 / FPS)?;
            if case == 1 && round >= WARM_UP {
                pass.push(p.off.last_dynamics_ms());
            }
            Ok(ms)
        })
    });
    let destroyed = PosedMesh::destroy_all(ctx, posed);
    let t = timed?;
    destroyed?;
    Ok(DynamicsBench {
        pass_ms: crate::accuracy::median(pass),
        frame_ms: [t[0], t[1]],
        vertices: view.mesh.vertex_count() as u32,
        skinned: view.skin.is_some(),
    })
}
