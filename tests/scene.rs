//! Scene files: the commented default equals the Rust defaults, partial files, and errors
//! that name the field and the allowed range.

use furprt::scene::{CoverageMode, Scene, Skin, DEFAULT_SCENE_TOML};
use furprt::Error;

fn err(text: &str) -> String {
    match Scene::from_toml(text, "test.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn embedded_default_equals_rust_defaults_and_the_paper() {
    let s = Scene::from_toml(DEFAULT_SCENE_TOML, "<default>").unwrap();
    assert_eq!(s, Scene::default());
    // The paper's test volume: a 64×64 tile, 32 shells, 5 bands (25 functions), two coats.
    assert_eq!(
        (s.volume.width, s.volume.height, s.volume.shells),
        (64, 64, 32)
    );
    assert_eq!(s.bake.bands, 5);
    assert_eq!(s.num_coeffs(), 25);
    assert_eq!(s.layers.len(), 2);
    assert_eq!(s.layers[0].name, "undercoat");
    assert_eq!(s.layers[1].name, "overcoat");
    // Undercoat: thinner and shorter than the overcoat.
    assert!(s.layers[0].base_width[1] < s.layers[1].base_width[0]);
    assert!(s.layers[0].length[1] < s.layers[1].length[1]);
}

#[test]
fn every_default_field_has_a_comment() {
    let lines: Vec<&str> = DEFAULT_SCENE_TOML.lines().collect();
    let mut in_second_layer = false;
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t == "[[layers]]" && lines[..i].iter().any(|p| p.trim() == "[[layers]]") {
            in_second_layer = true; // the second layer repeats fields documented above
        }
        if t.is_empty() || t.starts_with('#') || t.starts_with('[') || in_second_layer {
            continue;
        }
        assert!(
            lines[i - 1].trim().starts_with('#'),
            "line {}: `{t}` has no comment above it",
            i + 1
        );
    }
    // And every field of the resolved scene appears in the default text.
    let full = Scene::default().to_toml();
    for l in full.lines() {
        if let Some((key, _)) = l.split_once('=') {
            let key = key.trim();
            assert!(
                DEFAULT_SCENE_TOML.contains(&format!("{key} =")),
                "`{key}` missing from default.toml"
            );
        }
    }
}

#[test]
fn partial_scene_changes_only_what_it_names() {
    let s = Scene::from_toml(
        "[volume]\nwidth = 16\n[bake]\nskin = \"transparent\"\n",
        "p.toml",
    )
    .unwrap();
    let mut want = Scene::default();
    want.volume.width = 16;
    want.bake.skin = Skin::Transparent;
    assert_eq!(s, want);
    let s = Scene::from_toml("[[layers]]\nname = \"only\"\ncount = 5\n", "p.toml").unwrap();
    assert_eq!(
        s.layers.len(),
        1,
        "an array of layers replaces the default list"
    );
    assert_eq!(s.layers[0].count, 5);
    assert_eq!(
        s.layers[0].base_width,
        Scene::default().layers[0].base_width
    );
    assert_eq!(
        Scene::from_toml("", "empty.toml").unwrap(),
        Scene::default()
    );
    let s = Scene::from_toml("[volume]\ncoverage = \"approximate\"\n", "p.toml").unwrap();
    assert_eq!(s.volume.coverage, CoverageMode::Approximate);
}

#[test]
fn round_trips_through_its_own_toml() {
    let mut s = Scene {
        seed: 99,
        ..Scene::default()
    };
    s.volume.texel_size = 0.25;
    let back = Scene::from_toml(&s.to_toml(), "rt.toml").unwrap();
    assert_eq!(back, s);
}

#[test]
fn unknown_fields_are_named_with_the_allowed_keys() {
    let e = err("[volume]\nwidht = 3\n");
    assert!(e.contains("test.toml:2:"), "{e}");
    assert!(e.contains("volume.widht"), "{e}");
    assert!(
        e.contains("unknown field `widht`") && e.contains("`width`"),
        "{e}"
    );
    let e = err("colour = 1\n");
    assert!(e.contains("colour"), "{e}");
    let e = err("[[layers]]\nname = \"a\"\ncurl = 1.0\n");
    assert!(e.contains("layers.curl") && e.contains("curvature"), "{e}");
}

#[test]
fn wrong_types_name_the_field() {
    let e = err("[volume]\nwidth = \"wide\"\n");
    assert!(
        e.contains("volume.width") && e.contains("invalid type"),
        "{e}"
    );
    let e = err("[bake]\nskin = \"glass\"\n");
    assert!(
        e.contains("bake.skin") && e.contains("opaque") && e.contains("transparent"),
        "{e}"
    );
    let e = err("[volume]\nwidth = -3\n");
    assert!(e.contains("volume.width"), "{e}");
    let e = err("this is not toml");
    assert!(e.starts_with("test.toml:1:"), "{e}");
    assert!(!e.contains('\n'), "one line: {e}");
}

