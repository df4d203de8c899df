//! The `[mesh]` table and its `[mesh.dynamics]`: what the fur grows on, how the tile is laid
//! over it and how the fur moves (docs/meshes.md, docs/dynamics.md).

use serde::{Deserialize, Serialize};

/// The default of `mesh.fur_height_rel`: the torus's own fur ([`TORUS_FUR_HEIGHT`] over a
/// diagonal of 4.04) is 0.025 of its diagonal.
pub const DEFAULT_FUR_HEIGHT_REL: f64 = 0.025;

/// The torus's fur height in its world units when `mesh.fur_height` is not given.
pub const TORUS_FUR_HEIGHT: f64 = 0.1;

/// What the fur grows on (`mesh.kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshKind {
    /// The flat tiled patch and its own renderer (the paper's setting).
    Patch,
    /// The patch as a mesh: its extent, tiles and fur height, through the mesh renderer.
    Plane,
    /// The built-in torus (`mesh::Mesh::torus`, radii 1 and 0.4).
    Torus,
    /// The built-in four-legged creature, skinned, with its walk cycle
    /// (`mesh::Character::creature`; `mesh.animation` "" plays "walk").
    Creature,
    /// A glTF 2.0 file (`mesh.path`).
    File,
}

/// A mesh file's up axis (`mesh.up`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// glTF's +Y up, turned to furprt's +Z up on load.
    Y,
    /// Read as it is.
    Z,
}

/// Where a file's fur is scaled from besides `mesh.primitives` (`mesh.mask`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurMaskSource {
    /// Nowhere: full fur on every primitive kept.
    #[default]
    None,
    /// `COLOR_0`'s red channel.
    #[serde(rename = "color_0")]
    Color0,
}

/// The `[mesh]` table: the surface and how the tile is laid over it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshSettings {
    pub kind: MeshKind,
    /// A `.gltf` or `.glb` file, relative to the scene file's folder (`kind = "file"`).
    pub path: String,
    /// Fur height in the mesh's world units, when given (torus and file); not given: the
    /// torus's [`TORUS_FUR_HEIGHT`], a file's `fur_height_rel`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fur_height: Option<f64>,
    /// A file's fur height as a fraction of its bounding box's diagonal (at the rest pose),
    /// so the fur looks the same on an asset of any scale; used when `fur_height` is not given.
    pub fur_height_rel: f64,
    /// Tiles per unit of UV along u and v (torus and file).
    pub uv_repeat: [f64; 2],
    /// The mesh's rotation in degrees, applied as Rz·Ry·Rx (as `environment.rotation_deg`).
    pub rotation_deg: [f64; 3],
    /// The file's up axis (`kind = "file"` only; the torus and plane are furprt's own, +Z up).
    pub up: UpAxis,
    /// A rigged file's pose: the animation (a name or an index; "" the rest pose) at `time`
    /// seconds, skinned on the CPU (`Character::posed`).
    pub animation: String,
    pub time: f64,
    /// A file's primitives with fur (mesh names, `MESH/INDEX`, material names; empty: all);
    /// the others are drawn as bare skin (`mesh::FurSelect`).
    pub primitives: Vec<String>,
    /// A per-vertex mask on a file's fur (`mesh::FurSelect::colour_mask`).
    pub mask: FurMaskSource,
    /// Place the camera to frame the mesh (torus and file): it looks at the mesh's bounding
    /// sphere from the direction of `camera.position − camera.target` (a file under the
    /// default camera: from its front, slightly above), with the whole sphere in view.
    /// Otherwise the camera is used as given.
    pub frame_camera: bool,
    /// Maps over the mesh's UVs (image paths relative to the scene's folder; "" none):
    /// fur length (red: scales the height, and the fur is compressed), density (red: scales
    /// alpha) and colour (RGB, sRGB: multiplies the albedo).
    pub length_map: String,
    pub density_map: String,
    pub colour_map: String,
    /// `[mesh.dynamics]`: fur that moves (docs/dynamics.md).
    pub dynamics: DynamicsSettings,
}

/// `[mesh.dynamics]`: the fur tips' springs, the bend law and the forces (docs/dynamics.md).
/// World units are the mesh's (glTF's are metres), +Z up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DynamicsSettings {
    /// Off by default (`--dynamics on|off`, D in the viewer).
    pub enabled: bool,
    /// The spring's `k` (1/s²) and `c` (1/s).
    pub stiffness: f64,
    pub damping: f64,
    /// The bend law's `p`: shell `s` moves by `x (h_s / H)^p`.
    pub exponent: f64,
    /// The tip's offset across the surface is capped at this fraction of the fur height.
    pub max_bend: f64,
    /// Per unit mass, world units / s².
    pub gravity: [f64; 3],
    pub wind: [f64; 3],
    /// The wind's turbulence `τ` (gusts up to `τ |wind|`), its gusts' length (world units)
    /// and period (s), seeded by the scene's seed.
    pub turbulence: f64,
    pub gust_length: f64,
    pub gust_period: f64,
    /// A vertex jumping farther than this in one frame restarts its tip (world units); not
    /// given: a quarter of the mesh's bounding box diagonal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub teleport: Option<f64>,
}

impl Default for DynamicsSettings {
    fn default() -> Self {
        DynamicsSettings {
            enabled: false,
            stiffness: 600.0,
            damping: 6.0,
            exponent: 2.0,
            max_bend: 1.0,
            gravity: [0.0, 0.0, -9.81],
            wind: [0.0; 3],
            turbulence: 0.5,
            gust_length: 1.0,
            gust_period: 2.0,
            teleport: None,
        }
    }
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings {
            kind: MeshKind::Patch,
            path: String::new(),
            fur_height: None,
            fur_height_rel: DEFAULT_FUR_HEIGHT_REL,
            uv_repeat: [16.0, 6.0],
            rotation_deg: [0.0; 3],
            up: UpAxis::Y,
            animation: String::new(),
            time: 0.0,
            primitives: vec![],
            mask: FurMaskSource::None,
            frame_camera: true,
            length_map: String::new(),
            density_map: String::new(),
            colour_map: String::new(),
            dynamics: DynamicsSettings::default(),
        }
    }
}
