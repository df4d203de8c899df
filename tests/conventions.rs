//! The host's conventions (docs/embedding.md, "Conventions"): reverse-Z, multisampling, alpha
//! to coverage, formats checked before anything is allocated, and the pipeline cache. Every
//! render runs under validation and ends with no live allocation (`common::with_gpu`).

mod common;

use ash::vk;
use common::{shoot_mesh_with, with_gpu, with_gpu_cache, MeshShot};
use furprt::bake::{bake_cpu, BakeDesc};
use furprt::fur::DensityVolume;
use furprt::mesh::Mesh;
use furprt::render::{
    Camera, DepthConvention, Frame, MeshSurface, Mode, Offscreen, OffscreenOptions, SceneView,
    Surface, TargetDesc,
};
use furprt::scene::Storage;
use furprt::sh::Basis;
use glam::Vec3;

const SIZE: [u32; 2] = [96, 72];

fn fur() -> (furprt::Scene, DensityVolume, furprt::transfer::Transfer) {
    fur_bands(3)
}

fn fur_bands(bands: u32) -> (furprt::Scene, DensityVolume, furprt::transfer::Transfer) {
    let mut scene = common::small_fur(16, 16, 8, 8);
    scene.bake.bands = bands;
    scene.bake.directions = 64;
    let vol = DensityVolume::from_scene(&scene);
    let t = bake_cpu(&vol, &BakeDesc::from_scene(&scene).unwrap(), &|_| {}).unwrap();
    (scene, vol, t)
}

/// The patch in `mode` with `options`, seen from the scene's camera (the patch's edges and the
/// skin's silhouette cross the image, so there are edges to antialias).
fn shoot(mode: Mode, options: OffscreenOptions<'_>) -> Frame {
    shoot_coloured(mode, options, None)
}

/// [`shoot`]; where `colour` is given, the skin alone (no hair: every density 0) in it.
fn shoot_coloured(mode: Mode, options: OffscreenOptions<'_>, colour: Option<[f32; 3]>) -> Frame {
    let (scene, mut vol, t) = fur();
    if colour.is_some() {
        vol.data.fill(0.0);
    }
    let e = furprt::light::Environment::from_desc(&scene.environment, None)
        .unwrap()
        .project(
            &Basis::new(3),
            &BakeDesc::from_scene(&scene).unwrap().directions,
        );
    let mut sv = SceneView::from_scene(&scene);
    sv.camera = Camera {
        position: Vec3::new(0.0, -30.0, 18.0),
        target: Vec3::ZERO,
        fov_deg: 40.0,
    };
    sv.half_extent = 8.0;
    if let Some(c) = colour {
        (sv.fur_colour, sv.skin_colour) = (c, c);
    }
    render_patch(&vol, &t, options, &sv.frame(&e, mode, SIZE[0], SIZE[1]))
}

/// One frame of the patch over `vol` and `t` (f32) by an Offscreen with `options`, read back.
fn render_patch(
    vol: &DensityVolume,
    t: &furprt::transfer::Transfer,
    options: OffscreenOptions<'_>,
    frame: &furprt::render::FrameDesc<'_>,
) -> Frame {
    with_gpu(|ctx| {
        let (modes, patch) = (&[frame.mode], Surface::Patch);
        let mut off =
            Offscreen::new_surface(ctx, vol, t, Storage::F32, SIZE, modes, patch, options).unwrap();
        let out = off.render(ctx, frame, true);
        off.destroy(ctx).unwrap();
        out.unwrap().1.unwrap()
    })
}

fn rgb(f: &Frame) -> Vec<f32> {
    f.rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

fn reverse() -> OffscreenOptions<'static> {
    OffscreenOptions {
        depth: DepthConvention::Reverse,
        ..Default::default()
    }
}

