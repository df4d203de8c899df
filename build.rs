//! Checks the committed SPIR-V in `shaders/spv/` (embedded by `src/gpu/shaders.rs`) against the
//! GLSL it was made from, with no shader compiler: each variant's hash of its source, includes
//! and definitions must be the one in `shaders/spv/manifest.tsv`, and each `.spv` file the one
//! the manifest names. Otherwise the build fails with one line naming the shader and the command
//! that regenerates it (`cargo run --release -p furprt-shaders`; docs/shaders.md). The
//! manifest's own hash becomes `FURPRT_SHADER_MANIFEST`, which `furprt --version` prints.

use std::path::PathBuf;

#[allow(dead_code)]
#[path = "shaders/manifest.rs"]
mod manifest;

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let shader_dir = root.join("shaders");
    // A directory is scanned whole, so this covers every source, include, `.spv` and the
    // manifest code included above.
    println!("cargo:rerun-if-changed=shaders");
    match manifest::check(&shader_dir) {
        Ok(checked) => println!(
            "cargo:rustc-env=FURPRT_SHADER_MANIFEST={:016x}",
            checked.hash
        ),
        Err(e) => {
            // `cargo::error` (Cargo 1.84, the crate's rust-version) prints it as one error line.
            println!("cargo::error={e}");
            std::process::exit(1);
        }
    }
}
