//! Either surface behind one record-only type: [`SurfaceRenderer`] is the patch's
//! [`ShellRenderer`] or the mesh's [`MeshRenderer`] with the mesh it uploaded, and
//! [`SurfaceFrame`] the matching frame description. [`TransferArray`] is a baked transfer
//! uploaded as the texture array both read. [`super::Offscreen`] and the viewer
//! (`furprt view`) are hosts of these; an engine that knows its surface uses the two renderers
//! directly.

use ash::vk;

use super::mesh::{MeshChart, MeshFrameDesc, MeshRenderer, MeshRendererDesc, MeshUpload};
use super::shells::{FrameDesc, ShellRenderer, ShellRendererDesc};
use crate::compress::Compressed;
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::{Buffer, Image};
use crate::gpu::Context;
use crate::mesh::Mesh;
use crate::scene::Storage;
use crate::transfer::{Transfer, TransferLayout};

/// The most clusters a compressed transfer may have in f16 storage (integers are exact in f16
/// up to 2048).
pub const MAX_F16_CLUSTERS: usize = 2048;

/// What fur grows on.
#[derive(Clone, Copy, Debug)]
pub enum Surface<'a> {
    /// The flat tiled patch ([`ShellRenderer`]).
    Patch,
    /// A mesh, uploaded by the renderer ([`MeshUpload`]).
    Mesh(MeshSurface<'a>),
}

/// A mesh to grow fur on.
#[derive(Clone, Copy, Debug)]
pub struct MeshSurface<'a> {
    pub mesh: &'a Mesh,
    /// Tiles per unit of UV, along u and v.
    pub uv_repeat: [f32; 2],
    /// Build fins on the mesh's edges (frames then choose, `MeshFrameDesc::fins`).
    pub fins: bool,
    /// Move the shells along the smoothed extrusion normal (`MeshRendererDesc::smooth_extrusion`;
    /// true unless a test shows the per-vertex normal's gaps).
    pub smooth_extrusion: bool,
    /// Length, density and colour maps over its UVs.
    pub maps: crate::render::mesh::SurfaceMaps<'a>,
    /// Fur that moves (`MeshRendererDesc::dynamics`); `None`: straight fur.
    pub dynamics: Option<crate::render::mesh::MeshDynamicsDesc>,
}

/// Creation parameters of a [`SurfaceRenderer`].
#[derive(Clone, Debug)]
pub struct SurfaceRendererDesc<'a> {
    /// What either renderer is made from (the transfer view, e.g. [`TransferArray::view`]).
    pub base: ShellRendererDesc<'a>,
    pub surface: Surface<'a>,
    /// A mesh's order (the patch's is always the shell order, exact there).
    pub order: crate::scene::Order,
    /// The exact order's lists (read with [`crate::scene::Order::Exact`] only).
    pub exact: crate::render::mesh::ExactDesc,
    /// The sorted order's depth slabs per frame ([`crate::render::mesh::SortedDesc::slices`]).
    pub slices: u32,
}

/// A frame of either surface.
#[derive(Clone, Debug)]
// One or two per frame, on the stack: boxing the mesh's would cost an allocation a frame.
#[allow(clippy::large_enum_variant)]
pub enum SurfaceFrame<'a> {
    Patch(FrameDesc<'a>),
    Mesh(MeshFrameDesc<'a>),
}

impl<'a> SurfaceFrame<'a> {
    /// The same frame in uniform slot `slot`.
    pub fn with_slot(&self, slot: usize) -> SurfaceFrame<'a> {
        match self {
            SurfaceFrame::Patch(f) => SurfaceFrame::Patch(FrameDesc {
                frame_slot: slot,
                ..f.clone()
            }),
            SurfaceFrame::Mesh(f) => SurfaceFrame::Mesh(MeshFrameDesc {
                frame_slot: slot,
                ..f.clone()
            }),
        }
    }

    /// The frame's viewport (`None`: the whole extent).
    pub fn viewport(&self) -> Option<vk::Viewport> {
        match self {
            SurfaceFrame::Patch(f) => f.viewport,
            SurfaceFrame::Mesh(f) => f.viewport,
        }
    }

    /// The frame's uniform slot.
    pub fn slot(&self) -> usize {
        match self {
            SurfaceFrame::Patch(f) => f.frame_slot,
            SurfaceFrame::Mesh(f) => f.frame_slot,
        }
    }

    /// The same frame with its projection followed by `clip` (a clip-space change, e.g.
    /// [`super::reverse_z`]).
    pub fn with_clip(&self, clip: glam::Mat4) -> SurfaceFrame<'a> {
        match self {
            SurfaceFrame::Patch(f) => SurfaceFrame::Patch(FrameDesc {
                proj: clip * f.proj,
                ..f.clone()
            }),
            SurfaceFrame::Mesh(f) => SurfaceFrame::Mesh(MeshFrameDesc {
                proj: clip * f.proj,
                ..f.clone()
            }),
        }
    }

    /// The same frame at level of detail `lod`.
    pub fn with_lod(&self, lod: u32) -> SurfaceFrame<'a> {
        match self {
            SurfaceFrame::Patch(f) => SurfaceFrame::Patch(FrameDesc { lod, ..f.clone() }),
            SurfaceFrame::Mesh(f) => SurfaceFrame::Mesh(MeshFrameDesc { lod, ..f.clone() }),
        }
    }
}