/// Reverse-Z (compare GREATER_OR_EQUAL, cleared to 0, the projection followed by z' = w − z)
/// draws what forward depth draws, in every mode on the patch and on a torus: the depth test
/// orders the same fragments. To raster noise: the f32 depths of the two conventions round
/// differently, so a fragment at an exactly equal depth may go either way.
#[test]
fn reverse_z_draws_what_forward_z_draws() {
    for mode in Mode::ALL {
        let (a, b) = (
            rgb(&shoot(mode, Default::default())),
            rgb(&shoot(mode, reverse())),
        );
        let diff: Vec<f32> = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).collect();
        let mean = diff.iter().sum::<f32>() / diff.len() as f32;
        let off = diff.iter().filter(|d| **d > 1e-3).count();
        eprintln!(
            "patch, {mode:?}: mean |forward − reverse| {mean:.2e}, {off} of {} values over 1e-3",
            diff.len()
        );
        assert!(mean < 1e-4 && off * 1000 < diff.len(), "{mode:?}");
        assert!(a.iter().any(|v| *v > 0.01), "{mode:?}: something is drawn");
    }
    // A torus: its far side is hidden by the depth test only (one band: the shot's light).
    let (_, vol, t) = fur_bands(1);
    let torus = Mesh::torus(6.0, 2.5, 48, 24).unwrap();
    let surface = || {
        Surface::Mesh(MeshSurface {
            mesh: &torus,
            uv_repeat: [4.0, 2.0],
            fins: false,
            smooth_extrusion: true,
            maps: Default::default(),
            dynamics: None,
        })
    };
    let shot = MeshShot {
        camera: Camera {
            position: Vec3::new(0.0, -20.0, 14.0),
            target: Vec3::ZERO,
            fov_deg: 45.0,
        },
        mode: Mode::Fragment,
        fur_height: 0.6,
        colours: [[1.0; 3], [0.3, 0.2, 0.1]],
        fins: None,
        lod: 0,
    };
    let a = shoot_mesh_with(&vol, &t, surface(), 80, &shot, Default::default());
    let b = shoot_mesh_with(&vol, &t, surface(), 80, &shot, reverse());
    let (a, b) = (rgb(&a), rgb(&b));
    let mean = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32;
    eprintln!("torus: mean |forward − reverse| {mean:.2e}");
    assert!(mean < 1e-3);
    // The check can fail: reverse-Z with the forward projection (the skin then loses to the
    // far side) would differ. Here: the skin colour fills what the fur leaves.
    assert!(a.iter().any(|v| *v > 0.05));
}

/// A host whose projections put depth in [−1, 1] (OpenGL's convention, `z_gl = 2 z − w` of the
/// Vulkan projection) states `DepthRange::MinusOneToOne` and draws what the Vulkan projection
/// draws, forward and reverse-Z; stating the wrong range draws something else (the check can
/// fail).
#[test]
fn a_minus_one_to_one_projection_draws_what_a_zero_to_one_one_draws() {
    use furprt::render::{DepthRange, FrameDesc};
    let (scene, vol, t) = fur();
    let e = vec![1.0; 9];
    let sv = SceneView::from_scene(&scene);
    // clip_gl = G · clip_vk with z_gl = 2 z − w.
    let g = glam::Mat4::from_cols(
        glam::Vec4::X,
        glam::Vec4::Y,
        glam::Vec4::new(0.0, 0.0, 2.0, 0.0),
        glam::Vec4::new(0.0, 0.0, -1.0, 1.0),
    );
    let draw = |options: OffscreenOptions<'_>, gl: bool| {
        let f = sv.frame(&e, Mode::Texture, SIZE[0], SIZE[1]);
        // Near and far planes close around the patch, so that part of it lies in the near
        // half of Vulkan's depth range (a misread range clips it away).
        let c = sv.camera;
        let dist = (c.position - c.target).length();
        let vk = furprt::render::camera::perspective_vulkan(
            c.fov_deg.to_radians(),
            SIZE[0] as f32 / SIZE[1] as f32,
            0.6 * dist,
            3.0 * dist,
        );
        let f = FrameDesc {
            proj: if gl { g * vk } else { vk },
            ..f
        };
        rgb(&render_patch(&vol, &t, options, &f))
    };
    for depth in [DepthConvention::Forward, DepthConvention::Reverse] {
        let vk = draw(
            OffscreenOptions {
                depth,
                ..Default::default()
            },
            false,
        );
        let gl = draw(
            OffscreenOptions {
                depth,
                depth_range: DepthRange::MinusOneToOne,
                ..Default::default()
            },
            true,
        );
        let mean = vk.iter().zip(&gl).map(|(a, b)| (a - b).abs()).sum::<f32>() / vk.len() as f32;
        eprintln!("{depth:?}: mean |[0, 1] − [−1, 1]| {mean:.2e}");
        assert!(mean < 1e-4, "{depth:?}: {mean}");
    }
    let wrong = draw(Default::default(), true);
    let right = draw(Default::default(), false);
    let mean = right
        .iter()
        .zip(&wrong)
        .map(|(a, b)| (a - b).abs())
        .sum::<f32>()
        / right.len() as f32;
    eprintln!("a [−1, 1] projection stated as [0, 1]: mean difference {mean:.2e}");
    assert!(mean > 1e-3);
}

