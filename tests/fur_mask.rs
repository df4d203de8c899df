//! Where fur grows on a file (`[mesh] primitives`, `[mesh] mask = "color_0"`), through
//! `furprt render` on a file this test writes: two quads side by side, meshes "Body" (material
//! "Fur") and "Pedestal" (material "Stone"), seen from above. The skin is pure green and the
//! fur's albedo pure red, so an image's green channel is the skin's times the fur's
//! transmittance: bare skin is the skin's colour exactly, an independent answer.

mod common;

use std::path::Path;

use serde_json::{json, Value};

/// The file: each quad four vertices, `colour` (RGBA u8, normalised) per quad if given.
fn two_quads(colour: Option<[[u8; 4]; 2]>, float_red: Option<f32>) -> Vec<u8> {
    let mut bin: Vec<u8> = vec![];
    let mut views = vec![];
    let mut accessors = vec![];
    let mut view = |bin: &mut Vec<u8>, bytes: &[u8]| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let floats = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|f| f.to_le_bytes()).collect() };
    let mut meshes = vec![];
    for (q, (name, material)) in [("Body", 0), ("Pedestal", 1)].into_iter().enumerate() {
        let x0 = if q == 0 { -1.05f32 } else { 0.05 };
        let pos = [
            x0,
            -0.5,
            0.0,
            x0 + 1.0,
            -0.5,
            0.0,
            x0,
            0.5,
            0.0,
            x0 + 1.0,
            0.5,
            0.0,
        ];
        let a = accessors.len();
        let v = view(&mut bin, &floats(&pos));
        accessors.push(
            json!({"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC3",
            "min": [x0, -0.5, 0.0], "max": [x0 + 1.0, 0.5, 0.0]}),
        );
        let v = view(&mut bin, &floats(&[0.0, 0.0, 1.0].repeat(4)));
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC3"}));
        let v = view(&mut bin, &floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0]));
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC2"}));
        let v = view(
            &mut bin,
            &[0u16, 1, 3, 0, 3, 2]
                .iter()
                .flat_map(|i| i.to_le_bytes())
                .collect::<Vec<_>>(),
        );
        accessors
            .push(json!({"bufferView": v, "componentType": 5123, "count": 6, "type": "SCALAR"}));
        let mut attributes = json!({"POSITION": a, "NORMAL": a + 1, "TEXCOORD_0": a + 2});
        if let Some(c) = colour {
            let v = view(&mut bin, &c[q].repeat(4));
            accessors.push(
                json!({"bufferView": v, "componentType": 5121, "normalized": true,
                "count": 4, "type": "VEC4"}),
            );
            attributes["COLOR_0"] = json!(accessors.len() - 1);
        }
        if let (Some(r), 1) = (float_red, q) {
            let v = view(&mut bin, &floats(&[r, 1.0, 1.0].repeat(4)));
            accessors
                .push(json!({"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC3"}));
            attributes["COLOR_0"] = json!(accessors.len() - 1);
        }
        meshes.push(json!({"name": name, "primitives": [
            {"attributes": attributes, "indices": a + 3, "material": material}]}));
    }
    let doc: Value = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": meshes,
        "materials": [{"name": "Fur"}, {"name": "Stone"}],
        "buffers": [{"byteLength": bin.len(), "uri": format!(
            "data:application/octet-stream;base64,{}",
            base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &bin))}],
        "bufferViews": views,
        "accessors": accessors,
    });
    serde_json::to_vec(&doc).unwrap()
}

/// A scene of `file` seen from straight above, with `extra` lines in `[mesh]`.
fn scene(file: &str, extra: &str) -> String {
    format!(
        "[volume]\nwidth = 16\nheight = 16\nshells = 8\n[bake]\nbands = 2\ndirections = 32\n\
         [render]\nwidth = 128\nheight = 64\nskin_colour = [0.0, 1.0, 0.0]\n\
         fur_colour = [1.0, 0.0, 0.0]\n[[layers]]\ncount = 300\nbase_width = [1.0, 1.5]\n\
         length = [0.8, 1.0]\ntip_width = 0.5\n\
         [camera]\nposition = [0.0, -0.01, 2.4]\ntarget = [0.0, 0.0, 0.0]\nfov_deg = 40.0\n\
         [mesh]\nkind = \"file\"\npath = \"{file}\"\nup = \"z\"\nframe_camera = false\n\
         fur_height = 0.05\nuv_repeat = [2.0, 2.0]\n{extra}"
    )
}

/// `furprt render` of `toml` in `dir`; the image, or the error's text.
fn render(dir: &Path, name: &str, toml: &str) -> Result<image::RgbImage, String> {
    std::fs::write(dir.join(format!("{name}.toml")), toml).unwrap();
    let out = format!("{name}.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_furprt"))
        .args(["render", &format!("{name}.toml"), "-o", &out, "--validate"])
        .current_dir(dir)
        .env("FURPRT_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    if !o.status.success() {
        assert!(!dir.join(&out).exists(), "no image left behind");
        return Err(String::from_utf8_lossy(&o.stderr).into_owned());
    }
    Ok(image::open(dir.join(out)).unwrap().to_rgb8())
}