#[test]
fn out_of_range_values_name_the_field_value_and_range() {
    let cases = [
        ("[volume]\nwidth = 0\n", "volume.width = 0", "1 ..= 4096"),
        (
            "[volume]\nshells = 100000\n",
            "volume.shells = 100000",
            "1 ..= 1024",
        ),
        (
            "[volume]\ntexel_size = nan\n",
            "volume.texel_size = NaN",
            "> 0",
        ),
        (
            "[volume]\nshell_spacing = -1.0\n",
            "volume.shell_spacing = -1",
            "> 0",
        ),
        ("[bake]\nbands = 0\n", "bake.bands = 0", "1 ..= 16"),
        (
            "[bake]\ndirections = 1002\n",
            "bake.directions = 1002",
            "multiple of 4",
        ),
        (
            "[bake]\nabsorption = inf\n",
            "bake.absorption = inf",
            "finite",
        ),
        (
            "[bake]\nmax_ray_length = 0.0\n",
            "bake.max_ray_length = 0",
            "> 0",
        ),
        (
            "[bake]\nsweep_budget = 0.5\n",
            "bake.sweep_budget = 0.5",
            "1 ..= 1024",
        ),
        (
            "[bake]\nsnap_deg = 11.0\n",
            "bake.snap_deg = 11",
            "0 ..= 10",
        ),
        (
            "[environment]\nintensity = -1.0\n",
            "environment.intensity = -1",
            "0 ..= ",
        ),
        (
            "[[layers]]\ncount = 1000000000\n",
            "layers[0].count = 1000000000",
            "0 ..= 10000000",
        ),
        (
            "[[layers]]\nbase_width = [0.5, 0.2]\n",
            "layers[0].base_width = [0.5, 0.2]",
            "min <= max",
        ),
        (
            "[[layers]]\nlength = [0.1, 1.5]\n",
            "layers[0].length",
            "<= 1",
        ),
        (
            "[[layers]]\ntip_width = 2.0\n",
            "layers[0].tip_width = 2",
            "0 ..= 1",
        ),
        (
            "[volume]\ncoverage = \"approximate\"\n[[layers]]\nbase_width = [0.5, 1.5]\n",
            "layers[0].base_width",
            "limited to 1 texel",
        ),
        (
            "[volume]\nwidth = 4096\nheight = 4096\nshells = 1024\n",
            "volume.width * volume.height * volume.shells",
            "voxels",
        ),
    ];
    for (text, field, allowed) in cases {
        let e = err(text);
        assert!(e.contains(field) && e.contains(allowed), "{text:?}: {e}");
        assert!(e.starts_with("test.toml: "), "{e}");
    }
    // The error is a typed variant, not only a string.
    match Scene::from_toml("[volume]\nwidth = 0\n", "x") {
        Err(Error::SceneField { field, .. }) => assert_eq!(field, "volume.width"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn loading_a_directory_or_missing_file_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let e = Scene::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("directory"), "{e}");
    let e = Scene::load(&dir.path().join("missing.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.toml"), "{e}");
}

/// The scenes the docs' pictures name (`docs/*.toml`) parse and pass the range checks.
#[test]
fn every_docs_scene_parses() {
    let docs = concat!(env!("CARGO_MANIFEST_DIR"), "/docs");
    let mut n = 0;
    for entry in std::fs::read_dir(docs).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let name = path.display().to_string();
            furprt::Scene::from_toml(&text, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
            n += 1;
        }
    }
    assert!(n >= 3, "{n} scenes in docs/");
}

/// `[mesh.dynamics]` values out of range, each one line naming the field; the patch refuses
/// fur that moves.
#[test]
fn bad_dynamics_name_the_field() {
    for (table, field) in [
        ("stiffness = 0.0", "mesh.dynamics.stiffness"),
        ("damping = -1.0", "mesh.dynamics.damping"),
        ("exponent = 0.1", "mesh.dynamics.exponent"),
        ("max_bend = 5.0", "mesh.dynamics.max_bend"),
        ("gravity = [0.0, 0.0, nan]", "mesh.dynamics.gravity[2]"),
        ("wind = [2e6, 0.0, 0.0]", "mesh.dynamics.wind[0]"),
        ("turbulence = 9.0", "mesh.dynamics.turbulence"),
        ("gust_length = 0.0", "mesh.dynamics.gust_length"),
        ("teleport = 0.0", "mesh.dynamics.teleport"),
    ] {
        let e = err(&format!(
            "[mesh]\nkind = \"torus\"\n[mesh.dynamics]\n{table}\n"
        ));
        assert!(e.contains(field), "{table}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let e = err("[mesh.dynamics]\nenabled = true\n");
    assert!(e.contains("mesh.dynamics.enabled"), "{e}");
    let s = Scene::from_toml(
        "[mesh]\nkind = \"torus\"\n[mesh.dynamics]\nenabled = true\n",
        "ok",
    )
    .unwrap();
    assert!(s.mesh.dynamics.enabled);
}