enum Technique {
    Patch(Box<ShellRenderer>),
    Mesh(Box<(MeshRenderer, MeshUpload)>),
}

/// The patch's or a mesh's renderer; its calls take the matching [`SurfaceFrame`] and refuse
/// the other with an error.
pub struct SurfaceRenderer {
    technique: Technique,
}

/// The mesh's level-zero bound ([`MeshFootprint`]) over every grid its shells sample: the
/// tile, the maps given and, in texture mode, the lit atlas.
fn footprint(
    mesh: &crate::mesh::Mesh,
    repeat: [f32; 2],
    b: &ShellRendererDesc<'_>,
    maps: &crate::render::mesh::SurfaceMaps<'_>,
) -> Option<crate::render::mesh::MeshFootprint> {
    let tile = [b.volume.width, b.volume.height];
    let per_uv = |t: usize, r: f32| t as f64 * r as f64;
    let mut grids: Vec<(&[glam::Vec2], [f64; 2])> = vec![(
        &mesh.uvs,
        [per_uv(tile[0], repeat[0]), per_uv(tile[1], repeat[1])],
    )];
    let sizes = [
        maps.length.map(|m| m.dimensions()),
        maps.density.map(|m| m.dimensions()),
        maps.colour.map(|m| m.dimensions()),
    ];
    grids.extend(
        sizes
            .iter()
            .flatten()
            .map(|&(w, h)| (&mesh.uvs[..], [w as f64, h as f64])),
    );
    if b.modes.contains(&crate::render::Mode::Texture) {
        let atlas = if mesh.atlas_uvs.is_empty() {
            &mesh.uvs
        } else {
            &mesh.atlas_uvs
        };
        let [w, h] = crate::render::mesh::lit_atlas_size(tile, repeat);
        grids.push((atlas, [w as f64, h as f64]));
    }
    crate::render::mesh::MeshFootprint::new(&mesh.positions, &mesh.indices, &grids)
}

fn wrong_surface(call: &'static str) -> Error {
    Error::Argument {
        field: call,
        value: "a frame of the other surface".into(),
        allowed: "a SurfaceFrame of the surface the renderer was built on".into(),
    }
}

