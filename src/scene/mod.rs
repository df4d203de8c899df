//! Scene files: TOML, with an embedded, commented default (`default.toml`) that reproduces the
//! paper's test volume.
//!
//! # Design
//! * The Rust `Default` impls are the single source of the default values; `default.toml` is
//!   the same values with a comment on every field, and a test proves the two agree.
//! * Every struct is `#[serde(default, deny_unknown_fields)]`: a scene file gives only the
//!   fields it changes, and a misspelt key is an error listing the allowed keys.
//! * Parsing and range checks are separate: [`Scene::from_toml`] parses, then
//!   [`Scene::validate`] checks every range and names the field, the value and the range.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

mod mesh;
mod validate;

pub use mesh::{
    DynamicsSettings, FurMaskSource, MeshKind, MeshSettings, UpAxis, DEFAULT_FUR_HEIGHT_REL,
    TORUS_FUR_HEIGHT,
};

/// The commented default scene, as printed by `furprt scene --print-default`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("default.toml");

/// How a hair's circular cross-section is turned into texel coverage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoverageMode {
    /// Analytic circle–square intersection, any width.
    Exact,
    /// The paper's four cases with the Harris–Stocker chord (eq. 1) and the quarter-circle
    /// wedge (eq. 2). Limited to diameters ≤ 1 texel, as in the paper.
    Approximate,
}

/// What a ray that reaches the skin sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Skin {
    /// The skin blocks the ray: T = 0.
    Opaque,
    /// The paper's behaviour: the ray leaves through the bottom unoccluded.
    Transparent,
}

/// How the bake computes eq. 4's optical paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BakeMethod {
    /// One shell at a time, top down: each voxel walks `m` shells (one traversal pattern per
    /// direction, shared by every voxel) and multiplies in the transmittance of the shell `m`
    /// on, read bilinearly, and takes the march's ray-length cut through optical depths;
    /// steep directions walk to the top (`bake::sweep`). The default: about 9× faster than the
    /// march on lavapipe, at the march's error on the default scene (docs/sweep.md), and
    /// the march itself along lattice directions (`bake.snap_deg`).
    Sweep,
    /// The paper's method: every voxel marches to the top on its own (`bake::transmittance`).
    /// Exact, and the baseline `furprt bench` compares against.
    March,
}

/// The default of `bake.sweep_budget`: the most texel steps the sweep walks per direction
/// before it reads a finished shell (it takes the stride with the least smoothing among those
/// within the budget; see `bake::sweep`). Measured on the default scene (CPU, light under
/// Green's environment against the march, `cargo run --release --example sweep_vs_march`):
/// budget 1 (read every shell) 1.80 % relative RMSE, 8: 0.49 %, 16: 0.22 %, 24: 0.14 %, for
/// 10.5, 13.0, 18.7 and 24.7 density reads per voxel and direction (truncation tails included).
pub const DEFAULT_SWEEP_BUDGET: f64 = 8.0;

/// The default of `bake.sweep_steep` (texels per shell): directions whose ray moves less than
/// this sideways per shell walk to the top exactly (`bake::sweep`, "Steep directions").
pub const DEFAULT_SWEEP_STEEP: f64 = 0.5;

/// How shell fragments reconstruct the light (`render.mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RenderMode {
    /// The paper's: `Σ e_i t_i` per fragment over the shell's transfer layers.
    Fragment,
    /// Each voxel relit once per frame into a lit array; one fetch per fragment.
    Texture,
    /// One density fetch and a constant colour: the raster limit.
    Floor,
}

impl RenderMode {
    pub const ALL: [RenderMode; 3] = [RenderMode::Fragment, RenderMode::Texture, RenderMode::Floor];

    /// The mode's slot in per-mode tables (its place in [`RenderMode::ALL`]).
    pub fn index(self) -> usize {
        match self {
            RenderMode::Fragment => 0,
            RenderMode::Texture => 1,
            RenderMode::Floor => 2,
        }
    }
}

