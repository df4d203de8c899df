//! The GPU test harness shared by the Vulkan tests: a validated context, failing on any
//! validation message (also those sent while the context is destroyed) and on live
//! allocations at teardown.

#[allow(dead_code)] // not every test binary compares golden images
pub mod golden;

use furprt::gpu::{Context, ContextDesc};

#[allow(dead_code)] // not every test binary that shares this module touches the GPU
pub fn with_gpu<T>(f: impl FnOnce(&Context) -> T) -> T {
    let ctx = Context::new(&ContextDesc {
        validation: true,
        device_name: None,
    })
    .unwrap_or_else(|e| panic!("a Vulkan device with validation (run tools/setup.sh): {e}"));
    let canary = ctx.canary();
    let out = f(&ctx);
    let live = ctx.live_allocations();
    assert!(live.is_empty(), "live allocations at teardown: {live:?}");
    drop(ctx);
    let messages = std::mem::take(&mut *canary.lock().unwrap());
    assert!(
        messages.is_empty(),
        "validation messages:\n{}",
        messages.join("\n")
    );
    out
}

/// The default scene's fur on a smaller tile: `width × height × shells` voxels with every
/// layer's hair count divided by `divisor` (so small tiles keep a fur-like density).
#[allow(dead_code)]
pub fn small_fur(width: u32, height: u32, shells: u32, divisor: u32) -> furprt::Scene {
    let mut scene = furprt::Scene::default();
    scene.volume.width = width;
    scene.volume.height = height;
    scene.volume.shells = shells;
    for l in &mut scene.layers {
        l.count /= divisor;
    }
    scene
}