/// Pixels whose 3×3 neighbourhood in `f` spans more than `t` in any channel: the edges.
fn edges(f: &[f32], t: f32) -> Vec<bool> {
    let (w, h) = (SIZE[0] as i64, SIZE[1] as i64);
    let at = |x: i64, y: i64, c: usize| {
        f[((y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) * 3) as usize + c]
    };
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            (0..3).any(|c| {
                let v: Vec<f32> = (-1..=1)
                    .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                    .map(|(dx, dy)| at(x + dx, y + dy, c))
                    .collect();
                let (lo, hi) = v
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
                hi - lo > t
            })
        })
        .collect()
}

/// Pixels of `f` strictly between the background (0) and `colour`: 5 % to 95 % of it in red.
fn partial(f: &[f32], colour: [f32; 3]) -> usize {
    f.chunks_exact(3)
        .filter(|p| (0.05 * colour[0]..0.95 * colour[0]).contains(&p[0]))
        .count()
}

/// MSAA 1, 2 (where the device has it; lavapipe has 1 and 4) and 4 render; the resolved
/// image is the 1× image away from the geometry's edges (the shader runs once per pixel, so
/// only coverage changes) and smoother along them: the bare skin of one colour on the black
/// clear has one edge, its silhouette, which one sample draws as all or nothing and more
/// samples as partial coverage.
#[test]
fn msaa_resolves_close_to_one_sample_and_smoother_at_edges() {
    let counts = with_gpu(|ctx| {
        let l = ctx.limits();
        let s = l.framebuffer_color_sample_counts & l.framebuffer_depth_sample_counts;
        [1, 2, 4]
            .into_iter()
            .filter(|n| {
                let has = s.contains(vk::SampleCountFlags::from_raw(*n));
                if !has {
                    eprintln!("{n}×: not on this device, left out");
                }
                has
            })
            .collect::<Vec<u32>>()
    });
    assert!(counts.contains(&4), "4× MSAA (Vulkan requires it)");
    let shots: Vec<Vec<f32>> = counts
        .iter()
        .map(|&n| {
            rgb(&shoot(
                Mode::Texture,
                OffscreenOptions {
                    samples: vk::SampleCountFlags::from_raw(n),
                    ..Default::default()
                },
            ))
        })
        .collect();
    let one = &shots[0];
    let mask = edges(one, 0.05);
    // Edges grown by a pixel: a resolve spreads an edge over its neighbours.
    let near: Vec<bool> = (0..mask.len())
        .map(|i| {
            let (w, x, y) = (SIZE[0] as usize, i % SIZE[0] as usize, i / SIZE[0] as usize);
            (y.saturating_sub(1)..=(y + 1).min(SIZE[1] as usize - 1))
                .any(|yy| (x.saturating_sub(1)..=(x + 1).min(w - 1)).any(|xx| mask[yy * w + xx]))
        })
        .collect();
    let edge_count = mask.iter().filter(|m| **m).count();
    assert!(edge_count > 50, "{edge_count} edge pixels");
    for (n, shot) in counts[1..].iter().zip(&shots[1..]) {
        let (mut sum, mut count) = (0.0f32, 0);
        for (i, far) in near.iter().map(|n| !n).enumerate() {
            if far {
                for c in 0..3 {
                    sum += (shot[i * 3 + c] - one[i * 3 + c]).abs();
                }
                count += 3;
            }
        }
        let away = sum / count as f32;
        eprintln!("{n}×: mean |{n}× − 1×| away from edges {away:.2e}");
        assert!(away < 2e-3, "{n}×: {away}");
    }
    let colour = [0.8, 0.6, 0.4];
    let flat = |n: u32| {
        let options = OffscreenOptions {
            samples: vk::SampleCountFlags::from_raw(n),
            ..Default::default()
        };
        rgb(&shoot_coloured(Mode::Floor, options, Some(colour)))
    };
    let one = flat(1);
    let full = one
        .chunks_exact(3)
        .filter(|p| p[0] > 0.5 * colour[0])
        .count();
    assert!(full > 500, "the patch covers {full} pixels");
    assert_eq!(partial(&one, colour), 0, "one sample: all or nothing");
    for &n in &counts[1..] {
        let p = partial(&flat(n), colour);
        eprintln!("{n}×: {p} partly covered pixels on the silhouette (1×: 0; the patch: {full})");
        assert!(p > 40, "{n}×: {p}");
    }
}

