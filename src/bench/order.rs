//! `render.order_frame_ms`: a mesh's texture-mode frame in each order (docs/meshes.md, "Three
//! orders"): `shell`, `sorted` and `exact` renderers of the same mesh, alternating frame by
//! frame, fins as the scene has them; a skinned mesh is posed on the GPU every frame, as a host
//! skins it, so the sorted order's slabs follow the pose.

use super::posed::PosedMesh;
use super::{alternate, WARM_UP};
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::render::{MeshSurface, MeshView, Mode};
use crate::scene::{Order, Storage};
use crate::transfer::Transfer;

/// Median GPU milliseconds per order ([`Order::ALL`]: shell, sorted, exact).
#[derive(Clone, Debug)]
pub struct OrderBench {
    /// The frame (with the skinning pass on a skinned mesh).
    pub frame_ms: [f64; 3],
    /// Its work before the rendering: the rotation, the lit atlas and, sorted, the slab pass.
    pub prepare_ms: [f64; 3],
    /// The sorted renderer's clusters and slabs.
    pub clusters: u32,
    pub slices: u32,
    /// Whether the frames were posed on the GPU.
    pub skinned: bool,
}

/// Times `frames` rounds (after the warm-up) of `view`'s mesh at `size` in the three orders,
/// alternating; round `r` of a skinned mesh poses its animation at `r / 24` seconds.
pub fn order_frames(
    ctx: &Context,
    vol: &DensityVolume,
    (transfer, storage): (&Transfer, Storage),
    view: &MeshView,
    env: &[f64],
    size: [u32; 2],
    frames: u32,
) -> Result<OrderBench> {
    let surface = MeshSurface {
        dynamics: None,
        mesh: &view.mesh,
        uv_repeat: view.uv_repeat,
        fins: view.fins.is_some(),
        smooth_extrusion: true,
        maps: view.maps.surface(),
    };
    let mut posed: Vec<PosedMesh> = vec![];
    let built = (|| -> Result<()> {
        for order in Order::ALL {
            let o = PosedMesh::options(view, order);
            let inputs = (vol, transfer, storage);
            posed.push(PosedMesh::new(ctx, inputs, view, (surface, o), size)?);
        }
        Ok(())
    })();
    let mut prepare = vec![vec![]; 3];
    let mut calls = 0u32;
    let timed = built.and_then(|()| {
        alternate(frames, 3, |case| {
            let round = calls / 3;
            calls += 1;
            let p = &mut posed[case];
            let f = view.frame(env, Mode::Texture, size, p.off.mesh_buffers()?, view.model);
            let ms = p.render(ctx, view, &f, round as f32 / 24.0)?;
            if round >= WARM_UP {
                prepare[case].push(p.off.last_prepare_ms());
            }
            Ok(ms)
        })
    });
    let sorted = posed
        .get(1)
        .and_then(|p| p.off.surface())
        .and_then(|s| s.mesh())
        .map(|(r, _)| (r.cluster_count(), r.slice_count()));
    let destroyed = PosedMesh::destroy_all(ctx, posed);
    let t = timed?;
    destroyed?;
    let (clusters, slices) = sorted.unwrap_or((0, 0));
    Ok(OrderBench {
        frame_ms: [t[0], t[1], t[2]],
        prepare_ms: [0, 1, 2].map(|c| crate::accuracy::median(std::mem::take(&mut prepare[c]))),
        clusters,
        slices,
        skinned: view.skin.is_some(),
    })
}
