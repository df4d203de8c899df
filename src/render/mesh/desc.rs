//! What a [`super::MeshRenderer`] is made from and draws each frame: the host's vertex layout
//! and buffers, the UV chart, the creation and frame descriptions, and the checks of a
//! creation description against the device.

use ash::vk;
use glam::Mat4;

use super::super::shells::Mode;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::{shaders, Context};
use crate::transfer::layers_per_shell;

/// The most SH bands the mesh path rotates.
pub const MAX_MESH_BANDS: usize = shaders::MAX_BANDS;

/// Byte strides of the host's vertex streams and its index type, fixed at creation (they are
/// pipeline state).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexLayout {
    /// `vec3` positions.
    pub position_stride: u32,
    /// `vec3` unit normals.
    pub normal_stride: u32,
    /// `vec4` tangents (xyz along ∂P/∂u, w the handedness ±1).
    pub tangent_stride: u32,
    /// `vec2` UV0.
    pub uv_stride: u32,
    /// `vec2` lit-atlas UVs ([`MeshChart::atlas_uvs`]; a host without its own passes its UV0
    /// stream again, with `uv_stride`).
    pub atlas_uv_stride: u32,
    pub index_type: vk::IndexType,
}

/// One vertex stream (or the indices): a buffer of the host's and the byte offset of element 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stream {
    pub buffer: vk::Buffer,
    pub offset: u64,
}

/// The host's mesh for one frame (see the recording contract).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshBuffers {
    pub position: Stream,
    pub normal: Stream,
    pub tangent: Stream,
    pub uv: Stream,
    /// The lit atlas's UVs (the same stream as `uv` where UV0 is unique).
    pub atlas_uv: Stream,
    pub index: Stream,
    /// Vertices in each stream. Every index must be below it: the vertex shader reads the
    /// rotated light at `gl_VertexIndex`, which furprt cannot bounds-check for the host.
    pub vertex_count: u32,
    /// Indices (three per triangle).
    pub index_count: u32,
}

/// The mesh's UV charts on the CPU ([`Mode::Texture`]): the lit atlas is mapped over
/// `atlas_uvs`, which must be unique (`crate::mesh::chart`: UV0 itself where it is, else a
/// TEXCOORD_1 or [`crate::mesh::chart::unique_chart`]'s layout), and relit with the fur tile
/// at UV0 × repeat. The host's triangle indices; skinning moves none of them.
#[derive(Clone, Copy, Debug)]
pub struct MeshChart<'a> {
    /// UV0, one per vertex.
    pub uvs: &'a [glam::Vec2],
    /// The atlas's UVs, one per vertex, inside `[0, 1]²`.
    pub atlas_uvs: &'a [glam::Vec2],
    pub indices: &'a [u32],
}

/// The most texels a lit atlas may have a side.
pub const MAX_ATLAS_SIDE: u32 = 8192;