/// Alpha to coverage (4 samples, shells writing coverage instead of blending) renders fur
/// where blending does; it dithers the partial opacities into the samples, so the image is
/// not the blended one.
#[test]
fn alpha_to_coverage_renders() {
    let blended = rgb(&shoot(
        Mode::Texture,
        OffscreenOptions {
            samples: vk::SampleCountFlags::TYPE_4,
            ..Default::default()
        },
    ));
    let a2c = rgb(&shoot(
        Mode::Texture,
        OffscreenOptions {
            samples: vk::SampleCountFlags::TYPE_4,
            alpha_to_coverage: true,
            ..Default::default()
        },
    ));
    let lit = |f: &[f32]| f.iter().filter(|v| **v > 0.01).count();
    let diff = blended
        .iter()
        .zip(&a2c)
        .map(|(x, y)| (x - y).abs())
        .sum::<f32>()
        / a2c.len() as f32;
    eprintln!(
        "alpha to coverage: {} lit values against blending's {}, mean difference {diff:.3}",
        lit(&a2c),
        lit(&blended)
    );
    assert!(lit(&a2c) > lit(&blended) / 2);
    assert!(diff > 1e-4, "alpha to coverage changes the image");
}

/// A colour format the device cannot blend into, a format without depth, a sample count the
/// device lacks, and alpha to coverage without MSAA: each a typed error naming it, returned
/// before anything is allocated.
#[test]
fn an_unsupported_target_is_refused_before_anything_is_allocated() {
    let (_, vol, t) = fur();
    with_gpu(|ctx| {
        let good = TargetDesc::new(furprt::render::COLOUR_FORMAT, furprt::render::DEPTH_FORMAT);
        good.check(ctx).unwrap();
        let supported = ctx.limits().framebuffer_color_sample_counts
            & ctx.limits().framebuffer_depth_sample_counts;
        let missing = [64, 32, 16, 8, 2]
            .into_iter()
            .map(vk::SampleCountFlags::from_raw)
            .find(|s| !supported.contains(*s))
            .expect("a sample count this device lacks");
        for (target, names) in [
            (
                TargetDesc {
                    colour_format: vk::Format::R32G32B32A32_UINT,
                    ..good
                },
                "R32G32B32A32_UINT",
            ),
            (
                TargetDesc {
                    depth_format: vk::Format::R8_UNORM,
                    ..good
                },
                "R8_UNORM",
            ),
            (
                TargetDesc {
                    samples: missing,
                    ..good
                },
                "TargetDesc::samples",
            ),
            (
                TargetDesc {
                    alpha_to_coverage: true,
                    ..good
                },
                "TargetDesc::alpha_to_coverage",
            ),
        ] {
            let err = target.check(ctx).unwrap_err().to_string();
            eprintln!("{err}");
            assert!(err.contains(names), "{err}");
            // Through a renderer: refused with nothing left allocated.
            let desc = furprt::render::ShellRendererDesc {
                volume: &vol,
                transfer_view: vk::ImageView::null(),
                bands: t.bands,
                target,
                modes: &[Mode::Texture],
                lod_levels: 0,
                tint: None,
                tangents: None,
                compressed: None,
                fin_slices: None,
                shell_bands: None,
                filter: furprt::render::Filter::Prefiltered,
                filter_every_frame: false,
                transfer_format: vk::Format::R32G32B32A32_SFLOAT,
            };
            let refused = furprt::render::ShellRenderer::new(ctx, &desc);
            assert!(refused.is_err());
            assert!(ctx.live_allocations().is_empty());
        }
        let options = OffscreenOptions {
            samples: missing,
            ..Default::default()
        };
        let refused = Offscreen::new_surface(
            ctx,
            &vol,
            &t,
            Storage::F32,
            SIZE,
            &[Mode::Texture],
            Surface::Patch,
            options,
        );
        assert!(refused.is_err());
        assert!(ctx.live_allocations().is_empty());
    });
}

