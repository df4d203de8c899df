//! The shell sweep against the exact march: exact where its one approximation (bilinear
//! reads of the neighbour shell) is exact, which includes every lattice direction
//! (`bake.snap_deg`) and the march's ray-length cut (truncation windows), and close elsewhere.

use furprt::bake::cpu::transmittance_all;
use furprt::bake::sweep::{Lattice, Pattern, Walk, DEFAULT_BUDGET, DEFAULT_STEEP};
use furprt::bake::{transmittance, BakeDesc, MarchDesc};
use furprt::fur::DensityVolume;
use furprt::rng::Rng;
use furprt::scene::Skin;
use glam::DVec3;

mod common;

fn random_volume(seed: u64, shells: usize) -> DensityVolume {
    let mut rng = Rng::new(seed, 0);
    let mut v = DensityVolume::filled(9, 7, shells, 1.0, 1.0, 0.0);
    for x in v.data.iter_mut() {
        *x = rng.unit() as f32;
    }
    v
}

fn exact(vol: &DensityVolume, m: &MarchDesc, d: DVec3) -> Vec<f64> {
    let plane = vol.width * vol.height;
    (0..vol.voxels())
        .map(|i| {
            transmittance(
                vol,
                m,
                [i % vol.width, (i % plane) / vol.width, i / plane],
                d,
            )
        })
        .collect()
}

/// With a whole-texel offset per shell (here (1, −2) texels per shell), every bilinear read
/// lands on a voxel centre, so the sweep is the exact march, up to rounding.
#[test]
fn whole_texel_offsets_are_exact() {
    let vol = random_volume(1, 6);
    for skin in [Skin::Opaque, Skin::Transparent] {
        let m = MarchDesc {
            absorption: 0.7,
            skin,
            max_ray_length: 1e6,
        };
        for d in [
            DVec3::new(1.0, -2.0, 1.0).normalize(),
            DVec3::Z,
            DVec3::new(0.0, 3.0, -1.0).normalize(),
        ] {
            let mut fast = vec![0.0; vol.voxels()];
            transmittance_all(&vol, &m, Walk::default(), d, &mut fast);
            for (a, b) in fast.iter().zip(exact(&vol, &m, d)) {
                assert!((a - b).abs() < 1e-12, "{skin:?} {d:?}: {a} vs {b}");
            }
        }
    }
}

/// Elsewhere the interpolation smooths sub-texel structure. White-noise density is the worst
/// case for it: the RMS error in T stays below 0.02 (measured 0.0132; the largest single error
/// is printed), and truncated (near-horizontal) rays are exact.
#[test]
fn fractional_offsets_are_close_and_truncated_rays_exact() {
    // Tall enough (40 shells) that the walks do not reach the top and the sweep reads.
    let vol = random_volume(2, 40);
    let m = MarchDesc {
        absorption: 0.03,
        skin: Skin::Opaque,
        max_ray_length: 1e6,
    };
    let d = DVec3::new(0.37, 0.21, 0.6).normalize();
    let mut fast = vec![0.0; vol.voxels()];
    transmittance_all(&vol, &m, Walk::default(), d, &mut fast);
    let ex = exact(&vol, &m, d);
    let worst = fast
        .iter()
        .zip(&ex)
        .fold(0.0f64, |w, (a, b)| w.max((a - b).abs()));
    let rms = (fast
        .iter()
        .zip(&ex)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / ex.len() as f64)
        .sqrt();
    eprintln!("white-noise volume: RMS |ΔT| = {rms:.4}, worst {worst:.4}");
    assert!(rms < 0.02, "{rms}");
    let short = MarchDesc {
        max_ray_length: 2.0,
        ..m
    };
    let d = DVec3::new(0.95, 0.1, 0.05).normalize();
    transmittance_all(&vol, &short, Walk::default(), d, &mut fast);
    for (a, b) in fast.iter().zip(exact(&vol, &short, d)) {
        assert!((a - b).abs() < 1e-12);
    }
}