/// Creation parameters of a [`super::MeshRenderer`].
#[derive(Clone, Debug)]
pub struct MeshRendererDesc<'a> {
    pub volume: &'a DensityVolume,
    /// The bake's transfer texture array (view over all layers).
    pub transfer_view: vk::ImageView,
    /// Its format (`RGBA16F` or `RGBA32F`): fragment mode's filtered copy's, with mips.
    pub transfer_format: vk::Format,
    pub bands: usize,
    /// The host's attachments, as [`super::super::ShellRendererDesc::target`].
    pub target: crate::gpu::graphics::TargetDesc,
    /// The modes frames may use; nothing is built for the others.
    pub modes: &'a [Mode],
    pub layout: VertexLayout,
    /// Tiles per unit of UV, along u and v.
    pub uv_repeat: [f32; 2],
    /// The UV chart; needed for [`Mode::Texture`] only.
    pub chart: Option<MeshChart<'a>>,
    /// The most vertices a frame's mesh may have (sizes the rotated-light buffer).
    pub max_vertices: u32,
    /// Levels of detail frames may use, as [`super::super::ShellRendererDesc::lod_levels`].
    pub lod_levels: u32,
    /// The mesh on the CPU, to build fins on its edges ([`super::fins`]); `None`: no fins.
    /// With fins, every frame reads the position and UV streams as storage buffers too.
    pub fins: Option<MeshGeometry<'a>>,
    /// The mesh on the CPU as every frame will pass it (vertex for vertex), to move the shells
    /// of the copies of one position together along their area-weighted mean normal, so no
    /// gap opens at a hard edge (docs/characters.md, "The extrusion normal"); `None`: each
    /// vertex along its own normal (a host whose mesh has no hard edges).
    pub smooth_extrusion: Option<MeshGeometry<'a>>,
    /// Where fur grows: one factor in `[0, 1]` per vertex (`max_vertices` of them) scaling the
    /// fur's opacity as the density map does, 0 the bare skin (`crate::mesh::Mesh::fur_mask`);
    /// `None`: fur everywhere, at no cost (the shaders' MASK constant is off).
    pub fur_mask: Option<&'a [f32]>,
    /// Length, density and colour maps over the UV chart ([`super::SurfaceMaps`]).
    pub maps: super::SurfaceMaps<'a>,
    /// Per-hair colour variation, as [`super::super::ShellRendererDesc::tint`].
    pub tint: Option<&'a crate::fur::TintVolume>,
    /// Hair tangents for the strand highlight, as
    /// [`super::super::ShellRendererDesc::tangents`]; with them every frame's vertex shaders
    /// read the tangent stream as a storage buffer too.
    pub tangents: Option<&'a crate::fur::TangentVolume>,
    /// How the shells are filtered, as [`super::super::ShellRendererDesc::filter`]
    /// (docs/filtering.md, "Meshes").
    pub filter: crate::scene::Filter,
    /// The bind pose's level-zero bound ([`super::MeshFootprint::new`]): with mips, a frame
    /// in which no pixel covers more than a texel is drawn by the unfiltered shells, the
    /// same image at their cost; `None`: every frame filtered.
    pub footprint: Option<super::MeshFootprint>,
    /// The order the shells and fins are drawn in ([`super::MeshOrder`]; docs/meshes.md,
    /// "Three orders").
    pub order: super::MeshOrder<'a>,
    /// Fur that moves ([`MeshDynamicsDesc`], docs/dynamics.md); `None`: straight fur, and
    /// nothing is built for it.
    pub dynamics: Option<MeshDynamicsDesc>,
}

/// How a mesh's fur moves (docs/dynamics.md): the tips' spring, the bend law and the bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshDynamicsDesc {
    pub spring: crate::fur::dynamics::Spring,
    /// The bend law's exponent `p`: shell `s` moves by `x (h_s / H)^p`.
    pub exponent: f32,
    /// The tip's tangential offset is capped at this fraction of the fur height.
    pub max_bend: f32,
    /// A vertex jumping farther than this in one frame restarts its tip (world units).
    pub teleport: f32,
}

impl MeshDynamicsDesc {
    /// Refuses a bend law or bound out of range, naming the field.
    pub fn check(&self) -> Result<()> {
        let bad = |field: &'static str, v: f32, allowed: &str| Error::Argument {
            field,
            value: v.to_string(),
            allowed: allowed.into(),
        };
        if !(0.5..=8.0).contains(&self.exponent) {
            return Err(bad("mesh.dynamics.exponent", self.exponent, "0.5 ..= 8"));
        }
        if !(0.0..=4.0).contains(&self.max_bend) {
            return Err(bad(
                "mesh.dynamics.max_bend",
                self.max_bend,
                "0 ..= 4 (of the fur height)",
            ));
        }
        if !(self.teleport.is_finite() && self.teleport > 0.0) {
            return Err(bad(
                "mesh.dynamics.teleport",
                self.teleport,
                "finite, > 0 (world units)",
            ));
        }
        // The spring was checked when made; a hand-built one is checked again.
        crate::fur::dynamics::Spring::new(self.spring.stiffness, self.spring.damping)?;
        Ok(())
    }
}

/// A mesh's positions, normals and triangle list on the CPU (the fins' edge adjacency, the
/// extrusion's welds).
#[derive(Clone, Copy, Debug)]
pub struct MeshGeometry<'a> {
    pub positions: &'a [glam::Vec3],
    pub normals: &'a [glam::Vec3],
    pub indices: &'a [u32],
}

