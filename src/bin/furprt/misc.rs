//! `furprt scene`, `devices`, `probe` and `sheet`.

use std::path::PathBuf;

use anyhow::Result;

use furprt::light::Environment;
use furprt::output;
use furprt::scene::DEFAULT_SCENE_TOML;
use furprt::sh::Basis;

use crate::common::{bake_scene, check_output, load_scene, scene_dir, thread_pool};

pub fn scene(print_default: bool, scene: Option<PathBuf>) -> Result<()> {
    if print_default {
        print!("{DEFAULT_SCENE_TOML}");
    } else {
        print!("{}", load_scene(scene.as_deref())?.to_toml());
    }
    Ok(())
}

pub fn devices() -> Result<()> {
    for d in furprt::gpu::list_devices()? {
        let status = if d.missing.is_empty() {
            "usable".to_string()
        } else {
            format!("lacks {}", d.missing.join(", "))
        };
        println!(
            "{} ({}, Vulkan {}, {}): {status}",
            d.name, d.kind, d.api_version, d.driver
        );
    }
    Ok(())
}

pub fn probe(output: PathBuf, width: usize, height: usize) -> Result<()> {
    check_output(&output)?;
    let rgb = furprt::light::probe::generated_sky(width.clamp(2, 16384), height.clamp(1, 16384));
    furprt::light::probe::write_rgb(&output, width.clamp(2, 16384), height.clamp(1, 16384), &rgb)?;
    eprintln!("wrote {}", output.display());
    Ok(())
}

pub fn sheet(
    scene: Option<PathBuf>,
    output: PathBuf,
    threads: Option<usize>,
    scale: u32,
) -> Result<()> {
    let scene_dir = scene_dir(scene.as_deref());
    let scene = load_scene(scene.as_deref())?;
    check_output(&output)?;
    let pool = thread_pool(threads)?;
    let (vol, desc, transfer, _) = bake_scene(&scene, &pool)?;
    let env = Environment::from_desc(&scene.environment, scene_dir.as_deref())?;
    let e = env.project(&Basis::new(desc.bands), &desc.directions);
    let light = transfer.light(&e);
    let sheet_desc = output::sheet::SheetDesc {
        scale,
        ..Default::default()
    };
    let img = output::sheet::render_sheet(&vol, &light, &sheet_desc)?;
    output::sheet::write_sheet(&output, &img)?;
    eprintln!("wrote {}", output.display());
    Ok(())
}