/// A context's pipeline cache gives data that seeds the next one, which creates every
/// pipeline (the patch's three modes and relighting, the mesh's, the GPU bake's) and renders
/// the same image; data of another program or a truncated file starts the cache empty instead
/// of reaching Vulkan. (Cold and warm start times are `furprt bench`'s, not a test's.)
#[test]
fn a_warm_pipeline_cache_creates_every_pipeline() {
    let (scene, vol, t) = fur();
    let torus = Mesh::torus(6.0, 2.5, 24, 12).unwrap();
    let build = |ctx: &furprt::gpu::Context| -> Vec<f32> {
        let desc = BakeDesc::from_scene(&scene).unwrap();
        let baked = furprt::bake::gpu::bake_gpu(ctx, &vol, &desc, Storage::F32, &|_| {}).unwrap();
        assert_eq!(baked.bands, 3);
        let mut mesh = Offscreen::new_surface(
            ctx,
            &vol,
            &t,
            Storage::F32,
            SIZE,
            &Mode::ALL,
            Surface::Mesh(MeshSurface {
                mesh: &torus,
                uv_repeat: [4.0, 2.0],
                fins: true,
                smooth_extrusion: true,
                maps: Default::default(),
                dynamics: None,
            }),
            Default::default(),
        )
        .unwrap();
        mesh.destroy(ctx).unwrap();
        let mut off =
            Offscreen::new(ctx, &vol, &t, Storage::F32, SIZE[0], SIZE[1], &Mode::ALL).unwrap();
        let sv = SceneView::from_scene(&scene);
        let e = vec![1.0; 9];
        let f = off
            .render(ctx, &sv.frame(&e, Mode::Texture, SIZE[0], SIZE[1]), true)
            .map(|(_, f)| f.unwrap().rgba);
        off.destroy(ctx).unwrap();
        f.unwrap()
    };
    let (cold, data) = with_gpu_cache(Some(vec![]), |ctx| {
        assert_ne!(ctx.pipeline_cache(), vk::PipelineCache::null());
        let img = build(ctx);
        (img, ctx.pipeline_cache_data().unwrap())
    });
    eprintln!("pipeline cache data: {} bytes", data.len());
    assert!(data.len() >= 32, "at least the header");
    let warm = with_gpu_cache(Some(data.clone()), build);
    assert_eq!(cold, warm);
    // Foreign and truncated data: a fresh, empty cache, no validation message.
    for bad in [
        b"not a pipeline cache at all, but text".to_vec(),
        data[..20].to_vec(),
    ] {
        with_gpu_cache(Some(bad), |ctx| {
            assert_ne!(ctx.pipeline_cache(), vk::PipelineCache::null());
        });
    }
    // Without one, none.
    with_gpu(|ctx| assert_eq!(ctx.pipeline_cache(), vk::PipelineCache::null()));
}

