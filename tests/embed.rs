//! Embedding: the host-engine example end to end (validation on, its image checked), the
//! all-at-once requirement check, and adoption that destroys nothing of the host's.

mod common;

use common::with_gpu;
use furprt::bake::gpu::bake_gpu;
use furprt::bake::BakeDesc;
use furprt::fur::DensityVolume;
use furprt::gpu::{check_host, Context, HostDesc};
use furprt::scene::{Scene, Storage};

fn small_scene() -> Scene {
    Scene::from_toml(
        "[volume]\nwidth = 8\nheight = 8\nshells = 4\n[bake]\ndirections = 16\nbands = 2\n\
         [[layers]]\ncount = 20\nbase_width = [0.4, 0.8]\nlength = [0.5, 1.0]\n",
        "small",
    )
    .unwrap()
}

/// A host description borrowing `ctx`'s objects (the test plays the host).
fn borrowed(ctx: &Context) -> HostDesc {
    HostDesc {
        entry: ctx.entry.clone(),
        instance: ctx.instance.clone(),
        physical_device: ctx.physical_device,
        device: ctx.device.clone(),
        queue_family: ctx.queue_family,
        queue_index: 0,
        allocator: None,
        debug_utils: true,
        enabled_features: furprt::gpu::required_device_features(),
        sampler_anisotropy: ctx.sampler_anisotropy.is_some(),
        fragment_stores_and_atomics: ctx.fragment_stores_and_atomics,
        shader_clip_distance: ctx.shader_clip_distance,
        enabled_extensions: vec![],
        // The host's cache is the context's own: furprt uses it and does not destroy it.
        pipeline_cache: ctx.pipeline_cache(),
    }
}

/// Runs the example `name` (built by `cargo test`) with the output `png`; it must exit 0.
fn run_example(name: &str, png: &std::path::Path) {
    run_example_with(name, png, &[]);
}

/// [`run_example`] with flags after the output path.
fn run_example_with(name: &str, png: &std::path::Path, flags: &[&str]) {
    let exe = std::env::current_exe().unwrap();
    let bin = exe
        .parent()
        .and_then(|deps| deps.parent())
        .unwrap()
        .join("examples")
        .join(name);
    assert!(bin.exists(), "{} (built by cargo test)", bin.display());
    let out = std::process::Command::new(&bin)
        .arg(png)
        .args(flags)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `examples/embed.rs` runs on the device under the validation layer with synchronization
/// validation, exits 0 (no message, no furprt allocation left, the host's allocations intact),
/// and its frame shows both the host's checkered plane and the fur.
#[test]
fn host_engine_example_draws_fur_over_its_own_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("embed.png");
    run_example("embed", &png);
    let img = image::open(&png).unwrap().to_rgb8();
    // The host's plane: the two checker shades of its colour (0.2, 0.45, 0.9) × {1, 0.8}.
    let plane = |p: &image::Rgb<u8>| {
        let [r, g, b] = p.0.map(|c| c as f64 / 255.0);
        [1.0, 0.8].iter().any(|k| {
            (r - 0.2 * k).abs() < 0.02 && (g - 0.45 * k).abs() < 0.02 && (b - 0.9 * k).abs() < 0.02
        })
    };
    // Fur: brown (red above blue), unlike the plane and the clear colour.
    let fur = |p: &image::Rgb<u8>| p.0[0] as i32 > p.0[2] as i32 + 8;
    let n = (img.width() * img.height()) as usize;
    let plane_px = img.pixels().filter(|p| plane(p)).count();
    let fur_px = img.pixels().filter(|p| fur(p)).count();
    eprintln!("embed frame: {plane_px} of {n} pixels are the host's plane, {fur_px} are fur");
    assert!(plane_px > n / 2, "host geometry missing: {plane_px} of {n}");
    assert!(fur_px > n / 50, "fur missing: {fur_px} of {n}");
    // Host geometry intact away from the patch: the corners are the plane.
    for (x, y) in [(2, img.height() - 3), (img.width() - 3, img.height() - 3)] {
        assert!(
            plane(img.get_pixel(x, y)),
            "corner ({x}, {y}) = {:?}",
            img.get_pixel(x, y)
        );
    }
    // The patch's middle is fur, not plane.
    let mid = (img.width() / 2, img.height() / 2);
    assert!(!plane(img.get_pixel(mid.0, mid.1)));
}

