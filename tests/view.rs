//! `furprt view` under Xvfb on the machine's Vulkan device (lavapipe in CI), validation on:
//! its last frame against `furprt render` of the same scene, size and camera (the golden
//! tolerance), on the patch and a mesh, at fewer and more bands than the bake's; a scripted
//! resize; and the one-line error without a display. The viewer itself fails (non-zero exit)
//! on any validation message or allocation left at exit.

mod common;

use std::path::Path;
use std::process::Output;

use common::golden::{difference, within_tolerance};
use common::xvfb::Xvfb;

const SCENE: &str = "[volume]\nwidth = 16\nheight = 16\nshells = 8\n\
[bake]\nbands = 3\ndirections = 64\n\
[render]\nwidth = 160\nheight = 120\nrepeat = 6.0\n\
[camera]\nposition = [0.0, -40.0, 30.0]\ntarget = [0.0, 0.0, 0.0]\n\
[[layers]]\ncount = 200\nbase_width = [0.5, 1.5]\nlength = [0.5, 1.0]\n";

/// A folder with `scene.toml` (bands as given) and its own bake cache.
fn scene_dir(bands: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let text = SCENE.replace("bands = 3", &format!("bands = {bands}"));
    std::fs::write(dir.path().join("scene.toml"), text).unwrap();
    dir
}

fn furprt(dir: &Path, display: Option<&str>, args: &[&str]) -> Output {
    common::furprt_command(dir, args, display).output().unwrap()
}

fn ok(out: &Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{what} failed:\n{err}");
    assert!(!err.contains("validation"), "{what}:\n{err}");
    err
}

