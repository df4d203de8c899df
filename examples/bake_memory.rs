//! Where a GPU bake's resident memory goes: the standalone bake's steps one at a time
//! (`GpuBake::new`, the upload, the chunks, `release_working`, the read-back), with the
//! process's resident set and its peak after each, both above the resident size before the bake
//! (Linux `VmRSS` and `VmHWM`, the peak reset first). On lavapipe device memory is host memory,
//! so this counts every buffer; on a discrete GPU it counts only host-side memory.
//!
//! `cargo run --release --example bake_memory -- [SCENE.toml]` (the default scene without one).

use anyhow::{Context as _, Result};
use furprt::bake::gpu::GpuBake;
use furprt::bake::BakeDesc;
use furprt::fur::DensityVolume;
use furprt::gpu::barrier::Access;

/// A `/proc/self/status` field in KiB.
fn kib(field: &str) -> Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status")?;
    let line = status
        .lines()
        .find(|l| l.starts_with(field))
        .with_context(|| format!("no {field} in /proc/self/status"))?;
    Ok(line.split_whitespace().nth(1).unwrap_or("0").parse()?)
}

fn main() -> Result<()> {
    let scene = match std::env::args().nth(1) {
        Some(path) => furprt::Scene::from_toml(&std::fs::read_to_string(&path)?, &path)?,
        None => furprt::Scene::default(),
    };
    let ctx = furprt::gpu::Context::new(&furprt::gpu::ContextDesc {
        validation: false,
        device_name: None,
        pipeline_cache: None,
    })?;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene)?;
    let base = kib("VmRSS")?;
    // Resets VmHWM to the current resident size (Linux 4.0 and later).
    std::fs::write("/proc/self/clear_refs", "5")?;
    let report = |step: &str| -> Result<()> {
        let mib = |k: u64| k.saturating_sub(base) as f64 / 1024.0;
        println!(
            "{step:<32} resident {:6.1} MiB   peak {:6.1} MiB",
            mib(kib("VmRSS")?),
            mib(kib("VmHWM")?)
        );
        Ok(())
    };
    println!("{:?} bake on {}", desc.method, ctx.device_name);
    let mut bake = GpuBake::new(&ctx, &vol, &desc, scene.bake.storage)?;
    let result = (|| -> Result<()> {
        println!("{:?}", bake.sizes());
        report("created")?;
        // SAFETY (all): command buffers come fresh from `submit_and_wait` on ctx's queue.
        ctx.submit_and_wait("upload", |cmd| unsafe { bake.record_upload(&ctx, cmd) })?;
        report("uploaded")?;
        bake.release_staging(&ctx)?;
        report("staging released")?;
        for i in 0..bake.num_chunks() {
            ctx.submit_and_wait("chunk", |cmd| unsafe { bake.record_chunk(&ctx, cmd, i) })?;
        }
        report(&format!("{} chunks baked", bake.num_chunks()))?;
        ctx.submit_and_wait("finish", |cmd| unsafe {
            bake.record_finish(&ctx, cmd, Access::TransferRead)
        })?;
        bake.release_working(&ctx)?;
        report("working buffers released")?;
        let transfer = bake.read_back(&ctx)?;
        report("read back (f64 transfer)")?;
        drop(transfer);
        Ok(())
    })();
    let destroyed = bake.destroy(&ctx);
    result?;
    destroyed?;
    report("destroyed")?;
    Ok(())
}