/// The bake's queue-ownership transfer (async compute): recorded as a release on the bake's
/// family and an acquire on the renderer's, it bakes the same bits as the single-queue path.
/// lavapipe has one queue family, so this runs the equal-families path (the release is the
/// whole barrier, the acquire records nothing) under validation; the two halves for distinct
/// families are checked as barriers below.
#[test]
fn the_async_compute_path_bakes_the_same_bits() {
    use furprt::bake::gpu::{bake_gpu, GpuBake};
    use furprt::gpu::barrier::{self, Access, QueueTransfer};
    let (scene, vol, _) = fur();
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let (single, released) = with_gpu(|ctx| {
        let single = bake_gpu(ctx, &vol, &desc, Storage::F16, &|_| {}).unwrap();
        let transfer = QueueTransfer {
            from: ctx.queue_family,
            to: ctx.queue_family,
        };
        let mut bake = GpuBake::new(ctx, &vol, &desc, Storage::F16).unwrap();
        // SAFETY: fresh command buffers of the context's queue; the bake lives until the waits.
        ctx.submit_and_wait("bake, then release", |cmd| unsafe {
            bake.record_upload(ctx, cmd)?;
            for i in 0..bake.num_chunks() {
                bake.record_chunk(ctx, cmd, i)?;
            }
            bake.record_release(ctx, cmd, Access::TransferRead, transfer)
        })
        .unwrap();
        ctx.submit_and_wait("acquire", |cmd| unsafe {
            bake.record_acquire(ctx, cmd, Access::TransferRead, transfer)
        })
        .unwrap();
        let t = bake.read_back(ctx).unwrap();
        bake.destroy(ctx).unwrap();
        (single, t)
    });
    assert_eq!(single.data, released.data, "the same bits");
    // Distinct families: the release gives up ownership after the bake's writes, the acquire
    // takes it before the reads, and both state the same layout change.
    let t = QueueTransfer { from: 2, to: 0 };
    let image = vk::Image::null();
    let r = barrier::release(image, Access::ComputeWrite, Access::ShaderSampled, t);
    let a = barrier::acquire(image, Access::ComputeWrite, Access::ShaderSampled, t).unwrap();
    for b in [&r, &a] {
        assert_eq!((b.src_queue_family_index, b.dst_queue_family_index), (2, 0));
        assert_eq!(
            (b.old_layout, b.new_layout),
            (
                vk::ImageLayout::GENERAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
            )
        );
    }
    assert_eq!(r.src_access_mask, vk::AccessFlags2::SHADER_STORAGE_WRITE);
    assert_eq!(r.dst_access_mask, vk::AccessFlags2::NONE);
    assert_eq!(a.src_access_mask, vk::AccessFlags2::NONE);
    assert!(a
        .dst_access_mask
        .contains(vk::AccessFlags2::SHADER_SAMPLED_READ));
    // Equal families: one ordinary barrier, no acquire.
    let same = QueueTransfer { from: 0, to: 0 };
    let r = barrier::release(image, Access::ComputeWrite, Access::ShaderSampled, same);
    assert_eq!(r.src_queue_family_index, vk::QUEUE_FAMILY_IGNORED);
    assert!(barrier::acquire(image, Access::ComputeWrite, Access::ShaderSampled, same).is_none());
}
