//! Compiles the GLSL in `shaders/` to SPIR-V with shaderc (built from source: Debian 12's
//! libshaderc cannot be linked). Warnings are errors. The SPIR-V goes to `OUT_DIR` and is
//! embedded by `src/gpu/shaders.rs`; nothing compiled is committed, so it cannot drift.

use std::path::{Path, PathBuf};

/// A compiled variant: (output name, source file, macro definitions).
type Variant = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

const SHADERS: &[Variant] = &[
    ("sh_table", "sh_table.comp", &[]),
    ("bake_rgba32f", "bake.comp", &[("OUT_FORMAT", "rgba32f")]),
    ("bake_rgba16f", "bake.comp", &[("OUT_FORMAT", "rgba16f")]),
    (
        "sweep_rgba32f",
        "bake_sweep.comp",
        &[("OUT_FORMAT", "rgba32f")],
    ),
    (
        "sweep_rgba16f",
        "bake_sweep.comp",
        &[("OUT_FORMAT", "rgba16f")],
    ),
    ("lit", "lit.comp", &[]),
    // The prefiltered shells' relighting: (W, weight, W_spec, 0) into an rgba16f lit array
    // with the highlight, (W, weight) into an rg16f one without.
    (
        "lit_prefiltered_rgba16f",
        "lit.comp",
        &[("PREFILTER", "1"), ("FORMAT", "rgba16f")],
    ),
    (
        "lit_prefiltered_rg16f",
        "lit.comp",
        &[("PREFILTER", "1"), ("FORMAT", "rg16f")],
    ),
    (
        "transfer_filter_rgba32f",
        "transfer_filter.comp",
        &[("OUT_FORMAT", "rgba32f")],
    ),
    (
        "transfer_filter_rgba16f",
        "transfer_filter.comp",
        &[("OUT_FORMAT", "rgba16f")],
    ),
    // The lit array's mip chain, per frame (src/gpu/downsample.rs).
    (
        "downsample_rgba16f",
        "downsample.comp",
        &[("FORMAT", "rgba16f")],
    ),
    (
        "downsample_rg16f",
        "downsample.comp",
        &[("FORMAT", "rg16f")],
    ),
    ("shell_vert", "shell.vert", &[]),
    ("shell_fragment", "shell.frag", &[("MODE", "MODE_FRAGMENT")]),
    ("shell_texture", "shell.frag", &[("MODE", "MODE_TEXTURE")]),
    ("shell_floor", "shell.frag", &[("MODE", "MODE_FLOOR")]),
    // The patch's fins: their own vertex shader, the shell fragments on a fin (FIN).
    ("shell_fin_vert", "shell_fin.vert", &[]),
    (
        "shell_fin_fragment",
        "shell.frag",
        &[("MODE", "MODE_FRAGMENT"), ("FIN", "1")],
    ),
    (
        "shell_fin_texture",
        "shell.frag",
        &[("MODE", "MODE_TEXTURE"), ("FIN", "1")],
    ),
    (
        "shell_fin_floor",
        "shell.frag",
        &[("MODE", "MODE_FLOOR"), ("FIN", "1")],
    ),
    ("mesh_rotate", "mesh_rotate.comp", &[]),
    ("mesh_lit", "mesh_lit.comp", &[]),
    // The prefiltered lit atlas: (W, weight, W_spec, 0) and its column (rgba16f with the
    // highlight, else rg16f).
    (
        "mesh_lit_prefiltered_rgba16f",
        "mesh_lit.comp",
        &[("PREFILTER", "1"), ("FORMAT", "rgba16f")],
    ),
    (
        "mesh_lit_prefiltered_rg16f",
        "mesh_lit.comp",
        &[("PREFILTER", "1"), ("FORMAT", "rg16f")],
    ),
    ("mesh_skin", "mesh_skin.comp", &[]),
    // The example host engine's own geometry (examples/embed.rs; not used by the library).
    ("host_plane_vert", "host/plane.vert", &[]),
    ("host_plane_frag", "host/plane.frag", &[]),
    // `furprt view`'s tone map onto the window (the binary's, not the library's).
    ("host_tonemap_vert", "host/tonemap.vert", &[]),
    ("host_tonemap_frag", "host/tonemap.frag", &[]),
];

