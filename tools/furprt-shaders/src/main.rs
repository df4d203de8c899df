//! Regenerates furprt's committed SPIR-V: compiles every variant of `shaders/` with shaderc
//! into `shaders/spv/{name}.spv` and writes `shaders/spv/manifest.tsv`, which furprt's
//! `build.rs` checks on every build (docs/shaders.md). Warnings are errors.
//!
//!     cargo run --release -p furprt-shaders            # regenerate
//!     cargo run --release -p furprt-shaders -- --check # compile and compare, write nothing
//!
//! `--check` fails, naming each variant, where a fresh compile differs from the committed bytes
//! or the manifest from the one this would write. Needs a C++ toolchain: shaderc builds from
//! source (Debian 12's libshaderc is underlinked and cannot be linked).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

// The manifest's format and hash, shared with furprt's build.rs (`check`, `parse`).
#[allow(dead_code)]
#[path = "../../../shaders/manifest.rs"]
mod manifest;
use manifest::Entry;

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
    // The fur tips' springs (docs/dynamics.md).
    ("dynamics", "dynamics.comp", &[]),
    // The orders (docs/meshes.md, "Three orders"): the sorted order's cluster sort, the exact
    // order's resolve.
    ("cluster_slice", "cluster_slice.comp", &[]),
    ("fullscreen_vert", "fullscreen.vert", &[]),
    ("oit_resolve", "oit_resolve.frag", &[]),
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
/// (`_vert_lN`) and the per-fragment reconstruction (`_fragment_lN`); and the exact order's
/// fragment shaders, which append to the pixel's list instead (`_exact_floor`,
/// `_exact_texture`, `_exact_fragment_lN`), and the sorted order's vertex shaders, which clip
/// each draw to its depth slab (`_sliced_vert_lN`).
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
        for sliced in [false, true] {
            let tag = if sliced { "_sliced" } else { "" };
            let with = |layers: u32| {
                let mut d = with(layers, None);
                if sliced {
                    d.push(("SLICED", "1".to_string()));
                }
                d
            };
            v.push((format!("{stem}{tag}_vert_l0"), vert, with(0)));
            for l in MESH_LAYERS {
                v.push((format!("{stem}{tag}_vert_l{l}"), vert, with(l)));
            }
        }
        for exact in [false, true] {
            let (tag, extra) = if exact {
                ("_exact", vec![("EXACT", "1".to_string())])
            } else {
                ("", vec![])
            };
            let with = |layers: u32, mode: &str| {
                let mut d = with(layers, Some(mode));
                d.extend(extra.iter().cloned());
                d
            };
            v.push((format!("{stem}{tag}_floor"), frag, with(0, "MODE_FLOOR")));
            v.push((
                format!("{stem}{tag}_texture"),
                frag,
                with(0, "MODE_TEXTURE"),
            ));
            for l in MESH_LAYERS {
                let name = format!("{stem}{tag}_fragment_l{l}");
                v.push((name, frag, with(l, "MODE_FRAGMENT")));
            }
        }
    }
    v
}

/// The compiler and version this tool compiles with, as the manifest records it: the shaderc
/// crate's version from the workspace's `Cargo.lock`, the SPIR-V version it targets, and the
/// options.
fn compiler_name(root: &Path) -> Result<String, String> {
    let lock =
        std::fs::read_to_string(root.join("Cargo.lock")).map_err(|e| format!("Cargo.lock: {e}"))?;
    let version = lock
        .split("[[package]]")
        .find(|p| p.contains("\nname = \"shaderc\"\n"))
        .and_then(|p| p.lines().find_map(|l| l.strip_prefix("version = ")))
        .map(|v| v.trim_matches('"').to_string())
        .ok_or("Cargo.lock has no shaderc package")?;
    // The newest SPIR-V the library writes, `0x00MMmm00`; the variants target Vulkan 1.2's.
    let (spirv, rev) = shaderc::get_spirv_version();
    let (major, minor) = (spirv >> 16, (spirv >> 8) & 0xff);
    Ok(format!(
        "shaderc-rs {version} (SPIR-V {major}.{minor} r{rev}; vulkan1.2, -O, -g)"
    ))
}