/// Per-frame parameters.
#[derive(Clone, Debug)]
pub struct MeshFrameDesc<'a> {
    /// Mesh → the host's world.
    pub model: Mat4,
    /// World → view and view → clip (Vulkan clip space, depth 0..1).
    pub view: Mat4,
    pub proj: Mat4,
    /// The viewport (and scissor); `None`: the whole `extent` of the draw call.
    pub viewport: Option<vk::Viewport>,
    pub mesh: MeshBuffers,
    /// Fur height in world units.
    pub fur_height: f32,
    /// The world environment's SH coefficients (`bands²`).
    pub env: &'a [f64],
    pub fur_colour: [f32; 3],
    pub skin_colour: [f32; 3],
    pub mode: Mode,
    /// The level of detail, as [`super::super::FrameDesc::lod`].
    pub lod: u32,
    /// Fins, with this fade of `|eye · N|` (`0 ..= 1`; [`super::fins::fin_opacity`]); `None`:
    /// none. Needs a renderer built with [`MeshRendererDesc::fins`].
    pub fins: Option<f32>,
    /// The strand highlight (needs [`MeshRendererDesc::tangents`]).
    pub specular: Option<super::super::Specular>,
    /// Which uniform slot this frame uses (`0..FRAMES_IN_FLIGHT`).
    pub frame_slot: usize,
    /// Fur that moves: this frame's step of the tips, then the shells bent by them (needs
    /// [`MeshRendererDesc::dynamics`]); `None`: straight fur, the tips kept as they were.
    pub dynamics: Option<super::DynamicsFrame>,
}

/// What a renderer was built with, that its frames are checked against.
pub(super) struct Built {
    pub(super) modes: [bool; 3],
    pub(super) lod_levels: u32,
    pub(super) bands: usize,
    pub(super) max_vertices: u32,
    pub(super) fins: bool,
    /// The vertices the extrusion's weld table covers (0: no table).
    pub(super) weld_vertices: u32,
    pub(super) specular: bool,
    pub(super) layout: VertexLayout,
    pub(super) dynamics: bool,
}

impl MeshFrameDesc<'_> {
    /// Refuses a frame a renderer `built` so cannot record (the patch renderer's checks, and a
    /// mesh it was not sized or laid out for).
    pub(super) fn check(&self, built: &Built) -> Result<()> {
        let frame = self;
        super::super::resources::check_slot("MeshFrameDesc::frame_slot", frame.frame_slot)?;
        let fields = ("MeshFrameDesc::mode", "MeshRendererDesc::modes");
        super::super::resources::check_mode(fields, &built.modes, frame.mode)?;
        let fields = ("MeshFrameDesc::lod", "MeshRendererDesc::lod_levels");
        super::super::resources::check_lod(fields, built.lod_levels, frame.lod)?;
        let field = "MeshFrameDesc::specular";
        super::super::resources::check_specular(field, built.specular, frame.specular.is_some())?;
        let k = built.bands * built.bands;
        if frame.env.len() != k {
            return Err(Error::Argument {
                field: "MeshFrameDesc::env",
                value: format!("{} coefficients", frame.env.len()),
                allowed: format!("{k} (bands²)"),
            });
        }
        let m = &frame.mesh;
        if m.vertex_count == 0 || m.vertex_count > built.max_vertices {
            return Err(Error::Argument {
                field: "MeshBuffers::vertex_count",
                value: m.vertex_count.to_string(),
                allowed: format!(
                    "1 ..= {} (MeshRendererDesc::max_vertices)",
                    built.max_vertices
                ),
            });
        }
        if built.weld_vertices > 0 && m.vertex_count != built.weld_vertices {
            return Err(Error::Argument {
                field: "MeshBuffers::vertex_count",
                value: m.vertex_count.to_string(),
                allowed: format!(
                    "{} (MeshRendererDesc::smooth_extrusion's vertices)",
                    built.weld_vertices
                ),
            });
        }
        if m.index_count % 3 != 0 {
            return Err(Error::Argument {
                field: "MeshBuffers::index_count",
                value: m.index_count.to_string(),
                allowed: "a multiple of 3 (a triangle list)".into(),
            });
        }
        for (field, s) in [
            ("MeshBuffers::normal.offset", m.normal),
            ("MeshBuffers::tangent.offset", m.tangent),
        ] {
            if s.offset % 4 != 0 || s.offset / 4 > u32::MAX as u64 {
                return Err(Error::Argument {
                    field,
                    value: s.offset.to_string(),
                    allowed: "a multiple of 4 below 16 GiB (the rotation pass reads floats)".into(),
                });
            }
        }
        if frame.dynamics.is_some() && !built.dynamics {
            return Err(Error::Argument {
                field: "MeshFrameDesc::dynamics",
                value: "a step".into(),
                allowed: "None: the renderer was built without MeshRendererDesc::dynamics".into(),
            });
        }
        if frame.dynamics.is_some() && frame.mesh.position.offset % 4 != 0 {
            return Err(Error::Argument {
                field: "MeshBuffers::position.offset",
                value: frame.mesh.position.offset.to_string(),
                allowed: "a multiple of 4 (the dynamics pass reads floats)".into(),
            });
        }
        let fields = ("MeshFrameDesc::fins", "MeshRendererDesc::fins");
        super::super::resources::check_fins(fields, built.fins, frame.fins)?;
        if frame.fins.is_some() {
            let l = built.layout;
            for (field, s, stride) in [
                (
                    "MeshBuffers::position.offset",
                    m.position,
                    l.position_stride,
                ),
                ("MeshBuffers::uv.offset", m.uv, l.uv_stride),
                (
                    "MeshBuffers::atlas_uv.offset",
                    m.atlas_uv,
                    l.atlas_uv_stride,
                ),
            ] {
                if s.offset % 4 != 0 || s.offset / 4 > u32::MAX as u64 || stride % 4 != 0 {
                    return Err(Error::Argument {
                        field,
                        value: format!("offset {}, stride {stride}", s.offset),
                        allowed: "multiples of 4 below 16 GiB (the fins read floats)".into(),
                    });
                }
            }
        }
        let height_ok = frame.fur_height.is_finite() && frame.fur_height >= 0.0;
        if !height_ok {
            return Err(Error::Argument {
                field: "MeshFrameDesc::fur_height",
                value: frame.fur_height.to_string(),
                allowed: "finite, >= 0".into(),
            });
        }
        Ok(())
    }
}

