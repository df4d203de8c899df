//! The built-in creature (`mesh::Character::creature`) against closed forms: its rest pose is
//! its bind mesh, its walk is a cycle, a foot follows the chain of rotations the walk's
//! formulas give at every key, diagonal legs move together, the hooves are bare; and
//! `furprt render --mesh creature` draws it in the default mode, validation on.

mod common;

use std::f32::consts::{PI, TAU};

use furprt::mesh::creature::{BODY_HEIGHT, HIP_SWING, KNEE_BEND, WALK_PERIOD};
use furprt::mesh::Character;
use glam::{DVec3, Quat};

fn creature() -> Character {
    Character::creature().unwrap()
}

/// The lowest vertex bound wholly to palette entry `joint` on the side (sign of x, of y).
fn foot(c: &Character, joint: u16, side: [f32; 2]) -> usize {
    let rig = c.rig.as_ref().unwrap();
    (0..c.bind.vertex_count())
        .filter(|&v| {
            let p = c.bind.positions[v];
            rig.joints[v][..]
                .iter()
                .zip(&rig.weights[v])
                .any(|(j, w)| *j == joint && *w == 1.0)
                && p.x * side[0] > 0.0
                && p.y * side[1] > 0.0
        })
        .min_by(|&a, &b| c.bind.positions[a].z.total_cmp(&c.bind.positions[b].z))
        .unwrap()
}

#[test]
fn the_rest_pose_is_the_bind_mesh_and_the_walk_is_a_cycle() {
    let c = creature();
    let rest = c.rest();
    let worst = rest
        .positions
        .iter()
        .zip(&c.bind.positions)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "rest against bind: {worst}");
    let start = c.posed("walk", 0.0).unwrap();
    let end = c.posed("walk", WALK_PERIOD).unwrap();
    let half = c.posed("walk", 0.5 * WALK_PERIOD).unwrap();
    let gap = |a: &furprt::mesh::Mesh, b: &furprt::mesh::Mesh| {
        a.positions
            .iter()
            .zip(&b.positions)
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f32::max)
    };
    assert!(gap(&start, &end) < 1e-5, "{}", gap(&start, &end));
    assert!(
        gap(&start, &half) > 0.1,
        "the walk moves: {}",
        gap(&start, &half)
    );
    start.validate("posed").unwrap();
    println!(
        "creature: {} vertices, {} triangles; rest vs bind {worst:e}",
        c.bind.vertex_count(),
        c.bind.triangle_count()
    );
}

/// The front-left foot at each key against the walk's formulas: the root's bob and roll, the
/// hip's swing `HIP_SWING · sin(x)`, the knee's bend `KNEE_BEND · max(0, sin(x + π/2))`,
/// composed by hand in f64.
#[test]
fn a_foot_follows_the_hip_and_knee_of_the_walks_formulas() {
    let c = creature();
    // Palette entries are the nodes: 3 and 7 are the front-left hip and knee.
    let v = foot(&c, 7, [1.0, 1.0]);
    let p = c.bind.positions[v].as_dvec3();
    let hip_local = DVec3::new(0.52, 0.2, -0.13);
    let knee_world =
        DVec3::new(0.0, 0.0, BODY_HEIGHT as f64) + hip_local - DVec3::new(0.0, 0.0, 0.38);
    for k in 0..=12 {
        let t = WALK_PERIOD * k as f32 / 12.0;
        let x = TAU * (k % 12) as f32 / 12.0;
        let root_t = DVec3::new(0.0, 0.0, (BODY_HEIGHT + 0.025 * (2.0 * x).cos()) as f64);
        let root_r = Quat::from_rotation_x(0.03 * x.sin()).as_dquat();
        let hip = Quat::from_rotation_y(HIP_SWING * x.sin()).as_dquat();
        let knee = Quat::from_rotation_y(KNEE_BEND * (x + 0.5 * PI).sin().max(0.0)).as_dquat();
        let want = root_t
            + root_r * (hip_local + hip * (DVec3::new(0.0, 0.0, -0.38) + knee * (p - knee_world)));
        let got = c.posed("walk", t).unwrap().positions[v].as_dvec3();
        assert!(
            (got - want).length() < 1e-5,
            "t = {t}: {got} against {want}"
        );
    }
}