/// Compiles variant `name` of `file` with `defines`. File names in the debug info are relative to
/// the repository root, so the bytes do not depend on where the checkout is.
fn compile(
    compiler: &shaderc::Compiler,
    shader_dir: &Path,
    name: &str,
    file: &str,
    defines: &[(String, String)],
) -> Result<Vec<u8>, String> {
    let path = shader_dir.join(file);
    let source = manifest::text(&path)?;
    let mut options =
        shaderc::CompileOptions::new().map_err(|e| format!("shaderc options: {e}"))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_2 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_warnings_as_errors();
    options.set_generate_debug_info();
    for (k, v) in defines {
        options.add_macro_definition(k, Some(v));
    }
    let inc = shader_dir.join("include");
    options.set_include_callback(move |requested, _kind, _from, _depth| {
        manifest::text(&inc.join(requested)).map(|content| shaderc::ResolvedInclude {
            resolved_name: format!("shaders/include/{requested}"),
            content,
        })
    });
    let kind = match path.extension().and_then(|e| e.to_str()) {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        _ => shaderc::ShaderKind::Compute,
    };
    compiler
        .compile_into_spirv(
            &source,
            kind,
            &format!("shaders/{file}"),
            "main",
            Some(&options),
        )
        .map(|a| a.as_binary_u8().to_vec())
        .map_err(|e| format!("{name} ({file}): {e}"))
}

fn run(check: bool) -> Result<Vec<String>, String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let root = root
        .canonicalize()
        .map_err(|e| format!("{}: {e}", root.display()))?;
    let shader_dir = root.join("shaders");
    let spv_dir = shader_dir.join("spv");
    let compiler_id = compiler_name(&root)?;
    let compiler = shaderc::Compiler::new().map_err(|e| format!("shaderc: {e}"))?;
    let mut entries = vec![];
    let mut outputs = vec![];
    let mut failures = vec![];
    for (name, file, defines) in variants() {
        let defines: Vec<(String, String)> = defines
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        match compile(&compiler, &shader_dir, &name, file, &defines) {
            Ok(bytes) => {
                entries.push(Entry {
                    source_hash: manifest::source_hash(&shader_dir, file, &defines)?,
                    spv_hash: manifest::fnv1a(manifest::FNV_OFFSET, &bytes),
                    name: name.clone(),
                    source: file.to_string(),
                    defines,
                    compiler: compiler_id.clone(),
                });
                outputs.push((spv_dir.join(format!("{name}.spv")), bytes));
            }
            Err(e) => failures.push(e),
        }
    }
    if !failures.is_empty() {
        return Err(format!(
            "shader compilation failed:\n{}",
            failures.join("\n")
        ));
    }
    let text = manifest::format(&entries);
    let manifest_path = spv_dir.join(manifest::FILE);
    let mut report = vec![];
    if check {
        for (path, bytes) in &outputs {
            if std::fs::read(path).ok().as_deref() != Some(bytes.as_slice()) {
                report.push(format!("{} differs from a fresh compile", path.display()));
            }
        }
        if std::fs::read_to_string(&manifest_path).ok().as_deref() != Some(text.as_str()) {
            report.push(format!(
                "{} differs from the one this compile writes",
                manifest_path.display()
            ));
        }
        return Ok(report);
    }
    std::fs::create_dir_all(&spv_dir).map_err(|e| format!("{}: {e}", spv_dir.display()))?;
    // Variants no longer in the table lose their files.
    let keep: Vec<&PathBuf> = outputs.iter().map(|(p, _)| p).collect();
    for entry in std::fs::read_dir(&spv_dir)
        .map_err(|e| e.to_string())?
        .flatten()
    {
        let p = entry.path();
        if p.extension().is_some_and(|e| e == "spv") && !keep.contains(&&p) {
            std::fs::remove_file(&p).map_err(|e| format!("{}: {e}", p.display()))?;
            report.push(format!("removed {}", p.display()));
        }
    }
    for (path, bytes) in &outputs {
        std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    std::fs::write(&manifest_path, text)
        .map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    report.push(format!(
        "wrote {} variants and {}",
        outputs.len(),
        manifest_path.display()
    ));
    Ok(report)
}

fn main() -> ExitCode {
    let check = match std::env::args().nth(1).as_deref() {
        None => false,
        Some("--check") => true,
        Some(other) => {
            eprintln!("furprt-shaders: unknown argument `{other}` (none, or --check)");
            return ExitCode::FAILURE;
        }
    };
    match run(check) {
        Ok(report) if check && !report.is_empty() => {
            for line in report {
                eprintln!("furprt-shaders: {line}");
            }
            eprintln!(
                "furprt-shaders: the committed SPIR-V is not this compiler's: run `{}`",
                manifest::REGENERATE
            );
            ExitCode::FAILURE
        }
        Ok(report) => {
            for line in report {
                println!("furprt-shaders: {line}");
            }
            if check {
                println!("furprt-shaders: every variant and the manifest match a fresh compile");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("furprt-shaders: {e}");
            ExitCode::FAILURE
        }
    }
}
