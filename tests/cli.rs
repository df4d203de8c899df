//! The `furprt` binary end to end: scene printing, the EXR bake and the contact sheet.

use std::path::Path;
use std::process::Command;

use furprt::bake::{bake_cpu, BakeDesc};
use furprt::fur::DensityVolume;
use furprt::output::exr::read_bake;
use furprt::scene::{Scene, DEFAULT_SCENE_TOML};

fn furprt(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_furprt"))
        .args(args)
        .output()
        .unwrap()
}

const SMALL: &str = "[volume]\nwidth = 12\nheight = 9\nshells = 5\nshell_spacing = 0.5\n\
[bake]\nbands = 3\ndirections = 64\n\
[[layers]]\ncount = 60\nbase_width = [0.5, 1.5]\nlength = [0.5, 1.0]\n";

fn write_small(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("small.toml");
    std::fs::write(&p, SMALL).unwrap();
    p
}

/// `furprt bake SCENE --device cpu -o EXR`, which must succeed.
fn bake_cpu_to(scene: &Path, exr: &Path) {
    let out = furprt(&[
        "bake",
        scene.to_str().unwrap(),
        "--device",
        "cpu",
        "-o",
        exr.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn scene_print_default_is_the_commented_default() {
    let out = furprt(&["scene", "--print-default"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text, DEFAULT_SCENE_TOML);
    assert_eq!(Scene::from_toml(&text, "stdout").unwrap(), Scene::default());
}

#[test]
fn bake_writes_one_exr_layer_per_shell_matching_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = write_small(dir.path());
    let exr = dir.path().join("bake.exr");
    bake_cpu_to(&scene_path, &exr);
    let file = read_bake(&exr).unwrap();
    assert_eq!((file.width, file.height), (12, 9));
    assert_eq!(file.shells.len(), 5);
    let scene = Scene::from_toml(SMALL, "small").unwrap();
    let vol = DensityVolume::from_scene(&scene);
    let t = bake_cpu(&vol, &BakeDesc::from_scene(&scene).unwrap(), &|_| {}).unwrap();
    for (s, (name, density, coeffs)) in file.shells.iter().enumerate() {
        assert_eq!(name, &format!("shell{s:02}"));
        assert_eq!(density.as_slice(), vol.shell(s));
        assert_eq!(coeffs.len(), 9);
        for (i, c) in coeffs.iter().enumerate() {
            for (p, v) in c.iter().enumerate() {
                assert_eq!(*v, t.data[(s * 108 + p) * 9 + i] as f32);
            }
        }
    }
    // No temporary files are left beside the output.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn sheet_writes_a_png_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = write_small(dir.path());
    let png = dir.path().join("sheet.png");
    let out = furprt(&[
        "sheet",
        scene_path.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--scale",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap().to_rgb8();
    // 4 pairs per row, 2 rows for 5 shells; tiles of 12×9 with 4-pixel gaps.
    assert_eq!(img.height(), 2 * (9 + 4) + 4);
    assert!(img.width() > 4 * 24);
}

/// The stderr of a run that failed with exit code 1 and one line of error.
fn one_line_error(out: std::process::Output) -> String {
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    err
}

/// A failed command's error, one line after any progress lines (`bake: …`).
fn error_after_progress(out: std::process::Output) -> String {
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("furprt:")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert_eq!(err.lines().last(), errors.first().copied(), "{err}");
    errors[0].to_string()
}

#[test]
fn errors_are_one_line_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[volume]\nshells = 0\n").unwrap();
    let exr = dir.path().join("x.exr");
    let err = one_line_error(furprt(&[
        "bake",
        bad.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
    ]));
    assert!(
        err.contains("volume.shells = 0") && err.contains("1 ..= 1024"),
        "{err}"
    );
    assert!(!exr.exists());
    // Output path that is a directory.
    let scene_path = write_small(dir.path());
    let out = furprt(&[
        "bake",
        scene_path.to_str().unwrap(),
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a directory"));
}

#[test]
fn accuracy_refuses_an_unknown_window_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("acc");
    let err = one_line_error(furprt(&[
        "accuracy",
        "-o",
        out_dir.to_str().unwrap(),
        "--windows",
        "none,lanczos",
    ]));
    assert!(
        err.contains("\"lanczos\"") && err.contains("none, hanning"),
        "{err}"
    );
    assert!(!out_dir.exists());
}

#[test]
fn coverage_error_reports_the_approximations() {
    let out = furprt(&["coverage-error", "--steps", "100"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("eq. 1 chord") && text.contains("eq. 2 wedge"),
        "{text}"
    );
}

fn furprt_env(args: &[&str], cache: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_furprt"))
        .args(args)
        .env("FURPRT_CACHE", cache)
        .output()
        .unwrap()
}

/// `render` writes PNG and EXR, validation-clean, and the second render reads the bake cache.
#[test]
fn render_writes_png_and_exr_and_uses_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let png = dir.path().join("r.png");
    let args = |out: &Path| {
        vec![
            "render".to_string(),
            scene.display().to_string(),
            "-o".into(),
            out.display().to_string(),
            "--width".into(),
            "64".into(),
            "--height".into(),
            "48".into(),
            "--validate".into(),
        ]
    };
    let a: Vec<String> = args(&png);
    let out = furprt_env(&a.iter().map(String::as_str).collect::<Vec<_>>(), &cache);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("gpu bake"));
    assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (64, 48));
    let exr = dir.path().join("r.exr");
    let a: Vec<String> = args(&exr);
    let out = furprt_env(&a.iter().map(String::as_str).collect::<Vec<_>>(), &cache);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("from the cache"));
    let img = furprt::light::Probe::load(&exr).unwrap();
    assert_eq!((img.width, img.height), (64, 48));
}

/// `bench --json` prints one object with the documented fields; with `--bake-rounds 3` each
/// method's time is the median of its three rounds, and each round's ratio is its own.
#[test]
fn bench_json_has_the_documented_fields() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let out = furprt_env(
        &[
            "bench",
            scene.to_str().unwrap(),
            "--json",
            "--frames",
            "3",
            "--width",
            "64",
            "--height",
            "48",
            "--bake-rounds",
            "3",
            "--validate",
        ],
        &dir.path().join("cache"),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["device"].is_string() && v["scene"].is_string());
    assert_eq!(v["bake"]["rounds"], 3);
    let rounds = |k: &str| -> Vec<f64> {
        v["bake"][k]
            .as_array()
            .unwrap_or_else(|| panic!("bake.{k}"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (naive, sweep, ratio) = (
        rounds("naive_ms_rounds"),
        rounds("sweep_ms_rounds"),
        rounds("sweep_speedup_rounds"),
    );
    assert!(naive.len() == 3 && sweep.len() == 3 && ratio.len() == 3);
    for i in 0..3 {
        assert!((ratio[i] - naive[i] / sweep[i]).abs() < 1e-9 * ratio[i]);
    }
    let middle = |mut r: Vec<f64>| {
        r.sort_by(f64::total_cmp);
        r[1]
    };
    assert_eq!(v["bake"]["naive_ms"].as_f64().unwrap(), middle(naive));
    assert_eq!(v["bake"]["sweep_ms"].as_f64().unwrap(), middle(sweep));
    assert_eq!(v["bake"]["method"], "sweep"); // the default
    assert_eq!(v["bake"]["ms"], v["bake"]["sweep_ms"]);
    assert!(v["bake"]["sweep_steep"].as_f64().unwrap() > 0.0);
    for k in [
        "ms",
        "cpu_ms",
        "naive_ms",
        "sweep_ms",
        "sweep_speedup",
        "sweep_budget",
    ] {
        assert!(v["bake"][k].as_f64().unwrap() > 0.0, "bake.{k}");
    }
    assert!(v["bake"]["data_mib"].as_f64().unwrap() > 0.0);
    // Linux has /proc/self/status: every bake's peak memory is reported (≥ 0 MiB above before).
    for k in ["peak_rss_mib", "naive_peak_rss_mib", "sweep_peak_rss_mib"] {
        assert!(v["bake"][k].as_f64().unwrap() >= 0.0, "bake.{k}");
    }
    assert_eq!(v["bake"]["voxels"], 12 * 9 * 5);
    assert_eq!(v["bake"]["directions"], 64);
    assert_eq!(v["bake"]["coefficients"], 9);
    assert_eq!(v["render"]["width"], 64);
    assert_eq!(v["render"]["height"], 48);
    assert_eq!(v["render"]["shells"], 5);
    // The host conventions' frames against one sample, in the same run.
    let t = &v["render"]["target_frame_ms"];
    for k in [
        "one_sample",
        "reverse_z",
        "msaa4",
        "msaa4_alpha_to_coverage",
    ] {
        assert!(t[k]["ms"].as_f64().unwrap() > 0.0, "target_frame_ms.{k}");
    }
    assert_eq!(t["one_sample"]["over_one_sample"], 1.0);
    // The start, cold and with a warm pipeline cache, in the same run.
    let s = &v["render"]["start_ms"];
    let (cold, warm) = (s["cold"].as_f64().unwrap(), s["warm"].as_f64().unwrap());
    assert!(cold > 0.0 && warm > 0.0);
    assert!((s["warm_over_cold"].as_f64().unwrap() - warm / cold).abs() < 1e-9 * warm / cold);
    assert!(s["cache_bytes"].as_u64().unwrap() >= 32);
    // The compressed transfer against the plain one, in the same run.
    let c = &v["render"]["compressed_frame_ms"];
    assert_eq!(c["plain"]["bands"], 3);
    assert_eq!(c["cpca"]["values_per_voxel"], 25);
    let (plain, cpca) = (
        c["plain"]["ms"].as_f64().unwrap(),
        c["cpca"]["ms"].as_f64().unwrap(),
    );
    assert!(plain > 0.0 && cpca > 0.0);
    assert!((c["cpca_over_plain"].as_f64().unwrap() - cpca / plain).abs() < 1e-9 * cpca / plain);
    let (plain_f, cpca_f) = (
        c["plain"]["fragment_ms"].as_f64().unwrap(),
        c["cpca"]["fragment_ms"].as_f64().unwrap(),
    );
    assert!(plain_f > 0.0 && cpca_f > 0.0);
    let ratio = c["fragment_cpca_over_plain"].as_f64().unwrap();
    assert!((ratio - cpca_f / plain_f).abs() < 1e-9 * ratio);
    let ms = |k: &str| v["render"]["frame_ms"][k].as_f64().unwrap();
    let p1 = v["render"]["frame_ratios"]["texture_over_floor"]
        .as_f64()
        .unwrap();
    assert!((p1 - ms("texture") / ms("floor")).abs() < 1e-9 * p1, "{p1}");
    let f = v["render"]["frame_ratios"]["fragment_over_texture"]
        .as_f64()
        .unwrap();
    assert!((f - ms("fragment") / ms("texture")).abs() < 1e-9 * f, "{f}");
    for k in ["texture", "fragment", "floor"] {
        assert!(
            v["render"]["frame_ms"][k].as_f64().unwrap() > 0.0,
            "frame_ms.{k}"
        );
    }
}

/// `animate` writes a GIF with one frame per step, or numbered PNGs into a folder.
#[test]
fn animate_writes_a_gif_or_a_folder_of_frames() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let gif = dir.path().join("a.gif");
    let common = [
        "--frames",
        "3",
        "--width",
        "40",
        "--height",
        "32",
        "--validate",
    ];
    let mut args = vec![
        "animate",
        scene.to_str().unwrap(),
        "-o",
        gif.to_str().unwrap(),
    ];
    args.extend(common);
    let out = furprt_env(&args, &cache);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    use image::AnimationDecoder;
    assert_eq!(decoder.into_frames().count(), 3);
    let folder = dir.path().join("frames");
    let mut args = vec![
        "animate",
        scene.to_str().unwrap(),
        "-o",
        folder.to_str().unwrap(),
    ];
    args.extend(common);
    let out = furprt_env(&args, &cache);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(folder.join("frame0002.png").exists());
}

/// `furprt bake SCENE --explain -o DIR/s.exr` for the scene `text`; its standard output.
fn bake_explain(dir: &Path, text: &str) -> String {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    let out = furprt(&[
        "bake",
        p.to_str().unwrap(),
        "--explain",
        "-o",
        dir.join("s.exr").to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `bake --explain` names the dropped empty shells.
#[test]
fn bake_explain_names_dropped_shells() {
    let dir = tempfile::tempdir().unwrap();
    let text = bake_explain(
        dir.path(),
        &SMALL.replace("length = [0.5, 1.0]", "length = [0.1, 0.3]"),
    );
    assert!(
        text.contains("hold no hair") && text.contains("not baked, stored or drawn"),
        "{text}"
    );
    let file = read_bake(&dir.path().join("s.exr")).unwrap();
    assert!(file.shells.len() < 5, "{} shells stored", file.shells.len());
}

/// `bake --explain` on a sweep scene lists its strides: every upward direction has one or
/// walks to the top (the steep ones), and the counts add up to them.
#[test]
fn bake_explain_lists_the_sweep_strides() {
    let dir = tempfile::tempdir().unwrap();
    let text = bake_explain(
        dir.path(),
        &SMALL.replace("[bake]\n", "[bake]\nmethod = \"sweep\"\n"),
    );
    let line = text
        .lines()
        .find(|l| l.contains("directions per stride"))
        .unwrap_or_else(|| panic!("{text}"));
    let inner = &line[line.find('{').unwrap() + 1..line.find('}').unwrap()];
    let total: usize = inner
        .split(", ")
        .map(|kv| kv.split(": ").nth(1).unwrap().parse::<usize>().unwrap())
        .sum();
    let dirs: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("explain: opaque skin: the "))
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    // The steep directions walk to the top and read no shell: counted on their own.
    let to_top: usize = line
        .split("; ")
        .find_map(|part| part.split_once(" directions walk to the top"))
        .and_then(|(n, _)| n.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(to_top > 0, "{line}");
    assert_eq!(total + to_top, dirs, "{line}"); // as many upward as downward directions
}

/// `bake --explain` with `bake.snap_deg`: it says how far the directions moved, and more of
/// them read only voxel centres (the sweep is the march along those) than without.
#[test]
fn bake_explain_counts_lattice_directions() {
    let exact = |snap: f64| {
        let dir = tempfile::tempdir().unwrap();
        let text = bake_explain(
            dir.path(),
            &SMALL.replace(
                "[bake]\n",
                &format!("[bake]\nmethod = \"sweep\"\nsweep_budget = 32.0\nsnap_deg = {snap}\n"),
            ),
        );
        assert_eq!(text.contains("onto the lattice, by"), snap > 0.0, "{text}");
        let rest = text
            .lines()
            .find_map(|l| l.strip_prefix("explain: sweep: "))
            .unwrap_or_else(|| panic!("{text}"));
        let mut words = rest.split(' ');
        let n: usize = words.next().unwrap().parse().unwrap();
        assert_eq!(words.next(), Some("of"));
        (n, words.next().unwrap().parse::<usize>().unwrap())
    };
    let (plain, walked) = exact(0.0);
    let (snapped, walked_snapped) = exact(3.0);
    assert_eq!(walked, walked_snapped);
    assert!(snapped > plain, "{snapped} vs {plain} of {walked}");
}

/// `render --mesh` draws the built-in torus and the plane (every mode the mesh renderer has),
/// `animate --turn mesh` turns it, and `bench --mesh` reports `render.mesh` with its fields.
#[test]
fn render_animate_and_bench_draw_fur_on_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let s = scene.to_str().unwrap();
    for (mesh, mode) in [
        ("default", "texture"),
        ("default", "fragment"),
        ("plane", "floor"),
    ] {
        let png = dir.path().join(format!("{mesh}-{mode}.png"));
        let out = furprt_env(
            &[
                "render",
                s,
                "-o",
                png.to_str().unwrap(),
                "--mesh",
                mesh,
                "--mode",
                mode,
                "--width",
                "64",
                "--height",
                "48",
                "--validate",
            ],
            &cache,
        );
        assert!(
            out.status.success(),
            "{mesh} {mode}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (64, 48));
    }
    let folder = dir.path().join("turn");
    let out = furprt_env(
        &[
            "animate",
            s,
            "-o",
            folder.to_str().unwrap(),
            "--mesh",
            "default",
            "--turn",
            "mesh",
            "--frames",
            "3",
            "--width",
            "40",
            "--height",
            "32",
            "--validate",
        ],
        &cache,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (a, b) = (folder.join("frame0000.png"), folder.join("frame0001.png"));
    // A third of a turn (a half turn maps the 16 tiles around the torus onto themselves).
    let same = std::fs::read(a).unwrap() == std::fs::read(b).unwrap();
    assert!(!same, "the mesh turned between the frames");
    let out = furprt_env(
        &[
            "bench",
            s,
            "--json",
            "--frames",
            "1",
            "--width",
            "48",
            "--height",
            "32",
            "--mesh",
            "default",
            "--validate",
        ],
        &cache,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["render"]["mesh"];
    assert_eq!(m["vertices"], 97 * 49);
    assert_eq!(m["bands"], 3);
    for b in ["3", "2", "8"] {
        for k in ["fragment", "texture", "floor"] {
            assert!(
                m["frame_ms_by_bands"][b][k].as_f64().unwrap() > 0.0,
                "{b} bands, {k}"
            );
        }
    }
    assert!(m["rotation_ms"].as_f64().unwrap() > 0.0);
    // The strand highlight off and on, on the patch and the mesh, every mode.
    for surface in ["patch", "mesh"] {
        for k in ["fragment", "texture", "floor"] {
            let r = &v["render"]["specular_frame_ms"][surface][k];
            let (off, on) = (r["off"].as_f64().unwrap(), r["on"].as_f64().unwrap());
            assert!(off > 0.0 && on > 0.0, "{surface} {k}");
            assert!((r["on_over_off"].as_f64().unwrap() - on / off).abs() < 1e-9 * on / off);
        }
    }
    // Present and positive; which of two timings is larger is the bench's to report, not a
    // test's to assert (on a small mesh the two are within the timer's noise).
    assert!(m["rotation_and_atlas_ms"].as_f64().unwrap() > 0.0);
    for k in [
        "texture_over_floor",
        "fragment_over_floor",
        "texture_8_over_2_bands",
        "rotation_share_of_texture_frame",
    ] {
        assert!(m["ratios"][k].as_f64().unwrap() > 0.0, "ratios.{k}");
    }
}

/// `bench --mesh creature --json` adds `render.character`: the skinning pass, the rotation
/// pass and the posed frame, and the skinning's share of the frame as their ratio; a mesh
/// without an animation has none.
#[test]
fn bench_of_the_creature_reports_its_skinning_pass() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let run = |mesh: &str| {
        let out = furprt_env(
            &[
                "bench",
                scene.to_str().unwrap(),
                "--json",
                "--frames",
                "1",
                "--width",
                "48",
                "--height",
                "32",
                "--mesh",
                mesh,
                "--validate",
            ],
            &cache,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let v = run("creature");
    let c = &v["render"]["character"];
    let creature = furprt::mesh::Character::creature().unwrap();
    assert_eq!(c["joints"], 11);
    assert!(c["vertices"].as_u64().unwrap() >= creature.bind.vertex_count() as u64);
    assert_eq!(c["mode"], "texture");
    for k in [
        "skin_ms",
        "rotation_ms",
        "rotation_and_atlas_ms",
        "frame_ms",
        "unskinned_frame_ms",
    ] {
        assert!(c[k].as_f64().unwrap() > 0.0, "character.{k}");
    }
    let share = c["ratios"]["skin_share_of_texture_frame"].as_f64().unwrap();
    let want = c["skin_ms"].as_f64().unwrap() / c["frame_ms"].as_f64().unwrap();
    assert!((share - want).abs() < 1e-9 * want, "{share} against {want}");
    // `render.order_frame_ms`: the three orders, the creature posed on the GPU each frame.
    let o = &v["render"]["order_frame_ms"];
    assert_eq!(o["skinned"], true);
    assert!(o["clusters"].as_u64().unwrap() > 1 && o["slices"] == 4);
    for k in ["shell", "sorted", "exact"] {
        assert!(
            o["frame_ms"][k].as_f64().unwrap() > 0.0,
            "order_frame_ms.{k}"
        );
    }
    let want = o["frame_ms"]["sorted"].as_f64().unwrap() / o["frame_ms"]["shell"].as_f64().unwrap();
    let got = o["ratios"]["sorted_over_shell"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-9 * want, "{got} against {want}");
    // `render.dynamics_ms`: the tips' step timed inside frames with dynamics, alternating
    // with frames without.
    let m = &v["render"]["dynamics_ms"];
    assert_eq!(m["skinned"], true);
    assert_eq!(m["vertices"], c["vertices"]);
    let pass = m["pass_ms"].as_f64().unwrap();
    let off = m["frame_ms"]["off"].as_f64().unwrap();
    assert!(pass > 0.0 && pass < m["frame_ms"]["on"].as_f64().unwrap());
    let share = m["ratios"]["pass_share_of_texture_frame"].as_f64().unwrap();
    assert!((share - pass / off).abs() < 1e-9 * share, "{share}");
    let d = run("default");
    assert!(d["render"]["character"].is_null());
    assert_eq!(d["render"]["order_frame_ms"]["skinned"], false);
    assert_eq!(d["render"]["dynamics_ms"]["skinned"], false);
    assert!(d["render"]["dynamics_ms"]["pass_ms"].as_f64().unwrap() > 0.0);
}

/// `--dynamics on` bends a mesh's fur (the image differs from `off`, the same size); the patch
/// refuses it in one line with no output.
#[test]
fn dynamics_bend_a_mesh_s_fur_and_the_patch_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let render = |mesh: &str, dynamics: &str, out: &Path| {
        let args = [
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--mesh",
            mesh,
            "--dynamics",
            dynamics,
            "--width",
            "64",
            "--height",
            "48",
            "--validate",
        ];
        furprt_env(&args, &cache)
    };
    let mut images = vec![];
    for d in ["off", "on"] {
        let png = dir.path().join(format!("{d}.png"));
        let out = render("creature", d, &png);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        images.push(image::open(&png).unwrap().to_rgb8());
    }
    assert_eq!(images[0].dimensions(), (64, 48));
    assert!(
        images[0] != images[1],
        "gravity did not bend the creature's fur"
    );
    let png = dir.path().join("patch.png");
    let line = one_line_error(render("patch", "on", &png));
    assert!(line.contains("mesh.dynamics.enabled"), "{line}");
    assert!(!png.exists());
}

/// `--order` draws a mesh in each order; the exact order refuses a frame its lists cannot hold
/// and a scene refuses slabs out of range, each in one line with no output.
#[test]
fn render_draws_each_order_and_refuses_what_it_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    // `furprt render SCENE -o OUT --mesh default` at 64 × 48, with `extra`.
    let render = |scene: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--mesh",
            "default",
            "--width",
            "64",
            "--height",
            "48",
        ];
        args.extend_from_slice(extra);
        furprt_env(&args, &cache)
    };
    for order in ["shell", "sorted", "exact"] {
        let png = dir.path().join(format!("{order}.png"));
        let out = render(&scene, &png, &["--order", order, "--validate"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (64, 48));
    }
    let text = std::fs::read_to_string(&scene).unwrap();
    let with = |name: &str, render_table: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, format!("{text}\n[render]\n{render_table}")).unwrap();
        p
    };
    // One list node per pixel cannot hold a torus's shells: the bake's progress line, then the
    // error in one line.
    let png = dir.path().join("tight.png");
    let tight = with("tight.toml", "order = \"exact\"\nexact_fragments = 1\n");
    let line = error_after_progress(render(&tight, &png, &[]));
    assert!(line.contains("render.exact_fragments"), "{line}");
    assert!(!png.exists());
    // The lists are per pixel: a multisampled target is refused, naming the setting.
    let line = error_after_progress(render(&scene, &png, &["--order", "exact", "--msaa", "4"]));
    assert!(
        line.contains("render.order") && line.contains("--msaa 1"),
        "{line}"
    );
    assert!(!png.exists());
    let line = one_line_error(render(&with("bad.toml", "order_slices = 0\n"), &png, &[]));
    assert!(line.contains("render.order_slices"), "{line}");
    assert!(!png.exists());
}

/// Hostile meshes on the command line: a directory, a missing file, a truncated .glb and a
/// turning patch each give one line on stderr, exit 1 and write nothing.
#[test]
fn hostile_meshes_give_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let s = scene.to_str().unwrap();
    let png = dir.path().join("out.png");
    let truncated = dir.path().join("cut.glb");
    std::fs::write(&truncated, b"glTF\x02\x00\x00\x00\xff\x00\x00\x00JSON").unwrap();
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    for (mesh, want) in [
        (sub.to_str().unwrap(), "is a directory"),
        ("missing.glb", "missing.glb"),
        (truncated.to_str().unwrap(), "cut.glb"),
    ] {
        let err = one_line_error(furprt_env(
            &[
                "render",
                s,
                "-o",
                png.to_str().unwrap(),
                "--mesh",
                mesh,
                "--width",
                "32",
                "--height",
                "32",
            ],
            &cache,
        ));
        assert!(err.contains(want), "{mesh}: {err}");
        assert!(!png.exists(), "{mesh}: output left behind");
    }
    let gif = dir.path().join("a.gif");
    let err = one_line_error(furprt_env(
        &[
            "animate",
            s,
            "-o",
            gif.to_str().unwrap(),
            "--turn",
            "mesh",
            "--frames",
            "2",
        ],
        &cache,
    ));
    assert!(err.contains("--turn mesh"), "{err}");
    assert!(!gif.exists());
}

/// `--lod`: a level draws (and differs from every shell), and a level past 3 is one line
/// naming the field and the range, before any work.
#[test]
fn render_takes_a_level_of_detail_and_refuses_one_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let run = |lod: &str, name: &str| {
        let out = dir.path().join(name);
        let args = [
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "48",
            "--lod",
            lod,
            "--validate",
        ];
        (furprt_env(&args, &cache), out)
    };
    let (full, full_png) = run("0", "l0.png");
    let (two, two_png) = run("2", "l2.png");
    for o in [&full, &two] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = image::open(&full_png).unwrap().to_rgb8();
    let b = image::open(&two_png).unwrap().to_rgb8();
    assert_ne!(a.as_raw(), b.as_raw(), "level 2 draws what level 0 does");
    let (bad, png) = run("4", "l4.png");
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("render.lod.level") && err.contains("0 ..= 3"),
        "{err}"
    );
    assert!(!png.exists());
}

/// `--reverse-z --msaa 4` renders close to the forward, one-sample image (its edges
/// antialiased); a sample count the device lacks is one line naming `TargetDesc::samples` and
/// the counts it has, with no image written; `accuracy --compress` with an unknown form is one
/// line before any work.
#[test]
fn render_takes_the_host_conventions_and_refuses_a_sample_count_the_device_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_small(dir.path());
    let cache = dir.path().join("cache");
    let run = |flags: &[&str], name: &str| {
        let out = dir.path().join(name);
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "48",
            "--validate",
        ];
        args.extend(flags);
        (furprt_env(&args, &cache), out)
    };
    let (plain, plain_png) = run(&[], "plain.png");
    let (conv, conv_png) = run(&["--reverse-z", "--msaa", "4"], "conv.png");
    for o in [&plain, &conv] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = image::open(&plain_png).unwrap().to_rgb8();
    let b = image::open(&conv_png).unwrap().to_rgb8();
    let mean = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y) as f64)
        .sum::<f64>()
        / a.as_raw().len() as f64;
    assert!(mean < 2.0, "{mean}");
    let (bad, png) = run(&["--msaa", "64"], "m64.png");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("TargetDesc::samples = 64"), "{err}");
    assert!(!png.exists());
    let out_dir = dir.path().join("acc");
    let err = one_line_error(furprt(&[
        "accuracy",
        scene.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
        "--compress",
        "zip",
    ]));
    assert!(
        err.contains("--compress") && err.contains("none, cpca"),
        "{err}"
    );
    assert!(!out_dir.exists());
}