/// `view` for 20 frames and `render` of `render_dir`'s scene with the same flags: the viewer's
/// JSON accounts for every frame and its last frame is the render's, to the golden tolerance.
fn view_matches_render(view_dir: &Path, render_dir: &Path, view_flags: &[&str], flags: &[&str]) {
    let x = Xvfb::start();
    let mut args = vec![
        "view",
        "scene.toml",
        "--frames",
        "20",
        "--screenshot",
        "view.png",
        "--json",
        "--validate",
    ];
    args.extend(view_flags);
    args.extend(flags);
    let out = furprt(view_dir, Some(&x.display), &args);
    ok(&out, "view");
    // The viewer keeps the CLI's pipeline cache file in the cache folder.
    let cache = view_dir.join("cache").join("pipelines.bin");
    assert!(
        std::fs::metadata(&cache).is_ok_and(|m| m.len() >= 32),
        "{}",
        cache.display()
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["frames"], 20);
    assert_eq!(report["extent"], serde_json::json!([160, 120]));
    let gpu = report["gpu_ms"].as_array().unwrap();
    assert_eq!(gpu.len(), 20, "a GPU time per frame");
    assert!(gpu.iter().all(|v| v.as_f64().is_some_and(|t| t > 0.0)));
    assert_eq!(report["present_ms"].as_array().unwrap().len(), 19);

    let mut args = vec!["render", "scene.toml", "-o", "render.png", "--validate"];
    args.extend(flags);
    ok(&furprt(render_dir, None, &args), "render");
    let v = image::open(view_dir.join("view.png")).unwrap().to_rgb8();
    let r = image::open(render_dir.join("render.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(v.dimensions(), r.dimensions());
    let (mean, frac, _) = difference(&v, &r);
    eprintln!(
        "view vs render {flags:?}: mean {mean:.3}, {:.3} % over 8",
        100.0 * frac
    );
    assert!(within_tolerance(mean, frac), "mean {mean}, {frac} over 8");
    // The check can fail: the render of another light differs beyond the tolerance.
    let mut args = vec![
        "render",
        "scene.toml",
        "-o",
        "turned.png",
        "--light-angle",
        "150",
    ];
    args.extend(flags);
    ok(&furprt(render_dir, None, &args), "render turned");
    let t = image::open(render_dir.join("turned.png"))
        .unwrap()
        .to_rgb8();
    let (mean, frac, _) = difference(&v, &t);
    assert!(
        !within_tolerance(mean, frac),
        "a turned light passes: {mean} {frac}"
    );
}

#[test]
fn the_patch_in_the_window_is_the_rendered_patch() {
    let d = scene_dir(3);
    view_matches_render(d.path(), d.path(), &[], &[]);
}

#[test]
fn the_torus_in_the_window_is_the_rendered_torus() {
    let d = scene_dir(3);
    view_matches_render(
        d.path(),
        d.path(),
        &[],
        &["--mesh", "default", "--mode", "fragment"],
    );
}

/// `--reverse-z` and `--msaa 4`: with reverse-Z alone the window shows what `furprt render`
/// draws with forward depth; with both, it draws into a 4× multisampled target it resolves
/// before the tone map and shows what `furprt render --reverse-z --msaa 4` (the Offscreen's
/// own resolve) draws; each to the golden tolerance. (Against the one-sample render the
/// antialiased edges differ beyond it: mean 0.23, 0.8 % of pixels over 8.)
#[test]
fn reverse_z_and_msaa_in_the_window_draw_the_rendered_patch() {
    let d = scene_dir(3);
    view_matches_render(d.path(), d.path(), &["--reverse-z"], &[]);
    view_matches_render(d.path(), d.path(), &[], &["--reverse-z", "--msaa", "4"]);
}

/// A scene with `[compress]`: the window draws the compressed transfer as `furprt render` does,
/// in fragment mode (four texels lit per fragment) and texture mode.
#[test]
fn a_compressed_transfer_in_the_window_is_the_rendered_one() {
    let d = scene_dir(3);
    let path = d.path().join("scene.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = format!("{text}[compress]\nmethod = \"cpca\"\nclusters = 4\nweights = 3\n");
    std::fs::write(&path, text).unwrap();
    for mode in ["fragment", "texture"] {
        view_matches_render(d.path(), d.path(), &[], &["--mode", mode]);
    }
}

/// A scene with per-shell band counts (`[compress] shell_tolerance`): the window draws them as
/// `furprt render` does, in fragment mode (runs of equal layer counts) and texture mode.
#[test]
fn per_shell_bands_in_the_window_are_the_rendered_ones() {
    let d = scene_dir(3);
    let path = d.path().join("scene.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = format!("{text}[compress]\nshell_tolerance = 0.3\n");
    std::fs::write(&path, text).unwrap();
    for mode in ["fragment", "texture"] {
        view_matches_render(d.path(), d.path(), &[], &["--mode", mode]);
    }
    // The check can fail: the plain transfer renders beyond the tolerance from the per-shell
    // one (the last render, texture mode).
    let plain = scene_dir(3);
    let args = [
        "render",
        "scene.toml",
        "-o",
        "render.png",
        "--mode",
        "texture",
    ];
    ok(&furprt(plain.path(), None, &args), "plain render");
    let open = |p: &Path| image::open(p.join("render.png")).unwrap().to_rgb8();
    let (mean, frac, _) = difference(&open(d.path()), &open(plain.path()));
    eprintln!(
        "per-shell against plain: mean {mean:.3}, {:.3} % over 8",
        100.0 * frac
    );
    assert!(!within_tolerance(mean, frac), "mean {mean}, {frac} over 8");
}

/// Fewer bands than the bake's are its first bands; more bake again: both render as a scene
/// baked at that band count.
#[test]
fn fewer_and_more_bands_than_the_bake_render_as_a_bake_at_that_count() {
    let view = scene_dir(3);
    for b in [2, 4] {
        let render = scene_dir(b);
        let arg = b.to_string();
        view_matches_render(view.path(), render.path(), &["--bands", &arg], &[]);
    }
}

#[test]
fn a_resize_recreates_the_swapchain_silently() {
    let d = scene_dir(3);
    let x = Xvfb::start();
    let out = furprt(
        d.path(),
        Some(&x.display),
        &[
            "view",
            "scene.toml",
            "--frames",
            "16",
            "--resize-at",
            "4:200x150",
            "--screenshot",
            "after.png",
            "--json",
            "--validate",
        ],
    );
    ok(&out, "view with a resize");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        report["swapchain_recreations"].as_u64().unwrap() >= 1,
        "{report}"
    );
    assert_eq!(report["extent"], serde_json::json!([200, 150]));
    let shot = image::open(d.path().join("after.png")).unwrap();
    assert_eq!((shot.width(), shot.height()), (200, 150));
}

#[test]
fn without_a_display_the_viewer_says_so_in_one_line() {
    let d = scene_dir(3);
    let out = furprt(d.path(), None, &["view", "scene.toml", "--frames", "1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("DISPLAY") && err.contains("Xvfb"), "{err}");
}

/// Scripted keys: R (the same file: no bake), G twice (patch → plane → torus) and M (texture →
/// floor). The last frame is then `furprt render --mesh default --mode floor`, and neither the
/// torus in texture mode nor the patch it started on.
#[test]
fn scripted_keys_switch_the_surface_and_modes_and_reload_without_a_bake() {
    let d = scene_dir(3);
    let x = Xvfb::start();
    let out = furprt(
        d.path(),
        Some(&x.display),
        &[
            "view",
            "scene.toml",
            "--frames",
            "12",
            "--keys",
            "2:r,3:g,4:g,5:m",
            "--screenshot",
            "keys.png",
            "--validate",
        ],
    );
    let err = ok(&out, "view with keys");
    assert!(err.contains("the bake's inputs are unchanged"), "{err}");
    assert_eq!(
        err.matches("gpu bake").count(),
        1,
        "one bake, at the start:\n{err}"
    );
    let args = [
        "render",
        "scene.toml",
        "--mesh",
        "default",
        "--mode",
        "floor",
        "-o",
        "torus.png",
        "--validate",
    ];
    ok(&furprt(d.path(), None, &args), "render torus");
    let v = image::open(d.path().join("keys.png")).unwrap().to_rgb8();
    let r = image::open(d.path().join("torus.png")).unwrap().to_rgb8();
    let (mean, frac, _) = difference(&v, &r);
    assert!(within_tolerance(mean, frac), "mean {mean}, {frac} over 8");
    for (name, args) in [
        ("patch", &["render", "scene.toml", "-o", "other.png"][..]),
        (
            "textured torus",
            &[
                "render",
                "scene.toml",
                "--mesh",
                "default",
                "-o",
                "other.png",
            ][..],
        ),
    ] {
        ok(&furprt(d.path(), None, args), name);
        let p = image::open(d.path().join("other.png")).unwrap().to_rgb8();
        let (m, f, _) = difference(&v, &p);
        eprintln!("keys: floor torus {mean:.3}, {name} {m:.3}");
        assert!(!within_tolerance(m, f), "the {name} passes: {m}");
    }
}

/// The light keys: six presses of ↑ turn the light by −30° about x, which is `furprt render
/// --light-angle -30`; the unturned render differs.
#[test]
fn the_arrow_keys_turn_the_light_as_light_angle_does() {
    let d = scene_dir(3);
    let x = Xvfb::start();
    let keys = "1:up,2:up,3:up,4:up,5:up,6:up";
    let args = [
        "view",
        "scene.toml",
        "--frames",
        "8",
        "--keys",
        keys,
        "--screenshot",
        "up.png",
        "--validate",
    ];
    ok(
        &furprt(d.path(), Some(&x.display), &args),
        "view with the light keys",
    );
    let flag = "--light-angle";
    matches_renders(d.path(), "up.png", flag, &[("-30", true), ("0", false)]);
}

/// The viewer's screenshot `shot` in `dir` against `furprt render` with `flag` set to each of
/// `values`: within the golden tolerance exactly where `same` says.
fn matches_renders(dir: &Path, shot: &str, flag: &str, values: &[(&str, bool)]) {
    let v = image::open(dir.join(shot)).unwrap().to_rgb8();
    for &(value, same) in values {
        let args = ["render", "scene.toml", "-o", "r.png", flag, value];
        ok(&furprt(dir, None, &args), "render");
        let r = image::open(dir.join("r.png")).unwrap().to_rgb8();
        let (m, f, _) = difference(&v, &r);
        eprintln!("{shot} vs render {flag} {value}: mean {m:.3}");
        assert_eq!(within_tolerance(m, f), same, "{flag} {value}: {m} {f}");
    }
}

/// `--orbit 90`: the second frame's camera has turned 90° about the target (z up), from
/// (0, −40, 30) to (40, 0, 30), as `furprt render --camera-position 40,0,30` draws it.
#[test]
fn orbit_turns_the_camera_about_its_target() {
    let d = scene_dir(3);
    let x = Xvfb::start();
    let args = [
        "view",
        "scene.toml",
        "--frames",
        "2",
        "--orbit",
        "90",
        "--screenshot",
        "o.png",
        "--validate",
    ];
    ok(&furprt(d.path(), Some(&x.display), &args), "view --orbit");
    let flag = "--camera-position";
    matches_renders(
        d.path(),
        "o.png",
        flag,
        &[("40,0,30", true), ("0,-40,30", false)],
    );
}

/// The L key: three presses (the scene's rule → 0 → 1 → 2) draw level 2, as `furprt render
/// --lod 2` does, and not level 0.
#[test]
fn the_l_key_steps_through_the_levels_of_detail() {
    let d = scene_dir(3);
    let x = Xvfb::start();
    let args = [
        "view",
        "scene.toml",
        "--frames",
        "6",
        "--keys",
        "1:l,2:l,3:l",
        "--screenshot",
        "lod.png",
        "--validate",
    ];
    ok(&furprt(d.path(), Some(&x.display), &args), "view with L");
    matches_renders(d.path(), "lod.png", "--lod", &[("2", true), ("0", false)]);
}

/// D switches the fur's dynamics on: after it the viewer's torus hangs under the scene's
/// sideways gravity as `furprt render --dynamics on` draws it, and not as straight fur.
#[test]
fn d_switches_fur_dynamics_on() {
    let d = scene_dir(3);
    let text = std::fs::read_to_string(d.path().join("scene.toml")).unwrap();
    let pulled = format!("{text}[mesh.dynamics]\ngravity = [40.0, 0.0, -20.0]\n");
    std::fs::write(d.path().join("scene.toml"), pulled).unwrap();
    let x = Xvfb::start();
    let args = [
        "view",
        "scene.toml",
        "--mesh",
        "default",
        "--frames",
        "5",
        "--step",
        "0.02",
        "--keys",
        "2:d",
        "--screenshot",
        "d.png",
        "--validate",
    ];
    let err = ok(&furprt(d.path(), Some(&x.display), &args), "view with D");
    assert!(err.contains("fur dynamics on"), "{err}");
    let v = image::open(d.path().join("d.png")).unwrap().to_rgb8();
    for (value, same) in [("on", true), ("off", false)] {
        let args = [
            "render",
            "scene.toml",
            "--mesh",
            "default",
            "--dynamics",
            value,
            "-o",
            "r.png",
        ];
        ok(&furprt(d.path(), None, &args), "render");
        let r = image::open(d.path().join("r.png")).unwrap().to_rgb8();
        let (m, f, _) = difference(&v, &r);
        eprintln!("d.png vs render --dynamics {value}: mean {m:.3}, {f:.4} over 8");
        assert_eq!(within_tolerance(m, f), same, "--dynamics {value}: {m} {f}");
    }
}
