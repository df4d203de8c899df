//! The SPIR-V that build.rs compiles from `shaders/` (never committed: it is rebuilt from its
//! source on every change, so it cannot drift). Load with `ash::util::read_spv`, since
//! `include_bytes!` data is not 4-byte aligned.

/// `shaders/sh_table.comp`: the weighted SH table, one row per direction.
pub const SH_TABLE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/sh_table.spv"));
/// `shaders/bake.comp` writing an `rgba32f` texture array.
pub const BAKE_RGBA32F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/bake_rgba32f.spv"));
/// `shaders/bake.comp` writing an `rgba16f` texture array.
pub const BAKE_RGBA16F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/bake_rgba16f.spv"));
/// `shaders/bake_sweep.comp` (the shell sweep) writing an `rgba32f` texture array.
pub const SWEEP_RGBA32F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/sweep_rgba32f.spv"));
/// `shaders/bake_sweep.comp` writing an `rgba16f` texture array.
pub const SWEEP_RGBA16F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/sweep_rgba16f.spv"));

/// `shaders/lit.comp`: texture-space relighting, one voxel per invocation.
pub const LIT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lit.spv"));
/// `shaders/shell.vert`: the instanced shell (and skin) quads.
pub const SHELL_VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shell_vert.spv"));
/// `shaders/shell.frag` in the paper's per-fragment mode.
pub const SHELL_FRAGMENT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shell_fragment.spv"));
/// `shaders/shell.frag` reading the lit texture (texture mode).
pub const SHELL_TEXTURE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shell_texture.spv"));
/// `shaders/shell.frag` with one density fetch and a constant colour (the raster floor).
pub const SHELL_FLOOR: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shell_floor.spv"));

/// The most SH bands the shaders support (`SH_MAX_BANDS` in `shaders/include/sh.glsl`).
pub const MAX_BANDS: usize = 8;