/// What [`MeshRendererDesc::check`] derives: the rotated light's bytes and the lit atlas's
/// size (`[0, 0]` without texture mode).
pub(super) struct Checked {
    pub(super) light_bytes: u64,
    pub(super) atlas_size: [u32; 2],
}

impl MeshRendererDesc<'_> {
    /// Checks every field against its range and the device's limits.
    pub(super) fn check(&self, ctx: &Context) -> Result<Checked> {
        super::super::resources::check_lod_levels("MeshRendererDesc::lod_levels", self.lod_levels)?;
        self.target.check(ctx)?;
        if self.modes.is_empty() {
            return Err(Error::Argument {
                field: "MeshRendererDesc::modes",
                value: "none".into(),
                allowed: "one or more of fragment, floor".into(),
            });
        }
        if self.bands == 0 || self.bands > MAX_MESH_BANDS {
            return Err(Error::Argument {
                field: "bake.bands",
                value: self.bands.to_string(),
                allowed: format!("1 ..= {MAX_MESH_BANDS} on a mesh (the rotation pass's limit)"),
            });
        }
        if let Some(m) = self.fur_mask {
            if m.len() != self.max_vertices as usize {
                return Err(Error::Argument {
                    field: "MeshRendererDesc::fur_mask",
                    value: format!("{} values", m.len()),
                    allowed: format!("{}, one per vertex (max_vertices)", self.max_vertices),
                });
            }
            if let Some(i) = m.iter().position(|v| !(0.0..=1.0).contains(v)) {
                return Err(Error::Argument {
                    field: "MeshRendererDesc::fur_mask",
                    value: format!("[{i}] = {}", m[i]),
                    allowed: "0 ..= 1".into(),
                });
            }
        }
        let l = self.layout;
        for (field, stride, min) in [
            ("VertexLayout::position_stride", l.position_stride, 12),
            ("VertexLayout::normal_stride", l.normal_stride, 12),
            ("VertexLayout::tangent_stride", l.tangent_stride, 16),
            ("VertexLayout::uv_stride", l.uv_stride, 8),
            ("VertexLayout::atlas_uv_stride", l.atlas_uv_stride, 8),
        ] {
            let max = ctx.limits().max_vertex_input_binding_stride;
            if stride < min || stride % 4 != 0 || stride > max {
                return Err(Error::Argument {
                    field,
                    value: stride.to_string(),
                    allowed: format!("a multiple of 4 in {min} ..= {max}"),
                });
            }
        }
        if !matches!(l.index_type, vk::IndexType::UINT16 | vk::IndexType::UINT32) {
            return Err(Error::Argument {
                field: "VertexLayout::index_type",
                value: format!("{:?}", l.index_type),
                allowed: "UINT16 or UINT32".into(),
            });
        }
        let vol = self.volume;
        let layers = layers_per_shell(self.bands * self.bands) as u64;
        let light_bytes = (self.max_vertices.max(1) as u64) * layers * 16;
        let max_range = ctx.limits().max_storage_buffer_range as u64;
        if self.max_vertices == 0 || light_bytes > max_range {
            return Err(Error::DeviceLimit {
                field: "MeshRendererDesc::max_vertices".into(),
                what: format!(
                    "{} vertices × {layers} vec4 of rotated light",
                    self.max_vertices
                ),
                needed: light_bytes,
                limit: "maxStorageBufferRange",
                max: max_range,
            });
        }
        if vol.shells as u64 > ctx.limits().max_image_array_layers as u64 {
            return Err(Error::DeviceLimit {
                field: "volume.shells".into(),
                what: "density array layers".into(),
                needed: vol.shells as u64,
                limit: "maxImageArrayLayers",
                max: ctx.limits().max_image_array_layers as u64,
            });
        }
        if !self
            .uv_repeat
            .iter()
            .all(|r| r.is_finite() && *r > 0.0 && *r <= 1e4)
        {
            return Err(Error::Argument {
                field: "mesh.uv_repeat",
                value: format!("{:?}", self.uv_repeat),
                allowed: "finite, > 0 and <= 10000".into(),
            });
        }
        let atlas_size = if self.modes.contains(&Mode::Texture) {
            atlas_size(ctx, self)?
        } else {
            [0, 0]
        };
        Ok(Checked {
            light_bytes,
            atlas_size,
        })
    }
}