/// The host draws with reverse-Z and 4 samples (`--reverse-z --msaa 4`: its own pipeline
/// compares GREATER into a depth cleared to 0, its projection is reverse-Z, it resolves), and
/// furprt, told so at creation, draws the same frame: close to the forward, single-sampled one
/// everywhere (mean 8-bit difference) and equal but for edges (few pixels far off).
#[test]
fn host_engine_example_with_reverse_z_and_msaa_draws_the_same_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, conv) = (dir.path().join("plain.png"), dir.path().join("conv.png"));
    run_example("embed", &plain);
    run_example_with("embed", &conv, &["--reverse-z", "--msaa", "4"]);
    let (a, b) = (
        image::open(&plain).unwrap().to_rgb8(),
        image::open(&conv).unwrap().to_rgb8(),
    );
    let n = (a.width() * a.height()) as usize;
    let diffs: Vec<u8> = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| {
            p.0.iter()
                .zip(q.0)
                .map(|(x, y)| x.abs_diff(y))
                .max()
                .unwrap()
        })
        .collect();
    let mean = diffs.iter().map(|d| *d as f64).sum::<f64>() / n as f64;
    let far = diffs.iter().filter(|d| **d > 48).count();
    eprintln!("embed, reverse-Z and 4× MSAA against forward 1×: mean {mean:.2}, {far} of {n} pixels over 48");
    assert!(mean < 3.0, "{mean}");
    assert!(far < n / 50, "{far} of {n}");
    // A bad flag is refused.
    let exe = std::env::current_exe().unwrap();
    let bin = exe
        .parent()
        .and_then(|d| d.parent())
        .unwrap()
        .join("examples")
        .join("embed");
    let out = std::process::Command::new(&bin)
        .arg(dir.path().join("x.png"))
        .arg("--msaa")
        .output()
        .unwrap();
    assert!(!out.status.success());
}

/// `examples/embed_mesh.rs` (fur on the host's own torus buffers, the vertices rewritten and
/// the model turned between its two frames) exits 0 under validation; both frames show the
/// host's plane and fur, and the second differs from the first where the torus is.
#[test]
fn host_engine_example_draws_fur_on_its_own_animated_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("mesh.png");
    run_example("embed_mesh", &png);
    let second = image::open(&png).unwrap().to_rgb8();
    let first = image::open(dir.path().join("mesh-frame0.png"))
        .unwrap()
        .to_rgb8();
    let fur = |p: &image::Rgb<u8>| p.0[0] as i32 > p.0[2] as i32 + 8;
    let n = (second.width() * second.height()) as usize;
    for img in [&first, &second] {
        let fur_px = img.pixels().filter(|p| fur(p)).count();
        assert!(fur_px > n / 10, "fur missing: {fur_px} of {n}");
        let corner = img.get_pixel(2, img.height() - 3).0;
        assert!(
            corner[2] > corner[0] + 80,
            "the host's plane in the corner: {corner:?}"
        );
    }
    let changed = first
        .pixels()
        .zip(second.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 24))
        .count();
    eprintln!("embed_mesh: {changed} of {n} pixels changed between the frames");
    assert!(
        changed > n / 20,
        "the animation moved too little: {changed} of {n}"
    );
}

/// Everything a host lacks is reported at once, and nothing is created.
#[test]
fn host_requirements_are_checked_all_at_once() {
    with_gpu(|ctx| {
        let mut desc = borrowed(ctx);
        desc.queue_family = 99;
        desc.enabled_features = Default::default();
        // SAFETY: the objects are the harness context's, alive for the whole closure.
        let missing = unsafe { check_host(&desc) };
        assert!(
            missing.iter().any(|m| m.contains("synchronization2")),
            "{missing:?}"
        );
        assert!(
            missing.iter().any(|m| m.contains("dynamicRendering")),
            "{missing:?}"
        );
        assert!(
            missing.iter().any(|m| m.contains("queue family 99")),
            "{missing:?}"
        );
        match unsafe { Context::from_host(desc) } {
            Err(furprt::Error::Unsupported { missing: m, .. }) => assert_eq!(m, missing),
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => panic!("accepted a host without the required features"),
        }
        assert!(unsafe { check_host(&borrowed(ctx)) }.is_empty());
    });
}

/// An adopted context bakes with its own allocator, frees everything it made, and destroys
/// nothing of the host's: after it is dropped the host's device still bakes, bit for bit the
/// same, and its own allocations are untouched.
#[test]
fn adoption_destroys_only_what_furprt_created() {
    let scene = small_scene();
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    with_gpu(|host| {
        // The host holds an allocation of its own across the adoption.
        let keep = host
            .create_buffer(&furprt::gpu::memory::BufferDesc {
                name: "furprt test host buffer",
                size: 256,
                usage: ash::vk::BufferUsageFlags::STORAGE_BUFFER,
                location: gpu_allocator::MemoryLocation::GpuOnly,
            })
            .unwrap();
        // SAFETY: the harness context's objects outlive `adopted`, dropped inside.
        let adopted = unsafe { Context::from_host(borrowed(host)) }.unwrap();
        assert!(!adopted.owns_device() && host.owns_device());
        let a = bake_gpu(&adopted, &vol, &desc, Storage::F32, &|_| {}).unwrap();
        assert!(adopted.live_allocations().is_empty());
        drop(adopted);
        let b = bake_gpu(host, &vol, &desc, Storage::F32, &|_| {}).unwrap();
        assert_eq!(a, b);
        assert_eq!(
            host.live_allocations(),
            vec!["furprt test host buffer".to_string()]
        );
        host.destroy_buffer(keep).unwrap();
    });
}
