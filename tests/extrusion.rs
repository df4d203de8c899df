//! The shells' extrusion normal on the machine's Vulkan device (lavapipe in CI), validation
//! on: on a flat-shaded cube (hard edges, a copy of each corner per face) the fur closes over
//! every edge and corner, where moving each copy along its own normal leaves the corners bare.

mod common;

use common::MeshShot;
use furprt::fur::DensityVolume;
use furprt::render::camera::Camera;
use furprt::render::{Frame, MeshSurface, Mode, Surface};
use furprt::transfer::Transfer;
use glam::Vec3;

const SIZE: u32 = 200;
const FUR: f32 = 0.3;
const S: usize = 8;

/// Every voxel the same density (0.5): wherever a shell lies, the pixel is not background.
fn volume() -> (DensityVolume, Transfer) {
    let vol = DensityVolume::filled(4, 4, S, 1.0, 0.5, 0.5);
    let light = vec![1.0; vol.voxels()];
    let t = Transfer::from_light(&vol, light);
    (vol, t)
}

/// Straight down on the unit cube (half-size 1) from z = 8.
fn above() -> Camera {
    Camera {
        position: Vec3::new(0.0, -1e-3, 8.0),
        target: Vec3::ZERO,
        fov_deg: 24.0,
    }
}

/// The cube from above ([`shoot_from`]).
fn shoot(smooth: bool) -> Frame {
    shoot_from(above(), smooth)
}

/// The cube in floor mode seen by `camera`, with the smoothed extrusion normal or each
/// vertex's own.
fn shoot_from(camera: Camera, smooth: bool) -> Frame {
    let cube = common::meshes::flat_cube(1.0);
    let (vol, t) = volume();
    let surface = Surface::Mesh(MeshSurface {
        mesh: &cube,
        uv_repeat: [1.0, 1.0],
        fins: false,
        smooth_extrusion: smooth,
        maps: Default::default(),
        dynamics: None,
    });
    let shot = MeshShot {
        camera,
        mode: Mode::Floor,
        fur_height: FUR,
        colours: [[1.0; 3], [0.2; 3]],
        fins: None,
        lod: 0,
    };
    common::shoot_mesh(&vol, &t, surface, SIZE, &shot)
}

/// Whether anything was drawn at the pixel world point `p` projects to (the target is
/// cleared to opaque black; the fur and skin have colour).
fn drawn(f: &Frame, p: Vec3) -> bool {
    let cam = above();
    let clip = cam.proj(1.0) * cam.view() * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = ((ndc.x + 1.0) * 0.5 * f.width as f32) as usize;
    let y = ((ndc.y + 1.0) * 0.5 * f.height as f32) as usize;
    f.rgba[4 * (y * f.width as usize + x)] > 0.0
}

/// Points just beyond each of the top face's four corners, seen from above (symmetric, so the
/// image's row order does not matter): inside the fur of the top corner with the smoothed
/// normal (the shells at height s reach `1 + s·FUR/√3` there), and outside every face's shells
/// with per-vertex normals (the top's shells end at the face's edge, the sides' stand
/// edge-on beside it).
fn corner_points() -> Vec<Vec3> {
    let mut out = vec![];
    for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
        for a in [0.15, 0.25, 0.35] {
            let d = 1.0 + a * FUR;
            out.push(Vec3::new(sx * d, sy * d, 1.0));
        }
    }
    out
}

/// On a flat-shaded cube, with the smoothed extrusion normal, the fur covers every point past
/// the top face's corners; with each copy's own normal (`smooth_extrusion: false`) none of
/// them: the check fails on the old normal. Both draw the face itself and leave the far
/// background empty.
#[test]
fn the_fur_closes_over_a_flat_shaded_cubes_corners() {
    let smooth = shoot(true);
    let split = shoot(false);
    for f in [&smooth, &split] {
        assert!(
            drawn(f, Vec3::new(0.3, 0.2, 1.0)),
            "the top face is not drawn"
        );
        assert!(!drawn(f, Vec3::new(1.3, 1.3, 1.0)), "background is drawn");
    }
    let points = corner_points();
    let covered = |f: &Frame| points.iter().filter(|p| drawn(f, **p)).count();
    let (c_smooth, c_split) = (covered(&smooth), covered(&split));
    eprintln!(
        "{} points past the corners: covered {c_smooth} (smoothed), {c_split} (per vertex)",
        points.len()
    );
    assert_eq!(
        c_smooth,
        points.len(),
        "background shows through the smoothed fur"
    );
    assert_eq!(
        c_split, 0,
        "the per-vertex normal covers the corners: the check cannot fail"
    );
}

/// The top face's +x edge seen face-on (from the bisector of its two faces): with per-vertex
/// normals the rays just inside the edge pass between the two faces' shell stacks and show the
/// bare skin (its colour exactly); with the smoothed normal they cross the fur.
#[test]
fn the_fur_closes_over_an_edge_seen_face_on() {
    let bisector = Camera {
        position: Vec3::new(1.0, -1e-3, 1.0) + 20.0 * Vec3::new(1.0, 0.0, 1.0).normalize(),
        target: Vec3::new(1.0, 0.0, 1.0),
        fov_deg: 4.0,
    };
    let shoot_edge = |smooth: bool| shoot_from(bisector, smooth);
    // Points just inside the edge on either face; the pixel's red channel.
    let red = |f: &Frame, p: Vec3| {
        let clip = bisector.proj(1.0) * bisector.view() * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        let x = ((ndc.x + 1.0) * 0.5 * f.width as f32) as usize;
        let y = ((ndc.y + 1.0) * 0.5 * f.height as f32) as usize;
        f.rgba[4 * (y * f.width as usize + x)]
    };
    let mut points = vec![];
    for y in [-0.5, 0.0, 0.5] {
        for e in [0.03 * FUR, 0.05 * FUR] {
            points.push(Vec3::new(1.0 - e, y, 1.0));
            points.push(Vec3::new(1.0, y, 1.0 - e));
        }
    }
    let (smooth, split) = (shoot_edge(true), shoot_edge(false));
    let furred = |f: &Frame| points.iter().filter(|p| red(f, **p) > 0.25).count();
    // The skin's colour, to the f16 target's rounding.
    let bare = |f: &Frame| {
        points
            .iter()
            .filter(|p| (red(f, **p) - 0.2).abs() < 1e-3)
            .count()
    };
    eprintln!(
        "{} points along the edge: furred {} / bare {} (smoothed), furred {} / bare {} (per vertex)",
        points.len(),
        furred(&smooth),
        bare(&smooth),
        furred(&split),
        bare(&split)
    );
    assert_eq!(
        furred(&smooth),
        points.len(),
        "the smoothed fur opens at the edge"
    );
    assert_eq!(
        bare(&split),
        points.len(),
        "per vertex, the edge is covered: the check cannot fail"
    );
}