/// How the shells' arrays are filtered where a pixel covers several texels (`render.filter`;
/// docs/filtering.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Filter {
    /// Mip chains of the cumulative transmittance and of each shell's weighted light
    /// (`fur::prefilter`): the filtered frame's transmittance and colour are the footprint's.
    /// The default: a frame in which no pixel covers more than a texel is drawn by the
    /// unfiltered shader, the same image (`render::shells::pipelines`).
    #[default]
    Prefiltered,
    /// Plain mip chains of every array: no noise, but the fur's cover is overstated.
    Mip,
    /// One level, bilinear: each pixel samples one point of its footprint.
    None,
}

impl Filter {
    pub const ALL: [Filter; 3] = [Filter::None, Filter::Mip, Filter::Prefiltered];

    /// The arrays have mip chains (`mip` or `prefiltered`).
    pub fn mips(self) -> bool {
        self != Filter::None
    }
}

/// The order a mesh's blended shells and fins are drawn in (`render.order`; docs/meshes.md,
/// "Three orders"). The patch is always drawn in shell order, which is exact there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    /// Clusters sorted back to front each frame, each one's shells innermost first.
    #[default]
    Sorted,
    /// The whole mesh's shells innermost first, in one draw.
    Shell,
    /// Per-pixel fragment lists sorted by depth: the yardstick (slow).
    Exact,
}

impl Order {
    pub const ALL: [Order; 3] = [Order::Shell, Order::Sorted, Order::Exact];

    /// As scenes spell it.
    pub fn name(self) -> &'static str {
        match self {
            Order::Shell => "shell",
            Order::Sorted => "sorted",
            Order::Exact => "exact",
        }
    }
}

/// The exact order's list nodes per pixel on average, by default (`render.exact_fragments`).
pub const DEFAULT_EXACT_FRAGMENTS: u32 = 32;

/// The sorted order's depth slabs per frame, by default (`render.order_slices`).
pub const DEFAULT_ORDER_SLICES: u32 = 4;

/// Whether fins are drawn (`render.fins`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fins {
    /// On a mesh, off on the patch.
    Auto,
    On,
    Off,
}

impl Fins {
    /// Whether fins are drawn on a mesh (`mesh`) or on the patch.
    pub fn on(self, mesh: bool) -> bool {
        match self {
            Fins::Auto => mesh,
            Fins::On => true,
            Fins::Off => false,
        }
    }
}

/// Precision of the transfer texture array the GPU bake writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Storage {
    /// RGBA16F: half the memory and bandwidth; about 3 significant digits.
    F16,
    /// RGBA32F.
    F32,
}

/// SH windowing of the environment (see `light::ShWindow::weight`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShWindow {
    /// Plain truncation (the paper's).
    None,
    /// Hanning window over the scene's bands: `w_l = (1 + cos(π l / bands)) / 2`.
    Hanning,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvironmentKind {
    Constant,
    Green,
    Lobe,
    Probe,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    pub seed: u64,
    pub volume: VolumeDesc,
    pub bake: BakeSettings,
    pub environment: EnvironmentDesc,
    pub render: RenderSettings,
    pub camera: CameraDesc,
    pub mesh: MeshSettings,
    pub compress: CompressDesc,
    pub layers: Vec<LayerDesc>,
}

/// `[compress]`: clustered PCA of the transfer after the bake (`compress`,
/// docs/compression.md). Not a bake input: the bake cache holds across its changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompressDesc {
    pub method: CompressMethod,
    /// `C`, the clusters.
    pub clusters: u32,
    /// `M`, the weights per voxel (at most `bake.bands²`).
    pub weights: u32,
    /// Per-shell band counts of a plain transfer (`transfer::ShellBands::choose`): each shell
    /// keeps the fewest bands whose light under the scene's environment stays within this
    /// relative RMSE of the bake's full bands; 0: every shell keeps every band.
    pub shell_tolerance: f64,
}

/// `compress.method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CompressMethod {
    /// The bake's coefficients as they are.
    None,
    /// k-means, then per-cluster principal components.
    Cpca,
    /// Chosen with the bake by `bake.tolerance` (`select`): CPCA of an 8-band bake, with the
    /// fewest weights that meet the tolerance, where that stores fewer texture layers than
    /// the cheapest plain setting that meets it; else none.
    Auto,
}

