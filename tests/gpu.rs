//! The Vulkan bake on the machine's device (lavapipe in CI), with the validation layer and
//! synchronization validation on: any message of warning level or above fails the test, and
//! every test ends with zero live allocations.

use std::f64::consts::PI;

use ash::vk;
use furprt::bake::gpu::{bake_gpu, eval_sh_table, GpuBake};
use furprt::bake::{bake_cpu, BakeDesc, Transfer};
use furprt::fur::DensityVolume;
use furprt::gpu::barrier::Access;
use furprt::rng::Rng;
use furprt::scene::{BakeMethod, Scene, Storage};
use furprt::sh::{self, Basis};
use furprt::transfer::texel_location;
use glam::DVec3;

mod common;

use common::with_gpu;

/// The canary has teeth: an invalid call is caught (and drained so the harness stays green).
#[test]
fn validation_canary_catches_an_invalid_call() {
    with_gpu(|ctx| {
        // VUID-VkBufferCreateInfo-usage-requiredbitmask: usage must not be 0.
        let info = vk::BufferCreateInfo::default()
            .size(16)
            .usage(vk::BufferUsageFlags::empty());
        let buf = unsafe { ctx.device.create_buffer(&info, None) };
        if let Ok(b) = buf {
            unsafe { ctx.device.destroy_buffer(b, None) };
        }
        let msgs = ctx.take_validation_messages();
        assert!(
            msgs.iter()
                .any(|m| m.contains("VUID-VkBufferCreateInfo-usage-requiredbitmask")),
            "{msgs:?}"
        );
    });
}

/// The GLSL basis (shaders/include/sh.glsl) against the Rust one, to f32 accuracy, for all
/// 8 bands the shaders support, at random directions, the poles and the axes.
#[test]
fn glsl_sh_matches_rust() {
    let mut rng = Rng::new(4, 4);
    let mut dirs: Vec<(DVec3, f64)> = (0..500)
        .map(|_| {
            let z = rng.range(-1.0, 1.0);
            let phi = rng.range(0.0, 2.0 * PI);
            let s = (1.0 - z * z).sqrt();
            (DVec3::new(s * phi.cos(), s * phi.sin(), z), 1.0)
        })
        .collect();
    for a in [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
    ] {
        dirs.push((a, 1.0));
    }
    dirs.push((DVec3::new(0.6, 0.8, 0.0), 0.5)); // a weight other than 1
    let bands = 8;
    let k = sh::num_coeffs(bands);
    let got = with_gpu(|ctx| eval_sh_table(ctx, &dirs, bands).unwrap());
    let basis = Basis::new(bands);
    let mut worst = 0.0f64;
    for (j, (d, w)) in dirs.iter().enumerate() {
        let want = basis.eval_vec(*d);
        for i in 0..k {
            let g = got[j * k + i] as f64;
            let err = (g - w * want[i]).abs();
            worst = worst.max(err);
            assert!(
                err < 2e-6,
                "Y_{:?}({d:?}): glsl {g}, rust {}",
                sh::lm(i),
                w * want[i]
            );
        }
    }
    eprintln!("worst |GLSL − Rust| over 8 bands: {worst:e}");
}