#[test]
fn diagonal_legs_swing_together_and_the_hooves_and_nose_are_bare() {
    let c = creature();
    let feet = [
        foot(&c, 7, [1.0, 1.0]),
        foot(&c, 8, [1.0, -1.0]),
        foot(&c, 9, [-1.0, 1.0]),
        foot(&c, 10, [-1.0, -1.0]),
    ];
    let quarter = c.posed("walk", 0.25 * WALK_PERIOD).unwrap();
    let dx: Vec<f32> = feet
        .iter()
        .map(|&v| quarter.positions[v].x - c.bind.positions[v].x)
        .collect();
    // Front-left with back-right, front-right with back-left, the pairs opposite.
    assert!(
        dx[0] * dx[3] > 0.0 && dx[1] * dx[2] > 0.0 && dx[0] * dx[1] < 0.0,
        "{dx:?}"
    );
    let m = &c.bind.fur_mask;
    assert_eq!(m.len(), c.bind.vertex_count());
    for (p, f) in c.bind.positions.iter().zip(m) {
        if p.z < 0.05 {
            assert_eq!(*f, 0.0, "a hoof at {p} has fur");
        }
        if (p.z - BODY_HEIGHT).abs() < 0.1 && p.x.abs() < 0.3 {
            assert_eq!(*f, 1.0, "the body at {p} is bare");
        }
    }
    let nose = c
        .bind
        .positions
        .iter()
        .zip(m)
        .max_by(|a, b| a.0.x.total_cmp(&b.0.x))
        .unwrap();
    assert_eq!(*nose.1, 0.0, "the nose at {}", nose.0);
    assert!(c
        .bind
        .positions
        .iter()
        .all(|p| p.z >= -1e-6 && p.is_finite()));
}

#[test]
fn render_draws_the_creature_in_the_default_mode_and_refuses_an_unknown_animation() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_furprt"))
            .args(args)
            .current_dir(dir.path())
            .env("FURPRT_CACHE", dir.path().join("cache"))
            .output()
            .unwrap()
    };
    let o = run(&[
        "render",
        "--mesh",
        "creature",
        "-o",
        "c.png",
        "--width",
        "160",
        "--height",
        "128",
        "--validate",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("Texture mode"), "{err}");
    let img = image::open(dir.path().join("c.png")).unwrap().to_rgb8();
    let lit = img.pixels().filter(|p| p.0.iter().any(|c| *c > 20)).count();
    let share = lit as f64 / (160.0 * 128.0);
    assert!(share > 0.08 && share < 0.8, "the creature covers {share}");
    let o = run(&[
        "render",
        "--mesh",
        "creature",
        "--animation",
        "trot",
        "-o",
        "bad.png",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("walk"), "{err}");
    assert!(!dir.path().join("bad.png").exists());
}

/// `furprt view --mesh creature` walks on the GPU: after two steps of 0.25 s its frame is
/// `furprt render --time 0.5` (the CPU's f64 pose) within the golden tolerance, and not the
/// frame at t = 0.
#[test]
fn the_viewer_walks_the_creature_as_render_poses_it() {
    use common::golden::{difference, within_tolerance};
    let dir = tempfile::tempdir().unwrap();
    let scene =
        "[volume]\nwidth = 16\nheight = 16\nshells = 8\n[bake]\nbands = 2\ndirections = 32\n\
                 [render]\nwidth = 200\nheight = 160\n[[layers]]\ncount = 200\n\
                 [camera]\nposition = [1.8, -3.6, 2.2]\ntarget = [0.0, 0.0, 0.6]\n\
                 [mesh]\nkind = \"creature\"\nframe_camera = false\n";
    std::fs::write(dir.path().join("c.toml"), scene).unwrap();
    let x = common::xvfb::Xvfb::start();
    let run = |args: &[&str], display: Option<&str>| {
        common::furprt_ok(dir.path(), args, display);
    };
    let view = [
        "view",
        "c.toml",
        "--step",
        "0.25",
        "--frames",
        "3",
        "--screenshot",
        "v.png",
    ];
    run(&view, Some(&x.display));
    run(
        &["render", "c.toml", "-o", "half.png", "--time", "0.5"],
        None,
    );
    run(&["render", "c.toml", "-o", "start.png"], None);
    let image = |p: &str| image::open(dir.path().join(p)).unwrap().to_rgb8();
    for (other, same) in [("half.png", true), ("start.png", false)] {
        let (mean, frac, _) = difference(&image("v.png"), &image(other));
        eprintln!("view at 0.5 s against {other}: mean {mean}, {frac} over 8");
        assert_eq!(within_tolerance(mean, frac), same, "{other}: {mean} {frac}");
    }
}