impl Default for CompressDesc {
    fn default() -> Self {
        CompressDesc {
            method: CompressMethod::None,
            clusters: 16,
            weights: 24,
            shell_tolerance: 0.0,
        }
    }
}

/// How shells are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    pub mode: RenderMode,
    pub width: u32,
    pub height: u32,
    pub fur_colour: [f64; 3],
    pub skin_colour: [f64; 3],
    pub exposure: f64,
    pub repeat: f64,
    /// Shell level of detail (`[render.lod]`).
    pub lod: LodDesc,
    /// How the shells are filtered where a pixel covers several texels.
    pub filter: Filter,
    /// The order a mesh's shells and fins are drawn in.
    pub order: Order,
    /// The exact order's list nodes per pixel, on average.
    pub exact_fragments: u32,
    /// The sorted order's depth slabs per frame.
    pub order_slices: u32,
    /// Fins on a mesh's edges and on the patch's grid lines (`auto`: on meshes only).
    pub fins: Fins,
    /// The patch's fins per tile and axis.
    pub fin_slices: u32,
    /// The fins' fade: a fin is opaque at a silhouette and fades out as the nearer of its two
    /// faces turns toward the eye, to 0 at this `|eye · N|`.
    pub fin_fade: f64,
    /// Per-hair colour variation (`fur::tint`): each hair's albedo scaled by `1 ± value_jitter`
    /// and turned about grey by up to `± hue_jitter_deg`, seeded. 0 and 0: none.
    pub value_jitter: f64,
    pub hue_jitter_deg: f64,
    /// A strand highlight (`[render.specular]`).
    pub specular: SpecularDesc,
}

/// `[render.specular]`: a Kajiya–Kay highlight along each voxel's hair tangent, lit by the
/// environment's dominant direction and shadowed by the transfer (`render::specular`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpecularDesc {
    /// Off by default: the paper's albedo × light.
    pub enabled: bool,
    /// The highlight's colour (linear, like `render.fur_colour`); it scales the light.
    pub colour: [f64; 3],
    /// The lobe's exponent `p` in `sin(T, H)^p`.
    pub exponent: f64,
    /// The tangent tilted toward the skin normal, `T' = normalize(T + shift N)`.
    pub shift: f64,
}

impl Default for SpecularDesc {
    fn default() -> Self {
        SpecularDesc {
            enabled: false,
            colour: [0.3, 0.3, 0.3],
            exponent: 60.0,
            shift: 0.0,
        }
    }
}

/// How a frame's shell level of detail is chosen (`render::lod`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LodKind {
    /// Always `level`.
    Fixed,
    /// From the fur's projected height in pixels.
    Pixels,
}

/// `[render.lod]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LodDesc {
    pub rule: LodKind,
    /// With `rule = "fixed"`: draw `ceil(shells / 2^level)` shells.
    pub level: u32,
    /// With `rule = "pixels"`: one shell per this many pixels of projected fur height.
    pub pixels_per_shell: f64,
    /// With `rule = "pixels"`: never fewer shells.
    pub min_shells: u32,
    /// With `rule = "pixels"`: the highest level.
    pub max_level: u32,
}