/// A variant as [`variants`] makes them: (output name, source file, macro definitions).
type Owned = (String, &'static str, Vec<(&'static str, String)>);

/// `ceil(bands² / 4)` for bands 1..=8: the mesh shaders that pass rotated light on are compiled
/// once per count (interpolated arrays need a size known when compiling).
const MESH_LAYERS: [u32; 7] = [1, 3, 4, 7, 9, 13, 16];

/// Every variant: [`SHADERS`], then the mesh shells' and the fins' (`stem` `mesh` and
/// `mesh_fin`): the vertex shader without rotated light (`_vert_l0`), the floor and skin
/// (`_floor`), the lit atlas (`_texture`), and per layer count the vertex shader passing it on
/// (`_vert_lN`) and the per-fragment reconstruction (`_fragment_lN`).
fn variants() -> Vec<Owned> {
    let mut v: Vec<_> = SHADERS
        .iter()
        .map(|(n, f, d)| {
            let d = d.iter().map(|(k, v)| (*k, v.to_string())).collect();
            (n.to_string(), *f, d)
        })
        .collect();
    for (stem, vert, frag) in [
        ("mesh", "mesh_shell.vert", "mesh_shell.frag"),
        ("mesh_fin", "mesh_fin.vert", "mesh_fin.frag"),
    ] {
        let with = |layers: u32, mode: Option<&str>| {
            let mut d = vec![("LAYERS", layers.to_string())];
            d.extend(mode.map(|m| ("MODE", m.to_string())));
            d
        };
        v.push((format!("{stem}_vert_l0"), vert, with(0, None)));
        v.push((format!("{stem}_floor"), frag, with(0, Some("MODE_FLOOR"))));
        v.push((
            format!("{stem}_texture"),
            frag,
            with(0, Some("MODE_TEXTURE")),
        ));
        for l in MESH_LAYERS {
            v.push((format!("{stem}_vert_l{l}"), vert, with(l, None)));
            let mode = Some("MODE_FRAGMENT");
            v.push((format!("{stem}_fragment_l{l}"), frag, with(l, mode)));
        }
    }
    v
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let shader_dir = root.join("shaders");
    let include_dir = shader_dir.join("include");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    println!("cargo:rerun-if-changed=build.rs");
    for dir in [&shader_dir, &include_dir, &shader_dir.join("host")] {
        println!("cargo:rerun-if-changed={}", dir.display());
        for entry in std::fs::read_dir(dir)
            .expect("shaders/ is readable")
            .flatten()
        {
            if entry.path().is_file() {
                println!("cargo:rerun-if-changed={}", entry.path().display());
            }
        }
    }

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failures = vec![];
    for (name, file, defines) in variants() {
        let path = shader_dir.join(file);
        let source = std::fs::read_to_string(&path).expect("shader source is readable");
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        options.set_target_env(
            shaderc::TargetEnv::Vulkan,
            shaderc::EnvVersion::Vulkan1_2 as u32,
        );
        options.set_optimization_level(shaderc::OptimizationLevel::Performance);
        options.set_warnings_as_errors();
        options.set_generate_debug_info();
        for (k, v) in &defines {
            options.add_macro_definition(k, Some(v));
        }
        let inc = include_dir.clone();
        options.set_include_callback(move |requested, _kind, _from, _depth| {
            let p = inc.join(requested);
            std::fs::read_to_string(&p)
                .map(|content| shaderc::ResolvedInclude {
                    resolved_name: p.display().to_string(),
                    content,
                })
                .map_err(|e| format!("{}: {e}", p.display()))
        });
        let kind = match path.extension().and_then(|e| e.to_str()) {
            Some("vert") => shaderc::ShaderKind::Vertex,
            Some("frag") => shaderc::ShaderKind::Fragment,
            _ => shaderc::ShaderKind::Compute,
        };
        match compiler.compile_into_spirv(
            &source,
            kind,
            &path.display().to_string(),
            "main",
            Some(&options),
        ) {
            Ok(artifact) => write(
                &out_dir.join(format!("{name}.spv")),
                artifact.as_binary_u8(),
            ),
            Err(e) => failures.push(format!("{name} ({file}): {e}")),
        }
    }
    if !failures.is_empty() {
        panic!("shader compilation failed:\n{}", failures.join("\n"));
    }
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).expect("OUT_DIR is writable");
}