impl SurfaceRenderer {
    pub fn new(ctx: &Context, desc: &SurfaceRendererDesc<'_>) -> Result<SurfaceRenderer> {
        let b = &desc.base;
        let technique = match desc.surface {
            Surface::Patch => Technique::Patch(Box::new(ShellRenderer::new(ctx, b)?)),
            Surface::Mesh(_) if b.shell_bands.is_some_and(|s| !s.is_uniform()) => {
                return Err(Error::Argument {
                    field: "ShellRendererDesc::shell_bands",
                    value: "per-shell band counts on a mesh".into(),
                    allowed: "None on a mesh: upload ShellBands::truncate's transfer \
                              (docs/compression.md)"
                        .into(),
                })
            }
            Surface::Mesh(_) if b.compressed.is_some() => {
                return Err(Error::Argument {
                    field: "ShellRendererDesc::compressed",
                    value: "a compressed transfer on a mesh".into(),
                    allowed: "None on a mesh: upload its reconstruction \
                              (Compressed::reconstruct, docs/compression.md)"
                        .into(),
                })
            }
            Surface::Mesh(MeshSurface {
                mesh,
                uv_repeat,
                fins,
                smooth_extrusion,
                maps,
                dynamics,
            }) => {
                let mut upload = MeshUpload::new(ctx, mesh)?;
                let geometry = crate::render::mesh::MeshGeometry {
                    positions: &mesh.positions,
                    normals: &mesh.normals,
                    indices: &mesh.indices,
                };
                use crate::render::mesh::{MeshOrder, SortedDesc};
                let order = match desc.order {
                    crate::scene::Order::Shell => MeshOrder::Shell,
                    crate::scene::Order::Sorted => MeshOrder::Sorted(SortedDesc {
                        geometry,
                        max_triangles: crate::mesh::clusters::DEFAULT_MAX_TRIANGLES,
                        slices: desc.slices,
                    }),
                    crate::scene::Order::Exact => MeshOrder::Exact(desc.exact),
                };
                let r = MeshRenderer::new(
                    ctx,
                    &MeshRendererDesc {
                        order,
                        dynamics,
                        volume: b.volume,
                        transfer_view: b.transfer_view,
                        transfer_format: b.transfer_format,
                        bands: b.bands,
                        target: b.target,
                        modes: b.modes,
                        lod_levels: b.lod_levels,
                        tint: b.tint,
                        tangents: b.tangents,
                        filter: b.filter,
                        footprint: if b.filter_every_frame {
                            None
                        } else {
                            footprint(mesh, uv_repeat, b, &maps)
                        },
                        fins: fins.then_some(geometry),
                        smooth_extrusion: smooth_extrusion.then_some(geometry),
                        fur_mask: (!mesh.fur_mask.is_empty()).then_some(&mesh.fur_mask[..]),
                        maps,
                        layout: MeshUpload::LAYOUT,
                        max_vertices: upload.vertex_count(),
                        uv_repeat,
                        chart: Some(MeshChart {
                            uvs: &mesh.uvs,
                            atlas_uvs: if mesh.atlas_uvs.is_empty() {
                                &mesh.uvs
                            } else {
                                &mesh.atlas_uvs
                            },
                            indices: &mesh.indices,
                        }),
                    },
                );
                match r {
                    Ok(r) => Technique::Mesh(Box::new((r, upload))),
                    Err(e) => {
                        let _ = upload.destroy(ctx);
                        return Err(e);
                    }
                }
            }
        };
        Ok(SurfaceRenderer { technique })
    }

    /// The mesh renderer and the mesh it uploaded; `None` on the patch.
    /// The patch's [`ShellRenderer::set_mip_timestamps`]; false (nothing set) on a mesh, whose
    /// lit atlas has no mip chain yet.
    pub fn set_mip_timestamps(&mut self, queries: Option<(vk::QueryPool, u32)>) -> bool {
        match &mut self.technique {
            Technique::Patch(p) => {
                p.set_mip_timestamps(queries);
                true
            }
            Technique::Mesh(_) => false,
        }
    }

    /// The patch's renderer; `None` on a mesh.
    pub fn patch(&self) -> Option<&ShellRenderer> {
        match &self.technique {
            Technique::Patch(p) => Some(p),
            Technique::Mesh(_) => None,
        }
    }

    /// A mesh's [`MeshRenderer::set_dynamics_timestamps`]; false (nothing set) on the patch,
    /// whose fur does not move.
    pub fn set_dynamics_timestamps(&mut self, queries: Option<(vk::QueryPool, u32)>) -> bool {
        match &mut self.technique {
            Technique::Mesh(m) => {
                m.0.set_dynamics_timestamps(queries);
                true
            }
            Technique::Patch(_) => false,
        }
    }

    /// Restarts a mesh's fur tips ([`MeshRenderer::reset_dynamics`]; nothing on the patch).
    pub fn reset_dynamics(&mut self) {
        if let Technique::Mesh(m) = &mut self.technique {
            m.0.reset_dynamics();
        }
    }

    pub fn mesh(&self) -> Option<(&MeshRenderer, &MeshUpload)> {
        match &self.technique {
            Technique::Mesh(m) => Some((&m.0, &m.1)),
            Technique::Patch(_) => None,
        }
    }

    /// Records the renderer's (and the mesh's) uploads.
    ///
    /// # Safety
    /// * As for [`ShellRenderer::record_upload`] and [`MeshRenderer::record_upload`].
    pub unsafe fn record_upload(&self, ctx: &Context, cmd: vk::CommandBuffer) -> Result<()> {
        // SAFETY: the caller's contract.
        unsafe {
            match &self.technique {
                Technique::Patch(s) => s.record_upload(ctx, cmd),
                Technique::Mesh(m) => m.0.record_upload(ctx, cmd),
            }
        }
    }