/// Where the march stops a ray at `max_ray_length` after more than one shell step, inside
/// the volume, the sweep sees the same path: the depth of the whole strides within the length
/// (to the top, less the same from there on) plus the tail. Exact along a whole-texel
/// direction, in both sweep orders; close along a fractional one, where the two reads
/// interpolate.
#[test]
fn long_rays_stop_where_the_march_stops() {
    let vol = random_volume(3, 6);
    for (skin, d) in [
        (Skin::Opaque, DVec3::new(1.0, -2.0, 1.0)),
        (Skin::Transparent, DVec3::new(-2.0, 1.0, -1.0)),
    ] {
        let d = d.normalize();
        let m = MarchDesc {
            absorption: 0.2,
            skin,
            max_ray_length: 5.0, // one shell step is sqrt(6) < 5: two whole strides and a tail
        };
        let p = Pattern::new(&Lattice::of(&vol, Walk::default()), &m, d).unwrap();
        assert!(p.recurse && p.stride == 1);
        let win = p.window.as_ref().expect("a truncation window");
        assert_eq!(win.shells, 2);
        assert!(!win.tail.is_empty());
        let mut fast = vec![0.0; vol.voxels()];
        transmittance_all(&vol, &m, Walk::default(), d, &mut fast);
        let ex = exact(&vol, &m, d);
        let plane = vol.width * vol.height;
        let mut cut = 0;
        for (i, (a, b)) in fast.iter().zip(&ex).enumerate() {
            let s = i / plane;
            assert!((a - b).abs() < 1e-12, "{skin:?} shell {s}: {a} vs {b}");
            let to_exit = if d.z > 0.0 { vol.shells - s } else { s + 1 } as f64 - 0.5;
            cut += (to_exit * 6f64.sqrt() > m.max_ray_length) as usize;
        }
        assert!(cut > 0, "no ray was cut short");
    }
    // A fractional direction: the stride read and the window read both interpolate.
    let vol = random_volume(4, 16);
    let m = MarchDesc {
        absorption: 0.2,
        skin: Skin::Opaque,
        max_ray_length: 12.0,
    };
    let d = DVec3::new(0.83, 0.31, 0.24).normalize();
    let p = Pattern::new(&Lattice::of(&vol, Walk::default()), &m, d).unwrap();
    assert!(p.window.is_some() && p.offset[0].fract() != 0.0);
    let mut fast = vec![0.0; vol.voxels()];
    transmittance_all(&vol, &m, Walk::default(), d, &mut fast);
    let ex = exact(&vol, &m, d);
    let rms = |t: &[f64]| {
        (t.iter().zip(&ex).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / ex.len() as f64).sqrt()
    };
    // Without the window (the ray followed to the top, as if never cut short).
    let mut uncut = vec![0.0; vol.voxels()];
    let long = MarchDesc {
        max_ray_length: 1e6,
        ..m
    };
    transmittance_all(&vol, &long, Walk::default(), d, &mut uncut);
    let (with, without) = (rms(&fast), rms(&uncut));
    eprintln!("fractional window: RMS |ΔT| = {with:.4}, {without:.4} without the window");
    assert!(with < 0.5 * without, "{with} vs {without}");
}