impl Default for LodDesc {
    fn default() -> Self {
        LodDesc {
            rule: LodKind::Fixed,
            level: 0,
            pixels_per_shell: 2.0,
            min_shells: 8,
            max_level: 2,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraDesc {
    pub position: [f64; 3],
    pub target: [f64; 3],
    pub fov_deg: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            mode: RenderMode::Texture,
            width: 1280,
            height: 1024,
            fur_colour: [0.85, 0.6, 0.36],
            skin_colour: [0.16, 0.1, 0.07],
            exposure: 6.0,
            repeat: 3.0,
            lod: LodDesc::default(),
            filter: Filter::Prefiltered,
            order: Order::Sorted,
            exact_fragments: DEFAULT_EXACT_FRAGMENTS,
            order_slices: DEFAULT_ORDER_SLICES,
            fins: Fins::Auto,
            fin_slices: 8,
            fin_fade: 0.3,
            value_jitter: 0.0,
            hue_jitter_deg: 0.0,
            specular: SpecularDesc::default(),
        }
    }
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            position: [0.0, -120.0, 150.0],
            target: [0.0, -10.0, 0.0],
            fov_deg: 40.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VolumeDesc {
    pub width: u32,
    pub height: u32,
    pub shells: u32,
    pub texel_size: f64,
    pub shell_spacing: f64,
    pub coverage: CoverageMode,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BakeSettings {
    pub bands: u32,
    pub directions: u32,
    pub absorption: f64,
    pub skin: Skin,
    pub max_ray_length: f64,
    pub storage: Storage,
    pub tolerance: f64,
    pub method: BakeMethod,
    pub sweep_budget: f64,
    /// Directions whose ray moves less than this many texels sideways per shell walk to the
    /// top exactly in the sweep (`bake::sweep`, "Steep directions"); 0 walks none so.
    pub sweep_steep: f64,
    /// Largest angle (degrees) a bake direction may move onto a lattice direction, one that
    /// crosses a whole number of texels in a whole number of shells within the sweep budget
    /// (`bake::sweep::snap_directions`); the sweep is exact along those. 0 keeps the Fibonacci
    /// set as it is.
    pub snap_deg: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvironmentDesc {
    pub kind: EnvironmentKind,
    pub intensity: f64,
    pub rotation_deg: [f64; 3],
    pub sharpness: f64,
    pub probe: String,
    pub window: ShWindow,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LayerDesc {
    pub name: String,
    pub count: u32,
    pub base_width: [f64; 2],
    pub length: [f64; 2],
    pub tip_width: f64,
    pub curvature: [f64; 2],
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            seed: 1,
            volume: VolumeDesc::default(),
            bake: BakeSettings::default(),
            environment: EnvironmentDesc::default(),
            render: RenderSettings::default(),
            camera: CameraDesc::default(),
            mesh: MeshSettings::default(),
            compress: CompressDesc::default(),
            layers: vec![LayerDesc::undercoat(), LayerDesc::overcoat()],
        }
    }
}

impl Default for VolumeDesc {
    fn default() -> Self {
        VolumeDesc {
            width: 64,
            height: 64,
            shells: 32,
            texel_size: 1.0,
            shell_spacing: 1.0,
            coverage: CoverageMode::Exact,
        }
    }
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            bands: 5,
            directions: 1024,
            absorption: 1.0,
            skin: Skin::Opaque,
            max_ray_length: 256.0,
            storage: Storage::F16,
            tolerance: 0.0,
            method: BakeMethod::Sweep,
            sweep_budget: DEFAULT_SWEEP_BUDGET,
            sweep_steep: DEFAULT_SWEEP_STEEP,
            snap_deg: 0.0,
        }
    }
}

impl Default for EnvironmentDesc {
    fn default() -> Self {
        EnvironmentDesc {
            kind: EnvironmentKind::Green,
            intensity: 1.0,
            rotation_deg: [0.0; 3],
            sharpness: 8.0,
            probe: String::new(),
            window: ShWindow::None,
        }
    }
}

impl Default for LayerDesc {
    /// A layer given in a scene file without some fields takes them from the undercoat.
    fn default() -> Self {
        LayerDesc::undercoat()
    }
}

impl LayerDesc {
    pub fn undercoat() -> Self {
        LayerDesc {
            name: "undercoat".into(),
            count: 6000,
            base_width: [0.2, 0.4],
            length: [0.15, 0.4],
            tip_width: 0.1,
            curvature: [0.0, 0.05],
        }
    }

