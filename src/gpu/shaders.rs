//! The SPIR-V compiled from `shaders/`, committed in `shaders/spv/` and checked against its
//! source by build.rs on every build (docs/shaders.md). Load with `ash::util::read_spv`, since
//! `include_bytes!` data is not 4-byte aligned.

/// The hash of `shaders/spv/manifest.tsv`, which names every variant's source hash and
/// compiler: which SPIR-V this build embeds.
pub const MANIFEST_HASH: &str = env!("FURPRT_SHADER_MANIFEST");

/// The committed SPIR-V of variant `$name` (`shaders/spv/$name.spv`).
macro_rules! spirv {
    ($name:literal) => {
        include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/shaders/spv/",
            $name,
            ".spv"
        ))
    };
}

/// `shaders/sh_table.comp`: the weighted SH table, one row per direction.
pub const SH_TABLE: &[u8] = spirv!("sh_table");
/// `shaders/bake.comp` writing an `rgba32f` texture array.
pub const BAKE_RGBA32F: &[u8] = spirv!("bake_rgba32f");
/// `shaders/bake.comp` writing an `rgba16f` texture array.
pub const BAKE_RGBA16F: &[u8] = spirv!("bake_rgba16f");
/// `shaders/bake_sweep.comp` (the shell sweep) writing an `rgba32f` texture array.
pub const SWEEP_RGBA32F: &[u8] = spirv!("sweep_rgba32f");
/// `shaders/bake_sweep.comp` writing an `rgba16f` texture array.
pub const SWEEP_RGBA16F: &[u8] = spirv!("sweep_rgba16f");

/// `shaders/lit.comp`: texture-space relighting, one voxel per invocation.
pub const LIT: &[u8] = spirv!("lit");
/// `shaders/lit.comp` for the prefiltered shells (`PREFILTER`): an `rgba16f` lit array (with
/// the highlight's light) and an `rg16f` one.
pub const LIT_PREFILTERED_RGBA16F: &[u8] = spirv!("lit_prefiltered_rgba16f");
pub const LIT_PREFILTERED_RG16F: &[u8] = spirv!("lit_prefiltered_rg16f");
/// `shaders/transfer_filter.comp` writing an `rgba32f` filtered transfer (fragment mode's mip
/// chain).
pub const TRANSFER_FILTER_RGBA32F: &[u8] = spirv!("transfer_filter_rgba32f");
/// `shaders/transfer_filter.comp` writing an `rgba16f` filtered transfer.
pub const TRANSFER_FILTER_RGBA16F: &[u8] = spirv!("transfer_filter_rgba16f");
/// `shaders/downsample.comp` on `rgba16f` images: one mip level from the level below.
pub const DOWNSAMPLE_RGBA16F: &[u8] = spirv!("downsample_rgba16f");
/// `shaders/downsample.comp` on `rg16f` images.
pub const DOWNSAMPLE_RG16F: &[u8] = spirv!("downsample_rg16f");
/// `shaders/shell.vert`: the instanced shell (and skin) quads.
pub const SHELL_VERT: &[u8] = spirv!("shell_vert");
/// `shaders/shell.frag` in the paper's per-fragment mode.
pub const SHELL_FRAGMENT: &[u8] = spirv!("shell_fragment");
/// `shaders/shell.frag` reading the lit texture (texture mode).
pub const SHELL_TEXTURE: &[u8] = spirv!("shell_texture");
/// `shaders/shell.frag` with one density fetch and a constant colour (the raster floor).
pub const SHELL_FLOOR: &[u8] = spirv!("shell_floor");
/// `shaders/shell_fin.vert`: the patch's fins (`render::fins`).
pub const SHELL_FIN_VERT: &[u8] = spirv!("shell_fin_vert");
/// `shaders/shell.frag` on a fin (`FIN`), per mode.
pub const SHELL_FIN_FRAGMENT: &[u8] = spirv!("shell_fin_fragment");
pub const SHELL_FIN_TEXTURE: &[u8] = spirv!("shell_fin_texture");
pub const SHELL_FIN_FLOOR: &[u8] = spirv!("shell_fin_floor");

/// `shaders/mesh_rotate.comp`: the environment rotated into each mesh vertex's frame.
pub const MESH_ROTATE: &[u8] = spirv!("mesh_rotate");
/// `shaders/mesh_skin.comp`: linear blend skinning into the vertex streams.
pub const MESH_SKIN: &[u8] = spirv!("mesh_skin");
/// `shaders/mesh_lit.comp`: the lit atlas, relit once per frame.
pub const MESH_LIT: &[u8] = spirv!("mesh_lit");
/// `shaders/mesh_lit.comp` with PREFILTER: the prefiltered atlas and its column, `rgba16f`
/// (with the highlight's light) and `rg16f`.
pub const MESH_LIT_PREFILTERED_RGBA16F: &[u8] = spirv!("mesh_lit_prefiltered_rgba16f");
pub const MESH_LIT_PREFILTERED_RG16F: &[u8] = spirv!("mesh_lit_prefiltered_rg16f");
/// `shaders/mesh_shell.frag` reading the lit atlas (one fetch per fragment).
pub const MESH_TEXTURE: &[u8] = spirv!("mesh_texture");