/// The lit atlas's size, `ceil(tile × repeat)` a side, checked against the chart and the
/// device.
fn atlas_size(ctx: &Context, desc: &MeshRendererDesc<'_>) -> Result<[u32; 2]> {
    let Some(chart) = desc.chart else {
        return Err(Error::Argument {
            field: "MeshRendererDesc::chart",
            value: "None".into(),
            allowed: "the mesh's UVs and indices: texture mode maps its lit atlas over them".into(),
        });
    };
    if chart.atlas_uvs.len() != chart.uvs.len() {
        return Err(Error::Argument {
            field: "MeshChart::atlas_uvs",
            value: format!("{} values", chart.atlas_uvs.len()),
            allowed: format!("{}, one per UV0", chart.uvs.len()),
        });
    }
    if let Some(i) = chart
        .indices
        .iter()
        .position(|&i| i as usize >= chart.uvs.len())
    {
        return Err(Error::Argument {
            field: "MeshChart::indices",
            value: format!("indices[{i}] = {}", chart.indices[i]),
            allowed: format!("0 ..< {} (the UV count)", chart.uvs.len()),
        });
    }
    if !chart
        .uvs
        .iter()
        .chain(chart.atlas_uvs)
        .all(|t| t.is_finite())
    {
        return Err(Error::Argument {
            field: "MeshChart::uvs / atlas_uvs",
            value: "NaN or Inf".into(),
            allowed: "finite UVs".into(),
        });
    }
    let vol = desc.volume;
    let size = lit_atlas_size([vol.width, vol.height], desc.uv_repeat).map(f64::from);
    let max = ctx.limits().max_image_dimension2_d.min(MAX_ATLAS_SIDE);
    if size.iter().any(|s| *s > max as f64) {
        return Err(Error::DeviceLimit {
            field: "volume.width/height × mesh.uv_repeat".into(),
            what: format!("a {}×{} lit atlas", size[0], size[1]),
            needed: size[0].max(size[1]) as u64,
            limit: "maxImageDimension2D (furprt caps it at 8192)",
            max: max as u64,
        });
    }
    Ok(size.map(|s| s as u32))
}

/// The lit atlas's size for a `tile` (texels) laid `repeat` times over UV0:
/// `ceil(tile × repeat)` a side (saturating; the renderer refuses one past the device's
/// limit), so with a whole repeat the atlas's texels over UV0 are the tile's.
pub fn lit_atlas_size(tile: [usize; 2], repeat: [f32; 2]) -> [u32; 2] {
    let side = |t: usize, r: f32| (t as f64 * r as f64).ceil().clamp(1.0, u32::MAX as f64) as u32;
    [side(tile[0], repeat[0]), side(tile[1], repeat[1])]
}