/// A mesh map that cannot be read is one line naming its path, before any bake.
#[test]
fn a_missing_map_is_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("maps.toml");
    std::fs::write(
        &scene,
        format!("{SMALL}[mesh]\nkind = \"torus\"\nlength_map = \"no-such-map.png\"\n"),
    )
    .unwrap();
    let out_png = dir.path().join("m.png");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "-o",
        out_png.to_str().unwrap(),
    ];
    let out = furprt_env(&args, &dir.path().join("cache"));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("no-such-map.png"), "{err}");
    assert!(!out_png.exists() && !dir.path().join("cache").exists());
}

/// `furprt render` of [`SMALL`] followed by `extra` (written to `dir/NAME.toml`) into
/// `dir/NAME.exr` at 48×40 in `mode`, validation on, the bake cache in `dir/cache`.
fn render_small(
    dir: &Path,
    extra: &str,
    name: &str,
    mode: &str,
) -> (std::process::Output, std::path::PathBuf) {
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, format!("{SMALL}{extra}")).unwrap();
    let exr = dir.join(format!("{name}.exr"));
    // `mode` may carry more flags after the mode's name.
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
        "--mode",
    ];
    args.extend(mode.split_whitespace());
    args.extend(["--width", "48", "--height", "40", "--validate"]);
    (furprt_env(&args, &dir.join("cache")), exr)
}