fn max_abs(t: &Transfer) -> f64 {
    t.data.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn max_diff(a: &Transfer, b: &Transfer) -> f64 {
    assert_eq!(
        (a.width, a.height, a.shells, a.bands),
        (b.width, b.height, b.shells, b.bands)
    );
    a.data
        .iter()
        .zip(&b.data)
        .fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn gpu_vs_cpu(scene: &Scene) -> (f64, f64, f64) {
    let vol = DensityVolume::from_scene(scene);
    let desc = BakeDesc::from_scene(scene).unwrap();
    let cpu = bake_cpu(&vol, &desc, &|_| {}).unwrap();
    let (g32, g16) = with_gpu(|ctx| {
        (
            bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap(),
            bake_gpu(ctx, &vol, &desc, Storage::F16, &|_| {}).unwrap(),
        )
    });
    assert!(g32.data.iter().chain(&g16.data).all(|v| v.is_finite()));
    (max_abs(&cpu), max_diff(&cpu, &g32), max_diff(&cpu, &g16))
}

/// The GPU bake of `scene` (f32 and f16) against the CPU bake: f32 within 1e-4 of max |t|;
/// f16 keeps 11 significant bits, and Vulkan lets the f32 → f16 store round to nearest or
/// toward zero (lavapipe truncates), so one ulp, 2^-10 relative, bounds it.
fn assert_gpu_matches_cpu(label: &str, scene: &Scene) {
    let (scale, d32, d16) = gpu_vs_cpu(scene);
    assert_within_gpu_tolerance(label, scale, d32, d16);
}

/// The tolerances of [`assert_gpu_matches_cpu`] on the largest CPU value and the f32 and f16
/// differences.
fn assert_within_gpu_tolerance(label: &str, scale: f64, d32: f64, d16: f64) {
    eprintln!(
        "{label}: max|t| = {scale}, f32 diff {:e} rel, f16 diff {:e} rel",
        d32 / scale,
        d16 / scale
    );
    assert!(d32 <= 1e-4 * scale, "{label} f32: {d32} > 1e-4 × {scale}");
    assert!(
        d16 <= 2f64.powi(-10) * scale * 1.01,
        "{label} f16: {d16} vs {scale}"
    );
}

/// The paper's default scene: 64×64×32, 1024 directions, 25 coefficients, by march (the
/// default) and by sweep.
#[test]
fn default_scene_gpu_matches_cpu() {
    for method in [BakeMethod::March, BakeMethod::Sweep] {
        let mut scene = Scene::default();
        scene.bake.method = method;
        assert_gpu_matches_cpu(&format!("default scene, {method:?}"), &scene);
    }
}

/// Non-square, non-cubic voxels, a transparent skin (the sweep runs both ways: two batches
/// through the accumulator), 4 bands (16 functions: 4 full layers) and 3 bands (9: a partly
/// used last layer); by sweep and by march.
#[test]
fn non_square_non_cubic_scene_gpu_matches_cpu() {
    for (bands, method) in [(4, "sweep"), (3, "sweep"), (4, "march"), (3, "march")] {
        let text = format!(
            "[volume]\nwidth = 24\nheight = 10\nshells = 7\ntexel_size = 0.6\nshell_spacing = 1.7\n\
             [bake]\nbands = {bands}\ndirections = 256\nskin = \"transparent\"\nabsorption = 0.8\n\
             method = \"{method}\"\n\
             [[layers]]\ncount = 150\nbase_width = [0.4, 1.8]\nlength = [0.3, 1.0]\ncurvature = [0.0, 0.1]\n"
        );
        let scene = Scene::from_toml(&text, "non-square").unwrap();
        assert_gpu_matches_cpu(&format!("24×10×7, {bands} bands, {method}"), &scene);
    }
}

/// The sweep reads its headers, pieces and SH rows through one uniform-buffer window per
/// direction batch (at most 64 KiB). With 7 bands (49 functions: 196-byte rows) and 2048
/// directions no window holds every row, so each side of a transparent skin takes several
/// batches, most of whose SH windows start between two rows' alignment (`row_base` ≠ 0); the
/// result must still be the CPU sweep's. Width 12 reads and writes the rings a quad of texels
/// at a time (`RING_QUADS`); width 13 a texel at a time, with a partly filled last quad.
#[test]
fn sweep_across_uniform_windows_matches_cpu() {
    for width in [12, 13] {
        let text = format!(
            "[volume]\nwidth = {width}\nheight = 10\nshells = 6\n\
             [bake]\nbands = 7\ndirections = 2048\nskin = \"transparent\"\nmethod = \"sweep\"\n\
             [[layers]]\ncount = 60\nbase_width = [0.4, 1.2]\nlength = [0.4, 1.0]\n"
        );
        let scene = Scene::from_toml(&text, "windows").unwrap();
        let vol = DensityVolume::from_scene(&scene);
        let desc = BakeDesc::from_scene(&scene).unwrap();
        let batches = with_gpu(|ctx| {
            let mut bake = GpuBake::new(ctx, &vol, &desc, Storage::F32).unwrap();
            let n = bake.num_chunks() / vol.shells as u64;
            bake.destroy(ctx).unwrap();
            n
        });
        // 1024 directions each way; a 64 KiB window holds 334 rows of 196 bytes.
        assert!(
            batches >= 8,
            "{batches} batches: the windows did not split the directions"
        );
        assert_gpu_matches_cpu(
            &format!("{width}×10×6, 7 bands, 2048 directions in {batches} batches"),
            &scene,
        );
    }
}

/// Lattice directions (`bake.snap_deg`): every stride read lands on a voxel centre (the
/// shader's one-fetch path) and a short `max_ray_length` cuts rays inside the volume both ways
/// (truncation windows, transparent skin), so the GPU sweep must give the CPU **march**'s
/// transfer (the CPU sweep equals it to rounding there, `tests/sweep.rs`), at width 12 (quad
/// rings) and 13 (per-texel rings).
#[test]
fn lattice_sweep_with_windows_matches_cpu_march() {
    for width in [12, 13] {
        let text = format!(
            "[volume]\nwidth = {width}\nheight = 10\nshells = 12\n\
             [bake]\nbands = 4\ndirections = 256\nskin = \"transparent\"\nmethod = \"sweep\"\n\
             sweep_budget = 32.0\nsnap_deg = 3.0\nmax_ray_length = 20.0\n\
             [[layers]]\ncount = 60\nbase_width = [0.4, 1.2]\nlength = [0.4, 1.0]\n"
        );
        let scene = Scene::from_toml(&text, "lattice").unwrap();
        let vol = DensityVolume::from_scene(&scene);
        let desc = BakeDesc::from_scene(&scene).unwrap();
        let lattice = furprt::bake::sweep::Lattice::of(&vol, desc.walk());
        let patterns: Vec<_> = desc
            .directions
            .iter()
            .filter_map(|d| furprt::bake::sweep::Pattern::new(&lattice, &desc.march, *d))
            .collect();
        assert!(patterns
            .iter()
            .all(|p| !p.recurse || p.offset.iter().all(|o| o.fract() == 0.0)));
        for up in [true, false] {
            assert!(
                patterns.iter().any(|p| p.up == up && p.window.is_some()),
                "no window going up = {up}"
            );
        }
        let march = BakeDesc {
            method: BakeMethod::March,
            ..desc.clone()
        };
        let cpu = bake_cpu(&vol, &march, &|_| {}).unwrap();
        let (g32, g16) = with_gpu(|ctx| {
            (
                bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap(),
                bake_gpu(ctx, &vol, &desc, Storage::F16, &|_| {}).unwrap(),
            )
        });
        assert_within_gpu_tolerance(
            &format!("lattice {width}×10×12, GPU sweep against the CPU march"),
            max_abs(&cpu),
            max_diff(&cpu, &g32),
            max_diff(&cpu, &g16),
        );
    }
}

/// Stiff windows: a dense slab under empty shells, a transparent skin and absorption up to
/// 10⁶, along lattice directions. A truncation window subtracts two depths to the far face;
/// through the slab those are huge while the window above it is nearly empty, so an f32
/// difference of uncapped depths lost a few per cent (3.6·10⁻² of max |t| before `DEPTH_CAP`). The
/// GPU sweep must still give the CPU march's transfer along lattice directions, and the CPU
/// sweep's (f64) along the Fibonacci set.
#[test]
fn stiff_windows_match_cpu_march() {
    use furprt::bake::sweep::{snap_directions, Lattice};
    let mut vol = DensityVolume::filled(8, 8, 12, 1.0, 1.0, 0.0);
    vol.data[..4 * 64].fill(1.0);
    vol.data[6 * 64 + 9] = 0.001;
    vol.data[8 * 64 + 20] = 0.002;
    let fib = sh::directions::fibonacci_quad_symmetric(256).unwrap();
    let lattice = Lattice::of(&vol, furprt::bake::sweep::Walk::budget(32.0));
    let snapped = snap_directions(&fib[..64], &lattice, 3f64.to_radians());
    // The lattice set against the CPU march (exact there); the Fibonacci set, read
    // bilinearly, against the CPU sweep.
    for (absorption, (directions, budget, reference)) in [1.0, 1e4, 1e6].into_iter().flat_map(|r| {
        [
            (r, (&snapped, 32.0, BakeMethod::March)),
            (r, (&fib, 8.0, BakeMethod::Sweep)),
        ]
    }) {
        let mut desc = BakeDesc {
            bands: 2,
            directions: directions.clone(),
            march: furprt::bake::MarchDesc {
                absorption,
                skin: furprt::scene::Skin::Transparent,
                max_ray_length: 30.0,
            },
            method: reference,
            sweep_budget: budget,
            sweep_steep: furprt::bake::sweep::DEFAULT_STEEP,
        };
        let cpu = bake_cpu(&vol, &desc, &|_| {}).unwrap();
        desc.method = BakeMethod::Sweep;
        let (g32, g16) = with_gpu(|ctx| {
            (
                bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap(),
                bake_gpu(ctx, &vol, &desc, Storage::F16, &|_| {}).unwrap(),
            )
        });
        assert_within_gpu_tolerance(
            &format!(
                "stiff windows, absorption {absorption:e}, budget {budget}, against {reference:?}"
            ),
            max_abs(&cpu),
            max_diff(&cpu, &g32),
            max_diff(&cpu, &g16),
        );
    }
}

/// Embedding path: the whole bake recorded into one command buffer gives the same bits as
/// the chunked standalone bake, and two bakes are identical; for both methods.
#[test]
fn one_command_buffer_bake_equals_chunked_bake() {
    let mut scene = common::small_fur(16, 16, 8, 16);
    scene.bake.directions = 64;
    scene.bake.storage = Storage::F32;
    let vol = DensityVolume::from_scene(&scene);
    let mut desc = BakeDesc::from_scene(&scene).unwrap();
    with_gpu(|ctx| {
        for method in [BakeMethod::March, BakeMethod::Sweep] {
            desc.method = method;
            let a = bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap();
            let b = bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap();
            assert!(a
                .data
                .iter()
                .zip(&b.data)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            let mut bake = GpuBake::new(ctx, &vol, &desc, Storage::F32).unwrap();
            // The chunks' marches (how the standalone bake groups its submissions) add up to
            // every voxel × every direction the method walks: all of them for the march, the
            // upward ones for the sweep (the default skin is opaque).
            let marches: u64 = (0..bake.num_chunks()).map(|i| bake.chunk_marches(i)).sum();
            let walked = match method {
                BakeMethod::March => desc.directions.len(),
                BakeMethod::Sweep => desc.directions.iter().filter(|d| d.z > 0.0).count(),
            };
            assert_eq!(marches, vol.voxels() as u64 * walked as u64, "{method:?}");
            ctx.submit_and_wait("one-shot bake", |cmd| unsafe {
                bake.record_bake(ctx, cmd, Access::TransferRead)
            })
            .unwrap();
            let c = bake.read_back(ctx).unwrap();
            bake.destroy(ctx).unwrap();
            assert!(a
                .data
                .iter()
                .zip(&c.data)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    });
}

/// `GpuBake::release_working` leaves only the transfer image: afterwards the recording calls
/// fail with a typed error, and the image still reads back to the standalone bake's bits.
/// Every buffer of at least `DEDICATED_BUFFER_BYTES` has a memory block of its own (so freeing
/// it returns the memory). The readback copies a few shells at a time: 64×64 texels × 7 RGBA32F
/// layers is 448 KiB a shell, so 6 shells take 3 copies of 2.
#[test]
fn release_working_keeps_only_the_image() {
    use furprt::gpu::memory::DEDICATED_BUFFER_BYTES;
    let mut scene = common::small_fur(64, 64, 6, 16);
    scene.bake.directions = 64;
    let vol = DensityVolume::from_scene(&scene);
    let mut desc = BakeDesc::from_scene(&scene).unwrap();
    assert_eq!(desc.bands, 5);
    with_gpu(|ctx| {
        for method in [BakeMethod::March, BakeMethod::Sweep] {
            desc.method = method;
            let standalone = bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap();
            let mut bake = GpuBake::new(ctx, &vol, &desc, Storage::F32).unwrap();
            let report = ctx.with_allocator(|a| a.generate_report()).unwrap();
            let mut large = 0;
            for block in &report.blocks {
                let allocs = &report.allocations[block.allocations.clone()];
                for a in allocs.iter().filter(|a| a.name.starts_with("furprt")) {
                    if a.size >= DEDICATED_BUFFER_BYTES {
                        // Images are always dedicated; count the buffers.
                        large += usize::from(a.name != "furprt transfer array");
                        assert_eq!(allocs.len(), 1, "{method:?}: {} shares a block", a.name);
                    }
                }
            }
            // The sweep's rings (32 upward directions × a few 17 KiB planes each) are large;
            // the march's buffers may all be small.
            if method == BakeMethod::Sweep {
                assert!(large >= 1, "no sweep buffer reached the dedicated size");
            }
            ctx.submit_and_wait("bake", |cmd| unsafe {
                bake.record_bake(ctx, cmd, Access::TransferRead)
            })
            .unwrap();
            bake.release_working(ctx).unwrap();
            assert_eq!(
                ctx.live_allocations(),
                vec!["furprt transfer array".to_string()]
            );
            let again = ctx.submit_and_wait("after release", |cmd| unsafe {
                bake.record_chunk(ctx, cmd, 0)
            });
            assert!(
                matches!(
                    again,
                    Err(furprt::Error::Argument {
                        field: "GpuBake",
                        ..
                    })
                ),
                "{again:?}"
            );
            let read = bake.read_back(ctx).unwrap();
            bake.destroy(ctx).unwrap();
            assert_eq!(read.shells, 6);
            assert!(standalone
                .data
                .iter()
                .zip(&read.data)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            assert!(read.data.iter().any(|v| *v != 0.0));
        }
    });
}

/// Layout: coefficient i of shell s is at layer s·ceil(K/4) + i/4, channel i mod 4.
#[test]
fn texture_array_layout() {
    assert_eq!(texel_location(0, 0, 25), (0, 0));
    assert_eq!(texel_location(0, 24, 25), (6, 0));
    assert_eq!(texel_location(31, 24, 25), (31 * 7 + 6, 0));
    assert_eq!(texel_location(2, 5, 9), (2 * 3 + 1, 1));
    assert_eq!(furprt::transfer::layers_per_shell(25) * 32, 224);
}

/// Scenes beyond a device limit are refused before any allocation, naming the limit and field.
#[test]
fn device_limits_are_checked_before_allocating() {
    with_gpu(|ctx| {
        let vol = DensityVolume::filled(4, 4, 1024, 1.0, 1.0, 0.1);
        let mut desc = BakeDesc {
            bands: 8,
            directions: sh::directions::fibonacci_quad_symmetric(16).unwrap(),
            march: furprt::bake::MarchDesc {
                absorption: 1.0,
                skin: furprt::scene::Skin::Opaque,
                max_ray_length: 10.0,
            },
            method: furprt::scene::BakeMethod::March,
            sweep_budget: furprt::bake::sweep::DEFAULT_BUDGET,
            sweep_steep: furprt::bake::sweep::DEFAULT_STEEP,
        };
        let layers_limit = ctx.limits().max_image_array_layers as usize;
        match GpuBake::new(ctx, &vol, &desc, Storage::F16) {
            Err(furprt::Error::DeviceLimit {
                limit,
                field,
                needed,
                ..
            }) if 1024 * 16 > layers_limit => {
                assert_eq!(limit, "maxImageArrayLayers");
                assert!(field.contains("volume.shells"), "{field}");
                assert_eq!(needed, 1024 * 16);
            }
            Err(e) => panic!("unexpected error {e}"),
            Ok(mut b) => {
                assert!(1024 * 16 <= layers_limit, "accepted {layers_limit}");
                b.destroy(ctx).unwrap();
            }
        }
        desc.bands = 9;
        let e = GpuBake::new(
            ctx,
            &DensityVolume::filled(2, 2, 2, 1.0, 1.0, 0.0),
            &desc,
            Storage::F32,
        )
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
        assert!(e.contains("bake.bands") && e.contains("1 ..= 8"), "{e}");
        // Where the driver caps loop iterations (llvmpipe: 65535 per invocation), a single
        // ray longer than the cap is refused rather than silently cut short.
        if let Some(cap) = ctx.max_loop_iterations() {
            desc.bands = 2;
            desc.march.max_ray_length = 1e5;
            let thin = DensityVolume::filled(8, 8, 64, 0.001, 1.0, 0.1);
            match GpuBake::new(ctx, &thin, &desc, Storage::F32) {
                Err(furprt::Error::DeviceLimit { needed, max, .. }) => {
                    assert!(needed > cap && max == cap)
                }
                Err(e) => panic!("unexpected {e}"),
                Ok(_) => panic!("a {cap}-iteration cap cannot march rays of ~10^5 steps"),
            }
        }
        assert!(ctx.live_allocations().is_empty());
    });
}

/// The memory check counts what the bake allocates: for the march and the sweep, in one
/// direction batch and in several (accumulator), the figure the check compared with the heap
/// (`GpuBake::sizes`) matches the bytes the allocator holds for the bake to within alignment.
/// Before, the check left out the sweep's tiled density, patterns, paths and every accumulator.
#[test]
fn memory_check_counts_every_allocation() {
    let scene = common::small_fur(24, 20, 12, 8);
    let vol = DensityVolume::from_scene(&scene);
    let mut desc = BakeDesc::from_scene(&scene).unwrap();
    with_gpu(|ctx| {
        let mut batched = [false; 2];
        for (mi, method) in [BakeMethod::March, BakeMethod::Sweep]
            .into_iter()
            .enumerate()
        {
            for (max_len, dirs) in [(256.0, 1024), (4000.0, 4096)] {
                desc.method = method;
                desc.march.max_ray_length = max_len;
                desc.directions = sh::directions::fibonacci_quad_symmetric(dirs).unwrap();
                let before = ctx.live_allocation_bytes();
                let mut bake = GpuBake::new(ctx, &vol, &desc, Storage::F16).unwrap();
                let held = ctx.live_allocation_bytes() - before;
                let sizes = bake.sizes();
                let counted = sizes.total();
                bake.destroy(ctx).unwrap();
                batched[mi] |= sizes.accumulator > 4;
                // Alignment may round each of the ≤ 9 allocations up (256 B buffers, 64 KiB
                // image pages at most); a missing buffer would be far larger.
                assert!(
                    held >= counted && held <= counted + 9 * 65536,
                    "{method:?} max_len {max_len}: counted {counted} ({sizes:?}), held {held}"
                );
                if method == BakeMethod::Sweep {
                    assert!(sizes.sweep_paths > 0 && sizes.density >= vol.voxels() as u64 * 16);
                }
            }
        }
        // Long rays (march) and 4096 directions (sweep) split the directions into batches where
        // the driver caps loop iterations (llvmpipe), so the accumulator was counted there.
        if ctx.max_loop_iterations().is_some() {
            assert_eq!(batched, [true, true], "no batched bake was checked");
        }
        assert!(ctx.live_allocations().is_empty());
    });
}

/// A mip chain uploads and reads back level by level: a 12×5×3 `R16_SFLOAT` array with its
/// four levels (12×5, 6×2, 3×1, 1×1), every texel of every level a distinct value, copied in
/// with `record_levels_to_image` and each level copied out on its own, under validation; and
/// more levels than the size allows is refused by name.
#[test]
fn a_mip_chain_uploads_and_reads_back_level_by_level() {
    use furprt::gpu::barrier;
    use furprt::gpu::memory::{BufferDesc, ImageDesc};
    with_gpu(|ctx| {
        let desc = |levels| ImageDesc {
            name: "test mip chain",
            width: 12,
            height: 5,
            layers: 3,
            levels,
            format: vk::Format::R16_SFLOAT,
            usage: vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_DST
                | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        };
        let e = ctx.create_image(&desc(5)).err().unwrap().to_string();
        assert!(
            e.contains("ImageDesc::levels") && e.contains("1 ..= 4"),
            "{e}"
        );
        let image = ctx.create_image(&desc(4)).unwrap();
        let sizes: Vec<[u32; 2]> = (0..4).map(|l| image.level_size(l)).collect();
        assert_eq!(sizes, [[12, 5], [6, 2], [3, 1], [1, 1]]);
        let texels: usize = sizes.iter().map(|[w, h]| (w * h * 3) as usize).sum();
        let values: Vec<half::f16> = (0..texels).map(|i| half::f16::from_f32(i as f32)).collect();
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let staging = ctx
            .create_upload(
                "test mip staging",
                vk::BufferUsageFlags::TRANSFER_SRC,
                &bytes,
            )
            .unwrap();
        let back = ctx
            .create_buffer(&BufferDesc {
                name: "test mip readback",
                size: bytes.len() as u64,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: gpu_allocator::MemoryLocation::GpuToCpu,
            })
            .unwrap();
        let regions = image.level_copies(2);
        ctx.submit_and_wait("test mip chain", |cmd| {
            // SAFETY: fresh command buffer; every object outlives the wait.
            unsafe {
                furprt::gpu::memory::record_levels_to_image(&ctx.device, cmd, &staging, &image, 2);
                barrier::record(
                    &ctx.device,
                    cmd,
                    &[],
                    &[barrier::image(
                        image.raw,
                        Access::TransferWrite,
                        Access::TransferRead,
                    )],
                );
                for r in &regions {
                    furprt::gpu::memory::record_image_to_host(&ctx.device, cmd, &image, *r, &back);
                }
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(
            back.read().unwrap(),
            &bytes[..],
            "every level, texel for texel"
        );
        ctx.destroy_buffer(back).unwrap();
        ctx.destroy_buffer(staging).unwrap();
        ctx.destroy_image(image).unwrap();
    });
}

/// The compute mip chain (`gpu::downsample`) is the area-weighted mean of the level below:
/// a 12×5×3 `RGBA16F` array (levels 12×5, 6×2, 3×1, 1×1: odd sizes, so spans of three texels
/// with fractional weights) built from its own level 0, against each level's box overlaps
/// computed here in f64 from the GPU's level below (the rounding to f16 of one level, not the
/// chain's, is what each comparison allows).
#[test]
fn the_compute_mip_chain_is_the_area_weighted_mean_of_the_level_below() {
    use furprt::gpu::barrier;
    use furprt::gpu::memory::{BufferDesc, ImageDesc};
    let (w0, h0, layers) = (12u32, 5u32, 3u32);
    with_gpu(|ctx| {
        let image = ctx
            .create_image(&ImageDesc {
                name: "test compute mips",
                width: w0,
                height: h0,
                layers,
                levels: 4,
                format: vk::Format::R16G16B16A16_SFLOAT,
                usage: vk::ImageUsageFlags::STORAGE
                    | vk::ImageUsageFlags::TRANSFER_DST
                    | vk::ImageUsageFlags::TRANSFER_SRC,
                aspect: vk::ImageAspectFlags::COLOR,
                samples: vk::SampleCountFlags::TYPE_1,
            })
            .unwrap();
        let sizes: Vec<[u32; 2]> = (0..4).map(|l| image.level_size(l)).collect();
        let count = |[w, h]: [u32; 2]| (w * h * layers * 4) as usize;
        let total: usize = sizes.iter().map(|&s| count(s)).sum();
        // Level 0: distinct values in [0, 1); the levels above start as zeros.
        let mut rng = Rng::new(7, 0);
        let values: Vec<half::f16> = (0..total)
            .map(|i| half::f16::from_f64(if i < count(sizes[0]) { rng.unit() } else { 0.0 }))
            .collect();
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let staging = ctx
            .create_upload(
                "test mips staging",
                vk::BufferUsageFlags::TRANSFER_SRC,
                &bytes,
            )
            .unwrap();
        let back = ctx
            .create_buffer(&BufferDesc {
                name: "test mips readback",
                size: bytes.len() as u64,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: gpu_allocator::MemoryLocation::GpuToCpu,
            })
            .unwrap();
        let pass = ctx.create_downsample("test mips", &image, &image).unwrap();
        ctx.submit_and_wait("test compute mips", |cmd| {
            let d = &ctx.device;
            // SAFETY: fresh command buffer; every object outlives the wait.
            unsafe {
                furprt::gpu::memory::record_levels_to_image(d, cmd, &staging, &image, 8);
                let level0 = |a, b| barrier::image_levels(image.raw, a, b, 0, 1);
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[level0(Access::TransferWrite, Access::ComputeRead)],
                );
                pass.record(d, cmd, &image, Access::TransferWrite, Access::TransferRead);
                barrier::record(
                    d,
                    cmd,
                    &[],
                    &[level0(Access::ComputeRead, Access::TransferRead)],
                );
                for r in image.level_copies(8) {
                    furprt::gpu::memory::record_image_to_host(d, cmd, &image, r, &back);
                }
            }
            Ok(())
        })
        .unwrap();
        let got: Vec<f64> = back
            .read()
            .unwrap()
            .chunks_exact(2)
            .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f64())
            .collect();
        // The weight of texel i of n under texel x of m: the overlap of [x n/m, (x+1) n/m)
        // with [i, i + 1), over the span's length.
        let weight = |x: usize, m: usize, i: usize, n: usize| {
            let r = n as f64 / m as f64;
            let (a, b) = (x as f64 * r, (x + 1) as f64 * r);
            ((b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0)) / r
        };
        let mut offset = 0;
        let mut worst = 0.0f64;
        for l in 1..4 {
            let below = &got[offset..offset + count(sizes[l - 1])];
            let start = offset + count(sizes[l - 1]);
            let [n, nh] = sizes[l - 1].map(|v| v as usize);
            let [m, mh] = sizes[l].map(|v| v as usize);
            for layer in 0..layers as usize {
                for y in 0..mh {
                    for x in 0..m {
                        for c in 0..4 {
                            let mut want = 0.0;
                            for j in 0..nh {
                                for i in 0..n {
                                    let t = below[((layer * nh + j) * n + i) * 4 + c];
                                    want += weight(x, m, i, n) * weight(y, mh, j, nh) * t;
                                }
                            }
                            let have = got[start + ((layer * mh + y) * m + x) * 4 + c];
                            worst = worst.max((have - want).abs());
                        }
                    }
                }
            }
            offset = start;
        }
        println!("worst difference from the level below's area-weighted mean: {worst:.2e}");
        assert!(worst < 1e-3, "{worst}");
        ctx.destroy_downsample(pass);
        ctx.destroy_buffer(back).unwrap();
        ctx.destroy_buffer(staging).unwrap();
        ctx.destroy_image(image).unwrap();
    });
}