/// One stage of a mesh pipeline family (`stem`: `mesh` for the shells, `mesh_fin` for the fins,
/// `mesh_exact`, `mesh_fin_exact` and `mesh_sliced`, `mesh_fin_sliced` for the orders;
/// tools/furprt-shaders names them) for `layers` vec4 of rotated light: `$zero` for 0 (the
/// vertex shader without light, or the floor and skin), else `$kind` and the count; `None` for
/// a count no band count 1..=8 gives (`ceil(bands² / 4)`).
macro_rules! by_layers {
    ($layers:expr, $stem:literal, $kind:literal, $zero:literal) => {{
        macro_rules! spv {
            ($name:expr) => {
                include_bytes!(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/shaders/spv/",
                    $stem,
                    $name,
                    ".spv"
                )) as &[u8]
            };
        }
        match $layers {
            0 => Some(spv!($zero)),
            1 => Some(spv!(concat!($kind, "1"))),
            3 => Some(spv!(concat!($kind, "3"))),
            4 => Some(spv!(concat!($kind, "4"))),
            7 => Some(spv!(concat!($kind, "7"))),
            9 => Some(spv!(concat!($kind, "9"))),
            13 => Some(spv!(concat!($kind, "13"))),
            16 => Some(spv!(concat!($kind, "16"))),
            _ => None,
        }
    }};
}

/// A family's vertex and fragment shader for `layers` ([`by_layers`]).
macro_rules! mesh_family {
    ($layers:expr, $stem:literal) => {
        match (
            by_layers!($layers, $stem, "_vert_l", "_vert_l0"),
            by_layers!($layers, $stem, "_fragment_l", "_floor"),
        ) {
            (Some(v), Some(f)) => Some((v, f)),
            _ => None,
        }
    };
}

/// `shaders/mesh_shell.vert` passing on `layers` vec4 of rotated light (0: none), and
/// `mesh_shell.frag` dotting them with the transfer (0: the floor); `None` for a count no band
/// count 1..=8 gives (`ceil(bands² / 4)`).
pub fn mesh_shaders(layers: usize) -> Option<(&'static [u8], &'static [u8])> {
    mesh_family!(layers, "mesh")
}

/// `shaders/mesh_fin.frag` reading the lit atlas.
pub const MESH_FIN_TEXTURE: &[u8] = spirv!("mesh_fin_texture");

/// `shaders/mesh_fin.vert` and `.frag` as [`mesh_shaders`] pairs the shells' (0: the floor).
pub fn mesh_fin_shaders(layers: usize) -> Option<(&'static [u8], &'static [u8])> {
    mesh_family!(layers, "mesh_fin")
}

/// `shaders/mesh_shell.frag` with EXACT: the shells' fragments appended to the pixel's list
/// (`include/oit.glsl`) for `layers` vec4 of rotated light (0: the floor).
pub fn mesh_exact_fragment(layers: usize) -> Option<&'static [u8]> {
    by_layers!(layers, "mesh_exact", "_fragment_l", "_floor")
}

/// `shaders/mesh_fin.frag` with EXACT, as [`mesh_exact_fragment`].
pub fn mesh_fin_exact_fragment(layers: usize) -> Option<&'static [u8]> {
    by_layers!(layers, "mesh_fin_exact", "_fragment_l", "_floor")
}

/// The lit atlas's exact fragment shaders: the shells', the fins'.
pub const MESH_EXACT_TEXTURE: &[u8] = spirv!("mesh_exact_texture");
pub const MESH_FIN_EXACT_TEXTURE: &[u8] = spirv!("mesh_fin_exact_texture");

/// `shaders/dynamics.comp`: the fur tips' springs.
pub const DYNAMICS: &[u8] = spirv!("dynamics");

/// `shaders/cluster_slice.comp`: the sorted order's per-frame depth slabs.
pub const CLUSTER_SLICE: &[u8] = spirv!("cluster_slice");

/// `shaders/mesh_shell.vert` with SLICED: each draw clipped to its depth slab.
pub fn mesh_sliced_vertex(layers: usize) -> Option<&'static [u8]> {
    by_layers!(layers, "mesh_sliced", "_vert_l", "_vert_l0")
}

/// `shaders/mesh_fin.vert` with SLICED.
pub fn mesh_fin_sliced_vertex(layers: usize) -> Option<&'static [u8]> {
    by_layers!(layers, "mesh_fin_sliced", "_vert_l", "_vert_l0")
}
/// `shaders/fullscreen.vert` and `oit_resolve.frag`: the exact order's resolve.
pub const FULLSCREEN_VERT: &[u8] = spirv!("fullscreen_vert");
pub const OIT_RESOLVE: &[u8] = spirv!("oit_resolve");

/// The most SH bands the shaders support (`SH_MAX_BANDS` in `shaders/include/sh.glsl`).
pub const MAX_BANDS: usize = 8;
