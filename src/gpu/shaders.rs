//! The SPIR-V that build.rs compiles from `shaders/` (never committed: it is rebuilt from its
//! source on every change, so it cannot drift). Load with `ash::util::read_spv`, since
//! `include_bytes!` data is not 4-byte aligned.

/// `shaders/sh_table.comp`: the weighted SH table, one row per direction.
pub const SH_TABLE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/sh_table.spv"));
/// `shaders/bake.comp` writing an `rgba32f` texture array.
pub const BAKE_RGBA32F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/bake_rgba32f.spv"));
/// `shaders/bake.comp` writing an `rgba16f` texture array.
pub const BAKE_RGBA16F: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/bake_rgba16f.spv"));

/// The most SH bands the shaders support (`SH_MAX_BANDS` in `shaders/include/sh.glsl`).
pub const MAX_BANDS: usize = 8;
