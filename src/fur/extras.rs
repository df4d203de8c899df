//! What the renderers draw beside the density, built once per scene and volume: the per-hair
//! tint ([`super::tint`]; `render.value_jitter`, `render.hue_jitter_deg`) and the hair tangents
//! of the strand highlight ([`super::tangent`]; `render.specular.enabled`). A scene that asks
//! for neither builds nothing.

use super::{DensityVolume, TangentVolume, TintVolume};
use crate::scene::Scene;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct VoxelExtras {
    pub tint: Option<TintVolume>,
    pub tangents: Option<TangentVolume>,
}

impl VoxelExtras {
    /// The extras `scene` asks for over `vol` (built from the same scene).
    pub fn from_scene(scene: &Scene, vol: &DensityVolume) -> VoxelExtras {
        VoxelExtras {
            tint: TintVolume::from_scene(scene, vol),
            tangents: scene
                .render
                .specular
                .enabled
                .then(|| TangentVolume::from_scene(scene, vol)),
        }
    }
}