fn max_diff(a: &image::RgbImage, b: &image::RgbImage, keep: impl Fn(u32) -> bool) -> u8 {
    a.enumerate_pixels()
        .filter(|(x, _, _)| keep(*x))
        .flat_map(|(x, y, p)| (0..3).map(move |c| p[c].abs_diff(b.get_pixel(x, y)[c])))
        .max()
        .unwrap()
}

#[test]
fn a_primitive_left_out_is_bare_skin_and_the_rest_keeps_its_fur() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("two.gltf"), two_quads(None, None)).unwrap();
    let all = render(d, "all", &scene("two.gltf", "")).unwrap();
    let cases = [
        ("body", "primitives = [\"Body\"]"),
        ("fur", "primitives = [\"Fur\"]"),
        ("body0", "primitives = [\"Body/0\"]"),
    ];
    let w = all.width();
    for (name, line) in cases {
        let body = render(d, name, &scene("two.gltf", line)).unwrap();
        // The skin's green, and the pedestal's pixels that show it.
        let skin = body.pixels().map(|p| p[1]).max().unwrap();
        let bare: Vec<(u32, u32)> = body
            .enumerate_pixels()
            .filter(|(x, _, p)| *x > w / 2 && p[1] == skin)
            .map(|(x, y, _)| (x, y))
            .collect();
        let half = (w / 2 * all.height()) as usize;
        assert!(
            bare.len() > half / 4,
            "{name}: {} of {half} right-half pixels bare",
            bare.len()
        );
        // The same pixels under fur: darker green (the transmittance), so this can fail.
        let furred: f64 = bare
            .iter()
            .map(|&(x, y)| all.get_pixel(x, y)[1] as f64)
            .sum::<f64>()
            / bare.len() as f64;
        assert!(
            furred < 0.85 * skin as f64,
            "{name}: furred green {furred} vs bare {skin}"
        );
        // The body is as it was.
        let left = max_diff(&all, &body, |x| x < w / 2 - 4);
        println!(
            "{name}: {} bare pixels at green {skin}, {furred:.1} under fur; body's max change {left}",
            bare.len()
        );
        assert!(left <= 1, "{name}: the body changed by {left}");
    }
}

#[test]
fn a_colour_0_mask_scales_the_fur_as_a_density_map_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let grey = [128, 255, 255, 255];
    std::fs::write(d.join("plain.gltf"), two_quads(None, None)).unwrap();
    std::fs::write(d.join("grey.gltf"), two_quads(Some([grey, grey]), None)).unwrap();
    image::GrayImage::from_pixel(4, 4, image::Luma([128]))
        .save(d.join("grey.png"))
        .unwrap();
    let masked = render(d, "masked", &scene("grey.gltf", "mask = \"color_0\"")).unwrap();
    let map = render(d, "map", &scene("plain.gltf", "density_map = \"grey.png\"")).unwrap();
    let ignored = render(d, "ignored", &scene("grey.gltf", "")).unwrap();
    let same = max_diff(&masked, &map, |_| true);
    assert!(same <= 1, "mask against map: {same}");
    // Without `mask`, COLOR_0 is a colour, not a mask: the fur is as dense as without it.
    let unmasked = max_diff(&ignored, &map, |_| true);
    println!("COLOR_0 mask against the density map: max {same}; unmasked against it: {unmasked}");
    assert!(unmasked > 8, "the mask changed nothing ({unmasked})");
    let plain = render(d, "plain", &scene("plain.gltf", "")).unwrap();
    assert!(max_diff(&ignored, &plain, |_| true) <= 1);
}

#[test]
fn a_name_that_matches_nothing_and_a_red_outside_0_1_are_one_line_each() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("two.gltf"), two_quads(None, None)).unwrap();
    std::fs::write(d.join("bright.gltf"), two_quads(None, Some(1.5))).unwrap();
    let e = render(d, "nope", &scene("two.gltf", "primitives = [\"Nope\"]")).unwrap_err();
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    for want in ["primitives", "Nope", "Body", "Pedestal/0", "Stone"] {
        assert!(e.contains(want), "{want} in {e}");
    }
    let e = render(d, "bright", &scene("bright.gltf", "mask = \"color_0\"")).unwrap_err();
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("COLOR_0[0]") && e.contains("1.5"), "{e}");
    let torus = scene("two.gltf", "mask = \"color_0\"").replace("\"file\"", "\"torus\"");
    let e = render(d, "torus", &torus).unwrap_err();
    assert!(e.contains("mesh.primitives / mesh.mask"), "{e}");
}