    /// Records the frame's work before its rendering, for a rendering of `extent` (the patch's
    /// choice of pipelines; a mesh ignores it).
    ///
    /// # Safety
    /// * As for [`ShellRenderer::record_prepare`] and [`MeshRenderer::record_prepare`].
    pub unsafe fn record_prepare(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        frame: &SurfaceFrame<'_>,
        extent: vk::Extent2D,
    ) -> Result<()> {
        // SAFETY: the caller's contract.
        unsafe {
            match (&mut self.technique, frame) {
                (Technique::Patch(s), SurfaceFrame::Patch(f)) => {
                    s.record_prepare(ctx, cmd, f, extent)
                }
                (Technique::Mesh(m), SurfaceFrame::Mesh(f)) => {
                    m.0.record_prepare(ctx, cmd, f, extent)
                }
                _ => Err(wrong_surface("SurfaceRenderer::record_prepare")),
            }
        }
    }

    /// Records the frame's draws inside the host's rendering.
    ///
    /// # Safety
    /// * As for [`ShellRenderer::record_shells`] and [`MeshRenderer::record_draw`].
    pub unsafe fn record_draw(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        frame: &SurfaceFrame<'_>,
    ) -> Result<()> {
        // SAFETY: the caller's contract.
        unsafe {
            match (&self.technique, frame) {
                (Technique::Patch(s), SurfaceFrame::Patch(f)) => {
                    s.record_shells(ctx, cmd, extent, f)
                }
                (Technique::Mesh(m), SurfaceFrame::Mesh(f)) => m.0.record_draw(ctx, cmd, extent, f),
                _ => Err(wrong_surface("SurfaceRenderer::record_draw")),
            }
        }
    }

    /// Destroys everything this renderer created (the mesh's buffers too).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        match &mut self.technique {
            Technique::Patch(s) => s.destroy(ctx),
            Technique::Mesh(m) => m.0.destroy(ctx).and(m.1.destroy(ctx)),
        }
    }
}

/// A baked transfer as the texture array the renderers read ([`TransferLayout`]), and the
/// staging buffer it is copied from.
pub struct TransferArray {
    image: Option<Image>,
    staging: Option<Buffer>,
}

/// A transfer uploaded for a surface in the form that surface draws
/// ([`TransferArray::for_surface`]), and what its renderer is to be told of it.
pub struct SurfaceTransfer<'a> {
    pub array: TransferArray,
    /// The bands drawn (`ShellRendererDesc::bands`).
    pub bands: usize,
    /// `ShellRendererDesc::compressed` and `shell_bands`: the forms given, on the patch; `None`
    /// on a mesh.
    pub compressed: Option<&'a Compressed>,
    pub shell_bands: Option<&'a crate::transfer::ShellBands>,
}

