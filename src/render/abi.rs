//! The shell pipelines' ABI: the push constants and the per-frame uniform block of
//! `shaders/include/shell_io.glsl`, mirrored with compile-time size and offset asserts.

use bytemuck::{Pod, Zeroable};

/// `shell_io.glsl`'s push-constant block `Push` (std430, no padding).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct ShellPush {
    pub(super) mvp: [f32; 16],
    pub(super) tile_size: [f32; 2],
    pub(super) half_extent: f32,
    pub(super) shell_spacing: f32,
    pub(super) is_skin: u32,
    /// Shells per drawn shell, the level's first density layer, the volume's shells
    /// (`lod.glsl`).
    pub(super) lod_group: u32,
    pub(super) lod_offset: u32,
    pub(super) shells: u32,
    /// The fins' fade, slices per tile and segments along x and y (`super::fins`).
    pub(super) fin_fade: f32,
    pub(super) fin_slices: u32,
    pub(super) fin_segments: [u32; 2],
    /// Per-shell bands in fragment mode: the draw's run of equal layer counts, its first
    /// shell and first transfer layer.
    pub(super) run_shell: u32,
    pub(super) run_layer: u32,
}

/// `shell_io.glsl`'s uniform block `Frame` (std140): `vec4 e[16]` (the SH coefficients, packed
/// by 4), `vec4 fur_colour`, `vec4 skin_colour`, then the strand highlight's terms
/// (`super::specular`).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct FrameUniform {
    pub(super) e: [f32; 64],
    pub(super) fur_colour: [f32; 4],
    pub(super) skin_colour: [f32; 4],
    /// `E Y_i(d)`, the dominant light's coefficients.
    pub(super) ye: [f32; 64],
    /// Its direction (patch space) and `E / 4π`.
    pub(super) light: [f32; 4],
    /// The eye in patch space (the fins' view angle, the highlight's view vector).
    pub(super) eye: [f32; 4],
    /// The highlight's colour (0: none) and exponent.
    pub(super) specular: [f32; 4],
    /// The tangent's shift, then 0.
    pub(super) strand: [f32; 4],
}

/// Bytes of the `Frame` uniform block.
pub(super) const FRAME_BYTES: u64 = std::mem::size_of::<FrameUniform>() as u64;

// The GLSL blocks' sizes and offsets (`shaders/include/shell_io.glsl`).
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<ShellPush>() == 120);
    assert!(offset_of!(ShellPush, tile_size) == 64);
    assert!(offset_of!(ShellPush, half_extent) == 72);
    assert!(offset_of!(ShellPush, shell_spacing) == 76);
    assert!(offset_of!(ShellPush, is_skin) == 80);
    assert!(offset_of!(ShellPush, lod_group) == 84);
    assert!(offset_of!(ShellPush, shells) == 92);
    assert!(offset_of!(ShellPush, fin_fade) == 96);
    assert!(offset_of!(ShellPush, fin_slices) == 100);
    assert!(offset_of!(ShellPush, fin_segments) == 104);
    assert!(offset_of!(ShellPush, run_shell) == 112);
    assert!(offset_of!(ShellPush, run_layer) == 116);
    assert!(size_of::<FrameUniform>() == 2 * 16 * 16 + 6 * 16);
    assert!(offset_of!(FrameUniform, fur_colour) == 256);
    assert!(offset_of!(FrameUniform, skin_colour) == 272);
    assert!(offset_of!(FrameUniform, ye) == 288);
    assert!(offset_of!(FrameUniform, light) == 544);
    assert!(offset_of!(FrameUniform, eye) == 560);
    assert!(offset_of!(FrameUniform, specular) == 576);
    assert!(offset_of!(FrameUniform, strand) == 592);
};

impl FrameUniform {
    /// The block for SH coefficients `env` (at most 64, packed by 4; the rest 0) and the two
    /// linear colours.
    pub(super) fn new(env: &[f64], fur: [f32; 3], skin: [f32; 3]) -> FrameUniform {
        let mut u = FrameUniform::zeroed();
        for (u, e) in u.e.iter_mut().zip(env) {
            *u = *e as f32;
        }
        u.fur_colour[..3].copy_from_slice(&fur);
        u.skin_colour[..3].copy_from_slice(&skin);
        u
    }

    /// With the strand highlight `spec` (`None`: the colour stays 0).
    pub(super) fn with_specular(
        mut self,
        env: &[f64],
        spec: Option<&super::Specular>,
    ) -> FrameUniform {
        let Some(s) = spec else {
            return self;
        };
        (self.ye, self.light) = super::specular::light_terms(env);
        self.specular = [s.colour[0], s.colour[1], s.colour[2], s.exponent];
        self.strand = [s.shift, 0.0, 0.0, 0.0];
        self
    }
}