/// `bake.snap_deg`: every direction of the default lattice set (texel = spacing, 32 shells,
/// budget 32, 2°) moves at most 2°, onto a lattice direction of its own (no two equal), the
/// set keeps its exact quarter-turn symmetry, and along every one of them the sweep is the
/// march to rounding, with truncation windows (a short `max_ray_length`) and both skins.
#[test]
fn lattice_directions_make_the_sweep_exact() {
    use furprt::bake::sweep::snap_directions;
    use furprt::sh::directions::{fibonacci_quad_symmetric, rotate_quarter};
    let fib = fibonacci_quad_symmetric(1024).unwrap();
    let lattice = Lattice {
        texel: 1.0,
        spacing: 1.0,
        shells: 32,
        budget: 32.0,
        steep: DEFAULT_STEEP,
    };
    let snapped = snap_directions(&fib[..256], &lattice, 2f64.to_radians());
    assert_eq!(snapped.len(), 1024);
    let mut seen = std::collections::HashSet::new();
    for (i, (a, b)) in snapped.iter().zip(&fib).enumerate() {
        assert!(
            a.dot(*b).acos() <= 2f64.to_radians() + 1e-12,
            "{i}: moved too far"
        );
        assert!((a.length() - 1.0).abs() < 1e-12);
        assert!(
            seen.insert([a.x, a.y, a.z].map(f64::to_bits)),
            "{i}: taken twice"
        );
        assert_eq!(
            snapped[(i + 256) % 1024],
            rotate_quarter(*a, 1),
            "{i}: not symmetric"
        );
        // A whole number of texels per whole number of shells.
        let m = (1..=16).find(|m| {
            let o = [a.x / a.z.abs() * *m as f64, a.y / a.z.abs() * *m as f64];
            o.iter().all(|v| (v - v.round()).abs() < 1e-9)
        });
        assert!(m.is_some(), "{i}: {a:?} is not a lattice direction");
    }
    // Exactness on a small random volume of the same lattice, every 16th direction.
    let vol = random_volume(5, 32);
    for skin in [Skin::Opaque, Skin::Transparent] {
        let m = MarchDesc {
            absorption: 0.05,
            skin,
            max_ray_length: 40.0,
        };
        let mut windows = 0;
        for d in snapped.iter().step_by(16) {
            let Some(p) = Pattern::new(&Lattice::of(&vol, Walk::budget(32.0)), &m, *d) else {
                continue;
            };
            windows += p.window.is_some() as usize;
            assert!(
                !p.recurse || p.offset.iter().all(|o| o.fract() == 0.0),
                "{d:?}: offset {:?}",
                p.offset
            );
            let mut fast = vec![0.0; vol.voxels()];
            transmittance_all(&vol, &m, Walk::budget(32.0), *d, &mut fast);
            for (a, b) in fast.iter().zip(exact(&vol, &m, *d)) {
                assert!((a - b).abs() < 1e-12, "{skin:?} {d:?}: {a} vs {b}");
            }
        }
        assert!(windows > 0, "{skin:?}: no direction was cut short");
    }
}

/// Every pattern piece is the march's own step: the pieces of any direction sum to the walk's
/// length (its stride's shells, or `max_ray_length`), the pieces in the start shell end at its
/// boundary, each shell step's pieces span one shell, and the offset is where the walk ends.
#[test]
fn patterns_conserve_length() {
    let m = MarchDesc {
        absorption: 1.0,
        skin: Skin::Transparent,
        max_ray_length: 256.0,
    };
    let dirs = furprt::sh::directions::fibonacci_quad_symmetric(256).unwrap();
    let mut strides = std::collections::BTreeSet::new();
    for d in dirs {
        let (tx, sp) = (0.7, 1.3);
        let p = Pattern::new(
            &Lattice {
                texel: tx,
                spacing: sp,
                shells: 20,
                budget: DEFAULT_BUDGET,
                steep: DEFAULT_STEEP,
            },
            &m,
            d,
        )
        .unwrap();
        strides.insert(p.stride);
        let along =
            |ds: usize| -> f64 { p.pieces.iter().filter(|q| q.ds == ds).map(|q| q.len).sum() };
        let total: f64 = p.pieces.iter().map(|q| q.len).sum();
        let end = (p.stride as f64 * sp / d.z.abs()).min(m.max_ray_length);
        assert!((total - end).abs() < 1e-9 * end, "{d:?}: {total} vs {end}");
        assert!((along(0) - (0.5 * sp / d.z.abs()).min(end)).abs() < 1e-9 * end);
        assert!(p.pieces.windows(2).all(|w| w[0].ds <= w[1].ds));
        if p.recurse {
            for ds in 1..p.stride {
                let l = sp / d.z.abs();
                assert!((along(ds) - l).abs() < 1e-9 * l, "{d:?} step {ds}");
            }
            let last = p.pieces.last().unwrap();
            assert_eq!(last.ds, p.stride);
            // The end point lies in the last piece's texel.
            for (a, o) in [(last.dx, p.offset[0]), (last.dy, p.offset[1])] {
                let e = 0.5 + o; // texel coordinates of the end, relative to the start texel
                assert!(e >= a as f64 - 1e-9 && e <= a as f64 + 1.0 + 1e-9, "{d:?}");
            }
        }
    }
    // Steep directions walk several shells between reads, near-horizontal ones one.
    assert!(
        strides.contains(&1) && strides.iter().any(|s| *s >= 4),
        "{strides:?}"
    );
}

