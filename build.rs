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
    ("shell_vert", "shell.vert", &[]),
    ("shell_fragment", "shell.frag", &[("MODE", "MODE_FRAGMENT")]),
    ("shell_texture", "shell.frag", &[("MODE", "MODE_TEXTURE")]),
    ("shell_floor", "shell.frag", &[("MODE", "MODE_FLOOR")]),
    ("mesh_rotate", "mesh_rotate.comp", &[]),
    // Mesh shells: the floor (and skin) without rotated light, and per-fragment
    // reconstruction for each ceil(bands² / 4) of bands 1..=8 (interpolated arrays need a
    // size known when compiling).
    ("mesh_vert_l0", "mesh_shell.vert", &[("LAYERS", "0")]),
    (
        "mesh_floor",
        "mesh_shell.frag",
        &[("LAYERS", "0"), ("MODE", "MODE_FLOOR")],
    ),
    (
        "mesh_texture",
        "mesh_shell.frag",
        &[("LAYERS", "0"), ("MODE", "MODE_TEXTURE")],
    ),
    ("mesh_lit", "mesh_lit.comp", &[]),
    ("mesh_vert_l1", "mesh_shell.vert", &[("LAYERS", "1")]),
    ("mesh_vert_l3", "mesh_shell.vert", &[("LAYERS", "3")]),
    ("mesh_vert_l4", "mesh_shell.vert", &[("LAYERS", "4")]),
    ("mesh_vert_l7", "mesh_shell.vert", &[("LAYERS", "7")]),
    ("mesh_vert_l9", "mesh_shell.vert", &[("LAYERS", "9")]),
    ("mesh_vert_l13", "mesh_shell.vert", &[("LAYERS", "13")]),
    ("mesh_vert_l16", "mesh_shell.vert", &[("LAYERS", "16")]),
    (
        "mesh_fragment_l1",
        "mesh_shell.frag",
        &[("LAYERS", "1"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l3",
        "mesh_shell.frag",
        &[("LAYERS", "3"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l4",
        "mesh_shell.frag",
        &[("LAYERS", "4"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l7",
        "mesh_shell.frag",
        &[("LAYERS", "7"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l9",
        "mesh_shell.frag",
        &[("LAYERS", "9"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l13",
        "mesh_shell.frag",
        &[("LAYERS", "13"), ("MODE", "MODE_FRAGMENT")],
    ),
    (
        "mesh_fragment_l16",
        "mesh_shell.frag",
        &[("LAYERS", "16"), ("MODE", "MODE_FRAGMENT")],
    ),
    // The example host engine's own geometry (examples/embed.rs; not used by the library).
    ("host_plane_vert", "host/plane.vert", &[]),
    ("host_plane_frag", "host/plane.frag", &[]),
    // `furprt view`'s tone map onto the window (the binary's, not the library's).
    ("host_tonemap_vert", "host/tonemap.vert", &[]),
    ("host_tonemap_frag", "host/tonemap.frag", &[]),
];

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
    for (name, file, defines) in SHADERS {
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
        for (k, v) in *defines {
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