impl TransferArray {
    /// `t` uploaded for `surface` in `compressed` or `shell_bands` form (at most one): on the
    /// patch that form itself; on a mesh, whose per-point frame would need every cluster's
    /// projections per point, the plain array of its reconstruction
    /// (`Compressed::reconstruct`, `ShellBands::truncate`; docs/compression.md, "On meshes").
    pub fn for_surface<'a>(
        ctx: &Context,
        (t, storage): (&Transfer, Storage),
        surface: Surface<'_>,
        compressed: Option<&'a Compressed>,
        shell_bands: Option<&'a crate::transfer::ShellBands>,
    ) -> Result<SurfaceTransfer<'a>> {
        let plain = |t: &Transfer| -> Result<SurfaceTransfer<'a>> {
            Ok(SurfaceTransfer {
                array: TransferArray::new(ctx, t, storage)?,
                bands: t.bands,
                compressed: None,
                shell_bands: None,
            })
        };
        let mesh = matches!(surface, Surface::Mesh(_));
        let array = match (compressed, shell_bands) {
            (Some(c), _) if mesh => return plain(&c.reconstruct()),
            (None, Some(b)) if mesh => return plain(&b.truncate(t)),
            (Some(c), _) => TransferArray::compressed(ctx, c, storage)?,
            (None, Some(b)) => TransferArray::per_shell(ctx, t, b, storage)?,
            (None, None) => return plain(t),
        };
        Ok(SurfaceTransfer {
            array,
            bands: t.bands,
            compressed,
            shell_bands,
        })
    }

    /// Packs `t` as `storage` into a staging buffer and creates the array; refuses more layers
    /// than the device's `maxImageArrayLayers`.
    pub fn new(ctx: &Context, t: &Transfer, storage: Storage) -> Result<TransferArray> {
        let layout = TransferLayout::of(t, storage);
        let field = "volume.shells × ceil(bake.bands² / 4)";
        let layers = layout.layers() as u32;
        Self::from_bytes(ctx, (&layout, layers), field, &layout.pack(t))
    }

    /// `t` in the per-shell layout of `bands` (`transfer::ShellBands`: each shell its own
    /// `ceil(b_s²/4)` layers, one after another).
    pub fn per_shell(
        ctx: &Context,
        t: &Transfer,
        bands: &crate::transfer::ShellBands,
        storage: Storage,
    ) -> Result<TransferArray> {
        bands.check(t.shells, t.bands)?;
        let layout = TransferLayout::of(t, storage);
        let field = "Σ ceil(b_s² / 4) over the shells (compress.shell_tolerance)";
        let layers = bands.total_layers() as u32;
        Self::from_bytes(ctx, (&layout, layers), field, &bands.pack(t, storage))
    }

    /// The stored form of a compressed transfer (`Compressed::stored`: per voxel its cluster
    /// id and `M` weights, as `M + 1` coefficients of the same layout). With f16 storage the
    /// ids must be exact in f16: at most 2048 clusters.
    pub fn compressed(ctx: &Context, c: &Compressed, storage: Storage) -> Result<TransferArray> {
        if storage == Storage::F16 && c.clusters > MAX_F16_CLUSTERS {
            return Err(Error::Argument {
                field: "bake.clusters",
                value: c.clusters.to_string(),
                allowed: format!("1 ..= {MAX_F16_CLUSTERS} with f16 storage (ids are f16)"),
            });
        }
        let layout = TransferLayout {
            width: c.width,
            height: c.height,
            shells: c.shells,
            coeffs: c.values_per_voxel(),
            storage,
        };
        let field = "volume.shells × ceil((bake.weights + 1) / 4)";
        let layers = layout.layers() as u32;
        Self::from_bytes(
            ctx,
            (&layout, layers),
            field,
            &layout.pack_values(&c.stored()),
        )
    }

    /// An array of `layers` layers of `layout`'s size and format holding `bytes`.
    fn from_bytes(
        ctx: &Context,
        (layout, layers): (&TransferLayout, u32),
        field: &'static str,
        bytes: &[u8],
    ) -> Result<TransferArray> {
        super::resources::check_array_layers(ctx, field, "texture-array layers", layers)?;
        let size = [layout.width as u32, layout.height as u32, layers];
        let name = "furprt transfer array";
        let (staging, image) =
            super::resources::staged_array(ctx, name, (size, 1), layout.format(), bytes)?;
        Ok(TransferArray {
            image: Some(image),
            staging: Some(staging),
        })
    }

    /// The array's format (`R16G16B16A16_SFLOAT` or `R32G32B32A32_SFLOAT`; undefined after
    /// [`TransferArray::destroy`]).
    pub fn format(&self) -> vk::Format {
        self.image
            .as_ref()
            .map_or(vk::Format::UNDEFINED, |i| i.format)
    }

    /// The view over all layers (null after [`TransferArray::destroy`]).
    pub fn view(&self) -> vk::ImageView {
        self.image
            .as_ref()
            .map_or(vk::ImageView::null(), |i| i.view)
    }

    /// Records the copy from staging and the barrier to fragment and compute sampling.
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering, on `ctx`'s queue family; the array and its
    ///   staging buffer stay alive until the command buffer completes.
    pub unsafe fn record_upload(&self, ctx: &Context, cmd: vk::CommandBuffer) -> Result<()> {
        let (Some(image), Some(staging)) = (&self.image, &self.staging) else {
            return Err(super::resources::destroyed("TransferArray"));
        };
        let d = &ctx.device;
        // SAFETY: the caller's contract.
        unsafe {
            crate::gpu::memory::record_buffer_to_image(d, cmd, staging, image);
            barrier::record(
                d,
                cmd,
                &[],
                &[barrier::image(
                    image.raw,
                    Access::TransferWrite,
                    Access::ShaderSampled,
                )],
            );
        }
        Ok(())
    }

    /// Frees the array and its staging buffer.
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut result = Ok(());
        if let Some(i) = self.image.take() {
            result = result.and(ctx.destroy_image(i));
        }
        if let Some(b) = self.staging.take() {
            result = result.and(ctx.destroy_buffer(b));
        }
        result
    }
}