    pub fn overcoat() -> Self {
        LayerDesc {
            name: "overcoat".into(),
            count: 2500,
            base_width: [0.6, 1.0],
            length: [0.6, 1.0],
            tip_width: 0.2,
            curvature: [0.0, 0.02],
        }
    }
}

/// The rotation `Rz·Ry·Rx` of angles `[x, y, z]` in degrees: the convention of
/// `environment.rotation_deg` and `mesh.rotation_deg`.
pub fn rotation_deg(angles: [f64; 3]) -> glam::DMat3 {
    use glam::DMat3;
    let [x, y, z] = angles.map(f64::to_radians);
    DMat3::from_rotation_z(z) * DMat3::from_rotation_y(y) * DMat3::from_rotation_x(x)
}

/// Hard limits of scene values (also quoted in `default.toml`).
pub mod limits {
    pub const MAX_TILE: u32 = 4096;
    pub const MAX_SHELLS: u32 = 1024;
    /// Voxels in one volume (W·H·S).
    pub const MAX_VOXELS: u64 = 1 << 26;
    pub const MAX_BANDS: u32 = 16;
    pub const MAX_DIRECTIONS: u32 = 1 << 20;
    pub const MAX_LAYERS: usize = 64;
    pub const MAX_HAIRS_PER_LAYER: u32 = 10_000_000;
    pub const MAX_WIDTH_EXACT: f64 = 1000.0;
    /// The paper's limit for the four-case approximation.
    pub const MAX_WIDTH_APPROX: f64 = 1.0;
    pub const MAX_SIZE: f64 = 1e6;
    pub const MAX_ABSORPTION: f64 = 1e6;
    pub const MAX_RAY_LENGTH: f64 = 1e9;
    /// Texel steps of one sweep walk (`bake.sweep_budget`).
    pub const MAX_SWEEP_BUDGET: f64 = 1024.0;
    /// Texels per shell below which a sweep direction walks to the top (`bake.sweep_steep`).
    pub const MAX_SWEEP_STEEP: f64 = 1024.0;
    /// Degrees a bake direction may move onto the lattice (`bake.snap_deg`).
    pub const MAX_SNAP_DEG: f64 = 10.0;
    pub const MAX_CURVATURE: f64 = 1000.0;
    pub const MAX_INTENSITY: f64 = 1e9;
    pub const MAX_SHARPNESS: f64 = 1e4;
}

impl Scene {
    /// Parses a scene from TOML text and validates it. `origin` names the source in errors
    /// (a path, or `<default>`).
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let scene: Scene = toml::from_str(text).map_err(|e| parse_error(text, origin, &e))?;
        scene.validate(origin)?;
        Ok(scene)
    }

    /// Reads and validates a scene file.
    pub fn load(path: &std::path::Path) -> Result<Scene> {
        if path.is_dir() {
            return Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a directory, expected a scene file",
                ),
            ));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Scene::from_toml(&text, &path.display().to_string())
    }

    /// Fur height in world units.
    pub fn fur_height(&self) -> f64 {
        self.volume.shells as f64 * self.volume.shell_spacing
    }

    /// Number of SH functions, `bands²`.
    pub fn num_coeffs(&self) -> usize {
        (self.bake.bands as usize).pow(2)
    }

    /// A stable text form (TOML) of the full, resolved scene.
    pub fn to_toml(&self) -> String {
        // Serialising plain structs of numbers, strings and enums cannot fail.
        toml::to_string(self).unwrap_or_default()
    }
}

/// Turns a toml/serde error into a one-line error with line, column and the dotted key path.
fn parse_error(text: &str, origin: &str, e: &toml::de::Error) -> Error {
    let (line, column, field) = match e.span() {
        Some(span) => locate(text, span.start),
        None => (0, 0, String::from("<document>")),
    };
    Error::SceneParse {
        origin: origin.into(),
        line,
        column,
        field,
        message: e.message().replace('\n', " "),
    }
}

/// 1-based line and column of byte `offset`, and the dotted path `table.key` of the key on
/// that line (or the table header itself).
fn locate(text: &str, offset: usize) -> (usize, usize, String) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[line_start..line_end].trim();

    let header = |l: &str| -> Option<String> {
        let l = l.trim();
        if l.starts_with('[') {
            Some(l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
        } else {
            None
        }
    };
    if let Some(h) = header(line) {
        return (line_no, column, h);
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .find_map(header)
        .unwrap_or_default();
    let key = line.split('=').next().unwrap_or("").trim().to_string();
    let field = match (table.is_empty(), key.is_empty()) {
        (true, _) => key,
        (false, true) => table,
        (false, false) => format!("{table}.{key}"),
    };
    (line_no, column, field)
}