/// The stride rule: a whole-texel offset reads every shell (exact), a steep direction whose
/// offset is a third of a texel walks three shells to land on a voxel centre, a short volume
/// is walked to the top, and no walk exceeds the budget.
#[test]
fn stride_lands_reads_on_voxel_centres() {
    use furprt::bake::sweep::{stride, MAX_STRIDE};
    assert_eq!(stride([1.0, -2.0], 32, DEFAULT_BUDGET), 1);
    assert_eq!(stride([0.0, 0.0], 32, DEFAULT_BUDGET), 1);
    assert_eq!(stride([1.0 / 3.0, 0.0], 32, DEFAULT_BUDGET), 3);
    assert_eq!(stride([0.25, 0.5], 32, DEFAULT_BUDGET), 4);
    assert_eq!(stride([0.25, 0.5], 3, DEFAULT_BUDGET), 3); // three shells: a walk to the top, no read
    for o in [[0.013, 0.71], [3.7, 0.2], [40.0, 9.0]] {
        let m = stride(o, 32, DEFAULT_BUDGET);
        assert!(
            m <= MAX_STRIDE
                && (m == 1 || m as f64 * (1.0 + o[0].abs() + o[1].abs()) <= DEFAULT_BUDGET)
        );
    }
}

/// The sweep bake of a small fur scene: close to the exact bake (the light under Green's
/// environment within 0.6 % relative RMSE), and the same bits on 1 and 2 threads.
#[test]
fn sweep_bake_is_close_to_the_exact_bake_and_deterministic() {
    use furprt::bake::{bake_cpu, BakeDesc};
    use furprt::scene::BakeMethod;
    let mut scene = common::small_fur(16, 16, 12, 16);
    scene.bake.directions = 256;
    scene.bake.method = BakeMethod::Sweep;
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| bake_cpu(&vol, &desc, &|_| {}).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert!(a
        .data
        .iter()
        .zip(&b.data)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    let march = BakeDesc {
        method: BakeMethod::March,
        ..desc.clone()
    };
    let exact = bake_cpu(&vol, &march, &|_| {}).unwrap();
    let env = furprt::light::Environment::from_desc(&scene.environment, None).unwrap();
    let e = env.project(&furprt::sh::Basis::new(desc.bands), &desc.directions);
    let (la, le) = (a.light(&e), exact.light(&e));
    let num: f64 = la.iter().zip(&le).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = le.iter().map(|y| y * y).sum();
    let rel = (num / den).sqrt();
    eprintln!("sweep vs exact light: relative RMSE {rel:.4}");
    assert!(rel < 0.006, "{rel}"); // measured 0.0038 (budget 8)
}

/// `bake.sweep_steep`: a direction moving less than that many texels sideways per shell walks
/// from every voxel to the exit face and reads no shell, so it is the march to rounding, both
/// ways (a transparent skin walks down to the bottom) and where `max_ray_length` stops the
/// walk inside the volume. With `sweep_steep = 0` the same directions read bilinearly and
/// differ where no ray is cut short (so this fails if the steep walk is not taken).
#[test]
fn steep_directions_walk_to_the_top_exactly() {
    let vol = random_volume(6, 40);
    let dirs = [
        DVec3::new(0.1, 0.05, 1.0),
        DVec3::new(-0.2, 0.15, 1.0),
        DVec3::new(0.03, -0.3, -1.0),
    ];
    for (skin, max_ray_length) in [
        (Skin::Opaque, 1e6),
        (Skin::Transparent, 1e6),
        (Skin::Transparent, 9.5),
    ] {
        let m = MarchDesc {
            absorption: 0.3,
            skin,
            max_ray_length,
        };
        for d in dirs.map(DVec3::normalize) {
            if skin == Skin::Opaque && d.z < 0.0 {
                continue;
            }
            let p = Pattern::new(&Lattice::of(&vol, Walk::default()), &m, d).unwrap();
            assert!(
                !p.recurse && p.window.is_none() && p.stride == vol.shells,
                "{d:?}"
            );
            let ex = exact(&vol, &m, d);
            let mut fast = vec![0.0; vol.voxels()];
            transmittance_all(&vol, &m, Walk::default(), d, &mut fast);
            for (a, b) in fast.iter().zip(&ex) {
                assert!((a - b).abs() < 1e-12, "{skin:?} {d:?}: {a} vs {b}");
            }
            if max_ray_length < 1e6 {
                continue; // a truncation window may be exact here too
            }
            let read = Walk {
                steep: 0.0,
                ..Walk::default()
            };
            assert!(
                Pattern::new(&Lattice::of(&vol, read), &m, d)
                    .unwrap()
                    .recurse
            );
            transmittance_all(&vol, &m, read, d, &mut fast);
            let worst = fast
                .iter()
                .zip(&ex)
                .fold(0.0f64, |w, (a, b)| w.max((a - b).abs()));
            assert!(
                worst > 1e-3,
                "{skin:?} {d:?}: the reads matched the march ({worst})"
            );
        }
    }
    // Not steep: (0.3, 0.25) texels per shell is 0.55 ≥ ½, so it still reads.
    let d = DVec3::new(0.3, 0.25, 1.0).normalize();
    let m = MarchDesc {
        absorption: 0.3,
        skin: Skin::Opaque,
        max_ray_length: 1e6,
    };
    assert!(
        Pattern::new(&Lattice::of(&vol, Walk::default()), &m, d)
            .unwrap()
            .recurse
    );
}

/// `bake::sweep::Summary` (what `bake --explain` prints) counts every walked direction once:
/// an opaque skin blocks exactly the directions below the horizon, each walked direction
/// either walks to the top or has one stride, and snapping onto the lattice (which makes the
/// sweep the exact march along a direction) never lowers the count of exact directions.
#[test]
fn the_sweep_summary_counts_each_walked_direction_once() {
    let scene = furprt::Scene::from_toml("", "test").unwrap();
    let vol = furprt::fur::DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene).unwrap();
    let s = furprt::bake::sweep::Summary::of(
        &Lattice::of(&vol, desc.walk()),
        &desc.march,
        &desc.directions,
        vol.shells,
    );
    let up = desc.directions.iter().filter(|d| d.z > 0.0).count();
    assert_eq!(s.walked, up);
    assert_eq!(s.to_top + s.by_stride.values().sum::<usize>(), s.walked);
    assert!(s.exact <= s.walked && s.to_top <= s.exact, "{s:?}");
    assert!(s.reads_per_voxel > 1.0, "{s:?}");
    let m0 = desc.snap_moves_deg();
    // acos near 1 reads a few 1e-6 degrees for a direction that did not move.
    let most = m0.iter().fold(0.0f64, |a, m| a.max(*m));
    assert!(most < 1e-5, "no snapping moves nothing: {most}");

    let snapped = furprt::Scene::from_toml("[bake]\nsnap_deg = 3.0\n", "test").unwrap();
    let sdesc = BakeDesc::from_scene(&snapped).unwrap();
    let moves = sdesc.snap_moves_deg();
    assert!(moves.iter().any(|m| *m > 0.0));
    assert!(moves.iter().all(|m| *m <= 3.0 + 1e-9), "{moves:?}");
    let t = furprt::bake::sweep::Summary::of(
        &Lattice::of(&vol, sdesc.walk()),
        &sdesc.march,
        &sdesc.directions,
        vol.shells,
    );
    assert!(t.exact > s.exact, "snapped {t:?} against {s:?}");
}