/// `[compress] method = "cpca"` renders the compressed transfer: a texture-mode image close to
/// the plain one (the same bake, compressed to 4 weights of 9) but not the same; with every
/// weight and one cluster it is the plain image to the f16 target; fragment mode draws what
/// texture mode does; too many weights are refused in one line naming the field.
#[test]
fn render_draws_the_compressed_transfer() {
    let dir = tempfile::tempdir().unwrap();
    let render = |extra: &str, name: &str, mode: &str| render_small(dir.path(), extra, name, mode);
    let image = |p: &Path| furprt::light::Probe::load(p).unwrap().data;
    let (out, plain) = render("", "plain", "texture");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cpca = "[compress]\nmethod = \"cpca\"\nclusters = 4\nweights = 4\n";
    let (out, small) = render(cpca, "cpca", "texture");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("from the cache"));
    let full = "[compress]\nmethod = \"cpca\"\nclusters = 1\nweights = 9\n";
    let (out, lossless) = render(full, "full", "texture");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (p, s, l) = (image(&plain), image(&small), image(&lossless));
    let rel = |a: &[f32], b: &[f32]| {
        let num: f32 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
        (num / b.iter().map(|y| y * y).sum::<f32>()).sqrt()
    };
    println!(
        "4 weights: {:.2e} from the plain image; 9 weights: {:.2e}",
        rel(&s, &p),
        rel(&l, &p)
    );
    assert!(rel(&s, &p) > 0.0 && rel(&s, &p) < 0.1, "{}", rel(&s, &p));
    assert!(rel(&l, &p) < 2e-3, "{}", rel(&l, &p));
    // Fragment mode lights the four texels it blends: the bilinear filter of the lit texels
    // that texture mode samples, to f16 noise. Unfiltered: cluster ids have no mips, so where
    // the image is minified a prefiltered frame's light differs (docs/filtering.md).
    let (out, fragment) = render(cpca, "fragment", "fragment --filter none");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (out, texture) = render(cpca, "texture-none", "texture --filter none");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (f, t) = (image(&fragment), image(&texture));
    println!("fragment against texture mode: {:.2e}", rel(&f, &t));
    assert!(rel(&f, &t) < 5e-3, "{}", rel(&f, &t));
    // More weights than the bands' coefficients: one line naming the field and the range.
    let (out, _) = render(
        "[compress]\nmethod = \"cpca\"\nweights = 10\n",
        "bad",
        "texture",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        err.contains("compress.weights = 10") && err.contains("0 ..= 9"),
        "{err}"
    );
}

