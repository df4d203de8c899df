//! How a mesh's blended shells and fins are ordered ([`MeshOrder`]; docs/meshes.md, "Three
//! orders"). The choice is made at creation: each order builds its own resources and pipelines.

use super::desc::MeshGeometry;

/// The order a [`super::MeshRenderer`] draws its shells and fins in.
#[derive(Clone, Copy, Debug)]
pub enum MeshOrder<'a> {
    /// The whole mesh's shells in one instanced draw, innermost first (fins before them).
    /// Exact wherever no two front-facing surface points cover the same pixel.
    Shell,
    /// The mesh split into clusters at creation ([`crate::mesh::clusters`]); each frame a
    /// compute pass cuts the view depth of their posed bounds into slabs and writes one
    /// indirect draw per slab of the clusters that reach it. The slabs are drawn farthest
    /// first, each one's fins and then its shells innermost first, clipped to the slab. Exact
    /// wherever no two front-facing sheets of fur overlap on screen within one slab.
    Sorted(SortedDesc<'a>),
    /// Every shell and fin fragment appended to a per-pixel list, sorted by depth and
    /// composited by a resolve pass ([`super::MeshRenderer::record_resolve`]): the yardstick.
    Exact(ExactDesc),
}

/// What the sorted order's clusters are built from.
#[derive(Clone, Copy, Debug)]
pub struct SortedDesc<'a> {
    /// The mesh as every frame passes it (its triangles; the positions only shape the
    /// clusters, each frame's bounds come from the posed stream).
    pub geometry: MeshGeometry<'a>,
    /// The most triangles a cluster holds ([`crate::mesh::clusters::MAX_TRIANGLES_RANGE`]).
    pub max_triangles: usize,
    /// The depth slabs each frame is cut into (`1..=32`, [`DEFAULT_SLICES`]).
    pub slices: u32,
}

/// The depth slabs a sorted frame is cut into by default (the scene's default).
pub const DEFAULT_SLICES: u32 = crate::scene::DEFAULT_ORDER_SLICES;

/// The exact order's per-pixel lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExactDesc {
    /// The most pixels a frame's extent may have (`width × height`).
    pub max_pixels: u32,
    /// List nodes per pixel on average: the lists hold `max_pixels ×` this many fragments.
    /// A frame with more is refused ([`super::MeshRenderer::exact_counts`]), never clipped.
    pub fragments_per_pixel: u32,
}

/// The average fragments per pixel the exact lists hold by default (the scene's default).
pub const DEFAULT_EXACT_FRAGMENTS: u32 = crate::scene::DEFAULT_EXACT_FRAGMENTS;

/// Bytes of one list node (`uvec4`: depth, colour as four halves, next).
pub const EXACT_NODE_BYTES: u64 = 16;
