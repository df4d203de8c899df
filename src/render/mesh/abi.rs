//! The mesh pipelines' ABI: `shaders/include/mesh_io.glsl`'s uniform block and push constants,
//! mirrored with compile-time size and offset asserts.

use bytemuck::{Pod, Zeroable};

/// `mesh_io.glsl`'s uniform block `MeshFrame` (std140).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct MeshUniform {
    pub(super) model: [f32; 16],
    pub(super) view_proj: [f32; 16],
    /// Columns of the inverse transpose of the model's linear part (w unused).
    pub(super) normal_cols: [[f32; 4]; 3],
    pub(super) e: [f32; 64],
    pub(super) fur_colour: [f32; 4],
    pub(super) skin_colour: [f32; 4],
    /// Fur height, uv repeat (2), 1 / shells.
    pub(super) fur: [f32; 4],
    /// Normal offset and stride, tangent offset and stride, in floats.
    pub(super) frames: [u32; 4],
    /// Vertices, shells, the model's handedness (±1 as i32), bands.
    pub(super) counts: [u32; 4],
    /// The eye in world space (w unused): the fins' view angle.
    pub(super) eye: [f32; 4],
    /// Position offset and stride, UV offset and stride, in floats (the fins read them).
    pub(super) streams: [u32; 4],
    /// The strand highlight (`super::super::specular`): the dominant light's world direction
    /// and `E / 4π`, the colour (0: none) and exponent, the tangent's shift.
    pub(super) light: [f32; 4],
    pub(super) specular: [f32; 4],
    pub(super) strand: [f32; 4],
    /// The atlas UV stream's offset and stride in floats (the fins read it); 1 with a
    /// smoothed extrusion (`extrude.glsl`); unused (0: an atlas apart from UV0 is the
    /// ATLAS_APART specialization constant).
    pub(super) atlas_stream: [u32; 4],
    /// Fur that moves (`bend.glsl`): 1 where the shells bend by the tips' state (else 0),
    /// the bend law's exponent `p`, the tangential offset's bound (world units), unused.
    pub(super) bend: [f32; 4],
}

/// `mesh_io.glsl`'s push-constant block `MeshPush`.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct MeshPush {
    pub(super) is_skin: u32,
    /// Shells per drawn shell and the level's first density layer (`lod.glsl`).
    pub(super) lod_group: u32,
    pub(super) lod_offset: u32,
    /// The fins' fade (`fins::fin_opacity`).
    pub(super) fin_fade: f32,
    /// The pixel's width across the ray per unit of clip `w` (`mesh_shade.glsl`'s lean).
    pub(super) pixel: f32,
    /// The sorted order's depth slab of this draw (`cluster_slice.comp`; 0 otherwise).
    pub(super) slice: u32,
}

pub(super) const MESH_UNIFORM_BYTES: u64 = std::mem::size_of::<MeshUniform>() as u64;

const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<MeshUniform>() == 624);
    assert!(offset_of!(MeshUniform, view_proj) == 64);
    assert!(offset_of!(MeshUniform, normal_cols) == 128);
    assert!(offset_of!(MeshUniform, e) == 176);
    assert!(offset_of!(MeshUniform, fur_colour) == 432);
    assert!(offset_of!(MeshUniform, skin_colour) == 448);
    assert!(offset_of!(MeshUniform, fur) == 464);
    assert!(offset_of!(MeshUniform, frames) == 480);
    assert!(offset_of!(MeshUniform, counts) == 496);
    assert!(offset_of!(MeshUniform, eye) == 512);
    assert!(offset_of!(MeshUniform, streams) == 528);
    assert!(offset_of!(MeshUniform, light) == 544);
    assert!(offset_of!(MeshUniform, specular) == 560);
    assert!(offset_of!(MeshUniform, strand) == 576);
    assert!(offset_of!(MeshUniform, atlas_stream) == 592);
    assert!(offset_of!(MeshUniform, bend) == 608);
    assert!(size_of::<MeshPush>() == 24);
    assert!(offset_of!(MeshPush, slice) == 20);
    assert!(offset_of!(MeshPush, lod_group) == 4);
    assert!(offset_of!(MeshPush, lod_offset) == 8);
    assert!(offset_of!(MeshPush, fin_fade) == 12);
    assert!(offset_of!(MeshPush, pixel) == 16);
};