/// `[compress] shell_tolerance` renders per-shell band counts: the line on stderr names the
/// stored values, the image is within a few times the tolerance of the plain one and not equal
/// to it, and a tolerance out of range is one line naming the field.
#[test]
fn render_draws_per_shell_band_counts() {
    let dir = tempfile::tempdir().unwrap();
    let render = |extra: &str, name: &str| render_small(dir.path(), extra, name, "texture");
    let image = |p: &Path| furprt::light::Probe::load(p).unwrap().data;
    let (out, plain) = render("", "plain");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (out, per) = render("[compress]\nshell_tolerance = 0.05\n", "per");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("per-shell bands within 0.05"), "{err}");
    let (p, q) = (image(&plain), image(&per));
    let num: f32 = p.iter().zip(&q).map(|(x, y)| (x - y).powi(2)).sum();
    let rel = (num / p.iter().map(|y| y * y).sum::<f32>()).sqrt();
    println!("per-shell bands within 0.05: {rel:.2e} from the plain image");
    assert!(rel > 0.0 && rel < 0.1, "{rel}");
    let (out, _) = render("[compress]\nshell_tolerance = 2.0\n", "bad");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("compress.shell_tolerance"), "{err}");
}

/// A scene with `[compress] method = "cpca"` bakes to the compressed layout: the file holds the
/// library's compression of the same bake (ids exact, weights and table as f32), reads back to
/// the same light to f32 rounding, is the same bytes when written again, and is refused by the
/// plain reader by name.
#[test]
fn bake_with_compression_writes_the_compressed_layout() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{SMALL}[compress]\nmethod = \"cpca\"\nclusters = 3\nweights = 4\n");
    let scene_path = dir.path().join("c.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let paths = [dir.path().join("c0.exr"), dir.path().join("c1.exr")];
    for exr in &paths {
        bake_cpu_to(&scene_path, exr);
    }
    assert!(std::fs::read(&paths[0]).unwrap() == std::fs::read(&paths[1]).unwrap());
    let file = furprt::output::exr::read_compressed(&paths[0]).unwrap();
    let scene = Scene::from_toml(&text, "c").unwrap();
    let vol = DensityVolume::from_scene(&scene);
    let t = bake_cpu(&vol, &BakeDesc::from_scene(&scene).unwrap(), &|_| {}).unwrap();
    let desc = furprt::compress::CpcaDesc::from_scene(&scene).unwrap();
    let c = furprt::compress::compress(&t, &desc).unwrap();
    let back = &file.compressed;
    assert_eq!(
        (back.width, back.height, back.shells, back.bands),
        (12, 9, 5, 3)
    );
    assert_eq!((back.clusters, back.weights), (3, 4));
    assert_eq!(back.ids, c.ids);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
    assert_eq!(f32s(&back.w), f32s(&c.w));
    assert_eq!(f32s(&back.table.data), f32s(&c.table.data));
    for (s, d) in file.density.iter().enumerate() {
        assert_eq!(d.as_slice(), vol.shell(s));
    }
    let e: Vec<f64> = (0..9).map(|i| 1.0 / (1.0 + i as f64)).collect();
    let (a, b) = (back.light(&e), c.light(&e));
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-6 * scale, "{x} vs {y}");
    }
    let err = read_bake(&paths[0]).unwrap_err().to_string();
    assert!(err.contains("read_compressed"), "{err}");
}

/// `furprt --version` names the version and the hash of the shader manifest the build embeds
/// (docs/shaders.md), computed here from the committed manifest.
#[test]
fn version_names_the_shader_manifest() {
    let out = furprt(&["--version"]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/shaders/spv/manifest.tsv"
    ))
    .unwrap()
    .replace("\r\n", "\n");
    let hash = text.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
    });
    assert_eq!(
        String::from_utf8(out.stdout).unwrap().trim(),
        format!(
            "furprt {} (shader manifest {hash:016x})",
            env!("CARGO_PKG_VERSION")
        )
    );
}
