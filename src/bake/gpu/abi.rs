//! The host side of the bake shaders' ABI: push constants and packed inputs, each mirrored
//! from its GLSL declaration with compile-time size and offset asserts.

use bytemuck::{Pod, Zeroable};

/// Invocations per workgroup (`local_size_x` in the shaders).
pub(super) const WORKGROUP: u32 = 64;

/// `bake.comp`'s push constants (std430 offsets match `#[repr(C)]` here: 68 bytes, no padding).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct BakePush {
    pub(super) dims: [u32; 3],
    pub(super) num_dirs: u32,
    pub(super) size: [f32; 3],
    pub(super) absorption: f32,
    pub(super) max_len: f32,
    pub(super) skin: u32,
    pub(super) first_voxel: u32,
    pub(super) voxel_count: u32,
    pub(super) num_coeffs: i32,
    pub(super) layers_per_shell: u32,
    pub(super) first_dir: u32,
    pub(super) dir_count: u32,
    pub(super) flags: u32,
}

pub(super) const FLAG_FIRST_BATCH: u32 = 1;
pub(super) const FLAG_LAST_BATCH: u32 = 2;

/// `bake_sweep.comp`'s push constants (40 bytes, no padding).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct SweepPush {
    pub(super) dims: [u32; 3],
    pub(super) shell: u32,
    pub(super) up: u32,
    pub(super) row_base: u32,
    pub(super) dir_count: u32,
    pub(super) pad_shells: u32,
    pub(super) absorption: f32,
    pub(super) flags: u32,
}

/// Bytes of one packed direction header in `bake_sweep.comp` (two `uvec4`s).
pub(super) const META_BYTES: u64 = 32;
/// Bytes of one pattern piece (`uvec2`: offset into the tiled shell, length bits).
pub(super) const PIECE_BYTES: u64 = 8;
/// Texels one sweep invocation owns (`TEXELS` in `bake_sweep.comp`): a quad adjacent in x.
pub(super) const SWEEP_TEXELS: u64 = 4;

/// `sh_table.comp`'s push constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct ShPush {
    pub(super) num_dirs: u32,
    pub(super) bands: i32,
}

/// Directions and weights as the shaders read them: `vec4(x, y, z, w)`, little-endian f32.
pub(super) fn pack_directions(dirs: impl Iterator<Item = (glam::DVec3, f64)>) -> Vec<u8> {
    dirs.flat_map(|(d, w)| [d.x as f32, d.y as f32, d.z as f32, w as f32])
        .flat_map(f32::to_le_bytes)
        .collect()
}

// The GLSL push-constant blocks (`shaders/bake.comp`, `bake_sweep.comp`, `sh_table.comp`) are
// std430 with 4-byte members and no padding: every offset below is the GLSL one.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<BakePush>() == 68);
    assert!(offset_of!(BakePush, num_dirs) == 12);
    assert!(offset_of!(BakePush, size) == 16);
    assert!(offset_of!(BakePush, absorption) == 28);
    assert!(offset_of!(BakePush, first_voxel) == 40);
    assert!(offset_of!(BakePush, flags) == 64);
    assert!(size_of::<SweepPush>() == 40);
    assert!(offset_of!(SweepPush, shell) == 12);
    assert!(offset_of!(SweepPush, absorption) == 32);
    assert!(offset_of!(SweepPush, flags) == 36);
    assert!(size_of::<ShPush>() == 8);
    // The sweep's direction header is two uvec4s.
    assert!(META_BYTES == 2 * 16);
};
