//! The glTF loader against files this test writes itself: a torus written with every attribute
//! reads back (positions, UVs and indices bit for bit, frames to 1e-6) (`.gltf` with a data: URI, `.glb`, and `.gltf` with a `.bin` beside
//! it); written without normals or tangents, the computed ones agree with the torus' analytic
//! frame; a node transform moves positions and turns frames; hostile files give one-line
//! errors naming the file, mesh and field; and thousands of corrupted GLBs never panic.

mod common;

use std::path::Path;

use base64::Engine as _;
use common::golden::{difference, within_tolerance};
use furprt::mesh::Mesh;
use glam::{Vec3, Vec4};
use serde_json::{json, Value};

/// Which attributes the written file carries.
#[derive(Clone, Copy)]
struct Attrs {
    normals: bool,
    tangents: bool,
    uvs: bool,
}

const ALL: Attrs = Attrs {
    normals: true,
    tangents: true,
    uvs: true,
};

/// A glTF document for `m` (one mesh `fur`, one node, one buffer) and its binary buffer.
fn document(m: &Mesh, a: Attrs, node: Value) -> (Value, Vec<u8>) {
    let mut bin: Vec<u8> = vec![];
    let mut views = vec![];
    let mut accessors = vec![];
    let mut attributes = serde_json::Map::new();
    let mut push = |bin: &mut Vec<u8>, floats: Vec<f32>, ty: &str, count: usize| -> usize {
        let offset = bin.len();
        for f in &floats {
            bin.extend_from_slice(&f.to_le_bytes());
        }
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": floats.len() * 4}));
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": ty}));
        accessors.len() - 1
    };
    let n = m.vertex_count();
    let p = push(
        &mut bin,
        m.positions.iter().flat_map(|v| v.to_array()).collect(),
        "VEC3",
        n,
    );
    attributes.insert("POSITION".into(), json!(p));
    if a.normals {
        let i = push(
            &mut bin,
            m.normals.iter().flat_map(|v| v.to_array()).collect(),
            "VEC3",
            n,
        );
        attributes.insert("NORMAL".into(), json!(i));
    }
    if a.tangents {
        let i = push(
            &mut bin,
            m.tangents.iter().flat_map(|v| v.to_array()).collect(),
            "VEC4",
            n,
        );
        attributes.insert("TANGENT".into(), json!(i));
    }
    if a.uvs {
        let i = push(
            &mut bin,
            m.uvs.iter().flat_map(|v| v.to_array()).collect(),
            "VEC2",
            n,
        );
        attributes.insert("TEXCOORD_0".into(), json!(i));
    }
    if !m.atlas_uvs.is_empty() {
        let i = push(
            &mut bin,
            m.atlas_uvs.iter().flat_map(|v| v.to_array()).collect(),
            "VEC2",
            n,
        );
        attributes.insert("TEXCOORD_1".into(), json!(i));
    }
    let offset = bin.len();
    for i in &m.indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": m.indices.len() * 4}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": m.indices.len(), "type": "SCALAR"}));
    // The accessor bounds glTF requires on POSITION.
    let (lo, hi) = m
        .positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    accessors[p]["min"] = json!(lo.to_array());
    accessors[p]["max"] = json!(hi.to_array());
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [node],
        "meshes": [{"name": "fur", "primitives": [{"attributes": attributes, "indices": accessors.len() - 1}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    (doc, bin)
}

fn with_data_uri(mut doc: Value, bin: &[u8]) -> Vec<u8> {
    let b64 = base64::engine::general_purpose::STANDARD.encode(bin);
    doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{b64}"));
    serde_json::to_vec(&doc).unwrap()
}

fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = vec![];
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

fn torus() -> Mesh {
    Mesh::torus(1.0, 0.4, 24, 12).unwrap()
}

fn identity() -> Value {
    json!({"mesh": 0})
}

/// A small scene (8×8×4 voxels, 2 bands, 96×72) of the file `file`, with `mesh` lines added to
/// its `[mesh]` table.
fn file_scene(file: &str, mesh: &str) -> String {
    format!(
        "[volume]\nwidth = 8\nheight = 8\nshells = 4\n[bake]\nbands = 2\ndirections = 32\n\
         [render]\nwidth = 96\nheight = 72\n[[layers]]\ncount = 40\n\
         [mesh]\nkind = \"file\"\npath = \"{file}\"\n{mesh}"
    )
}

/// `furprt render TOML -o OUT --validate` in `dir` (its own bake cache), which must succeed;
/// the image it wrote.
fn render_png(dir: &Path, toml: &str, out: &str) -> image::RgbImage {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_furprt"))
        .args(["render", toml, "-o", out, "--validate"])
        .current_dir(dir)
        .env("FURPRT_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    image::open(dir.join(out)).unwrap().to_rgb8()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn a_written_torus_reads_back_from_gltf_glb_and_bin_files() {
    let m = torus();
    let dir = tempfile::tempdir().unwrap();
    let (doc, bin) = document(&m, ALL, identity());
    let a = Mesh::load_gltf(&write(
        dir.path(),
        "t.gltf",
        &with_data_uri(doc.clone(), &bin),
    ))
    .unwrap();
    let b = Mesh::load_gltf(&write(dir.path(), "t.glb", &glb(&doc, &bin))).unwrap();
    let mut ext = doc.clone();
    ext["buffers"][0]["uri"] = json!("t.bin");
    write(dir.path(), "t.bin", &bin);
    let c = Mesh::load_gltf(&write(
        dir.path(),
        "ext.gltf",
        &serde_json::to_vec(&ext).unwrap(),
    ))
    .unwrap();
    for l in [a, b, c] {
        same(&l, &m);
    }
    // Bytes without a path cannot reach a file beside them.
    let e = Mesh::decode_gltf(&serde_json::to_vec(&ext).unwrap(), "mem.gltf").unwrap_err();
    assert!(e.to_string().contains("external file `t.bin`"), "{e}");
}

/// `l` is `m` up to the loader's renormalisation of normals and tangents (an ulp or two).
fn same(l: &Mesh, m: &Mesh) {
    assert_eq!(l.positions, m.positions);
    assert_eq!(l.uvs, m.uvs);
    assert_eq!(l.indices, m.indices);
    assert_eq!(l.vertex_count(), m.vertex_count());
    for i in 0..m.vertex_count() {
        assert!((l.normals[i] - m.normals[i]).length() < 1e-6, "normal {i}");
        assert!(
            (l.tangents[i] - m.tangents[i]).length() < 1e-6,
            "tangent {i}"
        );
    }
}

/// The torus' analytic frame at vertex `i` (see `Mesh::torus`).
fn analytic(m: &Mesh, i: usize) -> (Vec3, Vec3) {
    let tau = std::f32::consts::TAU;
    let [u, v] = m.uvs[i].to_array();
    let (su, cu) = (tau * u).sin_cos();
    let cv = (tau * v).cos();
    let sv = (tau * v).sin();
    (Vec3::new(cv * cu, cv * su, sv), Vec3::new(-su, cu, 0.0))
}

#[test]
fn computed_normals_and_mikktspace_tangents_follow_the_analytic_frame() {
    let m = torus();
    let bare = Attrs {
        normals: false,
        tangents: false,
        uvs: true,
    };
    let (doc, bin) = document(&m, bare, identity());
    let l = Mesh::decode_gltf(&glb(&doc, &bin), "bare.glb").unwrap();
    l.validate("bare").unwrap();
    // The torus' seams have distinct UVs on coincident positions: MikkTSpace may split there,
    // but every vertex keeps its UV, so the analytic frame still applies.
    assert!(l.vertex_count() >= m.vertex_count());
    let (mut worst_n, mut worst_t) = (1.0f32, 1.0f32);
    for i in 0..l.vertex_count() {
        let (n, t) = analytic(&l, i);
        worst_n = worst_n.min(n.dot(l.normals[i]));
        worst_t = worst_t.min(t.dot(l.tangents[i].truncate()));
        assert_eq!(l.tangents[i].w, 1.0, "handedness at {i}");
    }
    // 24 × 12 cells: a vertex normal from its six triangles is within a few degrees.
    assert!(worst_n > 0.99, "normal: worst cosine {worst_n}");
    assert!(worst_t > 0.99, "tangent: worst cosine {worst_t}");

    // A mirrored UV (u → 1 − u) flips the tangent and the handedness, as artists' tools do.
    let mut mirrored = m.clone();
    for t in &mut mirrored.uvs {
        t.x = 1.0 - t.x;
    }
    let (doc, bin) = document(
        &mirrored,
        Attrs {
            normals: true,
            ..bare
        },
        identity(),
    );
    let l = Mesh::decode_gltf(&glb(&doc, &bin), "mirror.glb").unwrap();
    // Mirrored, ∂P/∂u' = −∂P/∂u while ∂P/∂v stays: T flips and so does w = sign(B·(N × T)).
    for i in 0..l.vertex_count() {
        let mut uv = l.uvs[i];
        uv.x = 1.0 - uv.x;
        let mut unmirrored = l.clone();
        unmirrored.uvs[i] = uv;
        let (_, t) = analytic(&unmirrored, i);
        assert!(l.tangents[i].truncate().dot(-t) > 0.99, "tangent at {i}");
        assert_eq!(l.tangents[i].w, -1.0, "handedness at {i}");
    }
}

#[test]
fn a_node_transform_moves_positions_and_turns_frames() {
    let m = torus();
    let node = json!({"mesh": 0, "rotation": [0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2], "translation": [5.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0]});
    let (doc, bin) = document(&m, ALL, json!({"children": [1]}));
    let mut doc = doc;
    doc["nodes"] = json!([{"children": [1]}, node]);
    let l = Mesh::decode_gltf(&glb(&doc, &bin), "moved.glb").unwrap();
    // 90° about z: (x, y, z) → (−y, x, z); then scale 2 and move +5 in x.
    for i in 0..m.vertex_count() {
        let p = m.positions[i];
        let want = Vec3::new(-p.y, p.x, p.z) * 2.0 + Vec3::new(5.0, 0.0, 0.0);
        assert!(
            (l.positions[i] - want).length() < 1e-5,
            "{i}: {} vs {want}",
            l.positions[i]
        );
        let n = m.normals[i];
        assert!((l.normals[i] - Vec3::new(-n.y, n.x, n.z)).length() < 1e-5);
        let t = m.tangents[i];
        assert!((l.tangents[i] - Vec4::new(-t.y, t.x, t.z, t.w)).length() < 1e-5);
    }
}

/// The error of decoding `doc` with `bin` as a GLB; it must be one line naming `name.glb`.
fn refused(name: &str, doc: &Value, bin: &[u8]) -> String {
    let e = Mesh::decode_gltf(&glb(doc, bin), &format!("{name}.glb"))
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(e.starts_with(&format!("{name}.glb: ")), "{e}");
    e
}

#[test]
fn hostile_files_get_one_line_errors_naming_file_mesh_and_field() {
    let m = torus();
    let (doc, bin) = document(&m, ALL, identity());

    let whole = glb(&doc, &bin);
    let e = Mesh::decode_gltf(&whole[..whole.len() / 2], "cut.glb")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("cut.glb: ") && !e.contains('\n'), "{e}");

    // The buffer shorter than its byteLength.
    let e = refused("short", &doc, &bin[..bin.len() - 64]);
    assert!(e.contains("buffers[0]") && e.contains("truncated"), "{e}");

    // An accessor of the wrong type for its attribute.
    let mut bad = doc.clone();
    bad["accessors"][0]["type"] = json!("VEC2");
    let e = refused("type", &bad, &bin);
    assert!(
        e.contains("mesh `fur`") && e.contains("POSITION") && e.contains("Vec2"),
        "{e}"
    );

    // An accessor that reaches past its view.
    let mut bad = doc.clone();
    bad["accessors"][1]["byteOffset"] = json!(400);
    let e = refused("reach", &bad, &bin);
    assert!(e.contains("NORMAL") || e.contains("accessor"), "{e}");

    // A huge count.
    let mut bad = doc.clone();
    bad["accessors"][0]["count"] = json!(1u64 << 30);
    let e = refused("huge", &bad, &bin);
    assert!(e.contains("POSITION") && e.contains("1073741824"), "{e}");

    // NaN in positions.
    let mut nan = bin.clone();
    nan[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = refused("nan", &doc, &nan);
    assert!(e.contains("POSITION") && e.contains("NaN"), "{e}");

    // An index past the vertices.
    let mut big = bin.clone();
    let at = big.len() - 4;
    big[at..].copy_from_slice(&9999u32.to_le_bytes());
    let e = refused("index", &doc, &big);
    assert!(e.contains("indices") && e.contains("9999"), "{e}");

    // No UVs; a non-triangle mode.
    let (doc_no_uv, bin_no_uv) = document(&m, Attrs { uvs: false, ..ALL }, identity());
    let e = refused("nouv", &doc_no_uv, &bin_no_uv);
    assert!(e.contains("TEXCOORD_0") && e.contains("missing"), "{e}");
    let mut lines = doc.clone();
    lines["meshes"][0]["primitives"][0]["mode"] = json!(1);
    let e = refused("lines", &lines, &bin);
    assert!(e.contains("mode") && e.contains("Lines"), "{e}");

    // A directory as the path; a missing file.
    let dir = tempfile::tempdir().unwrap();
    let e = Mesh::load_gltf(dir.path()).unwrap_err().to_string();
    assert!(e.contains("is a directory") && !e.contains('\n'), "{e}");
    let e = Mesh::load_gltf(&dir.path().join("none.glb"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.glb") && !e.contains('\n'), "{e}");
}

/// A small deterministic generator (xorshift) for the corruption loop.
fn next(s: &mut u64) -> u64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    *s
}

#[test]
fn corrupted_glbs_are_refused_or_loaded_never_a_panic() {
    let m = Mesh::torus(1.0, 0.4, 6, 4).unwrap();
    let (doc, bin) = document(
        &m,
        Attrs {
            tangents: false,
            ..ALL
        },
        identity(),
    );
    let good = glb(&doc, &bin);
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let (mut ok, mut refused) = (0, 0);
    for round in 0..3000 {
        let mut b = good.clone();
        match round % 3 {
            0 => b.truncate((next(&mut s) as usize) % good.len()),
            1 => {
                for _ in 0..1 + next(&mut s) % 8 {
                    let i = (next(&mut s) as usize) % b.len();
                    b[i] = next(&mut s) as u8;
                }
            }
            _ => {
                // Digits of the JSON chunk changed: counts, offsets, indices.
                let digits: Vec<usize> = (20..20 + serde_json::to_vec(&doc).unwrap().len())
                    .filter(|&i| b[i].is_ascii_digit())
                    .collect();
                let i = digits[(next(&mut s) as usize) % digits.len()];
                b[i] = b'0' + (next(&mut s) % 10) as u8;
            }
        }
        let r = std::panic::catch_unwind(|| Mesh::decode_gltf(&b, "fuzz.glb"));
        match r {
            Ok(Ok(mesh)) => {
                mesh.validate("fuzz").unwrap();
                ok += 1;
            }
            Ok(Err(e)) => {
                assert!(!e.to_string().contains('\n'), "{e}");
                assert!(!e.to_string().contains("panicked"), "round {round}: {e}");
                refused += 1;
            }
            Err(_) => panic!("round {round}: the loader panicked"),
        }
    }
    assert!(refused > 1000 && ok > 10, "{ok} loaded, {refused} refused");
}

/// A buffer URI reaches only files in the glTF's folder or below it: `..`, absolute paths,
/// other schemes, %-escaped `..` and symbolic links pointing out are refused in one line
/// naming the field; a sub-folder and a %-escaped name are read.
#[test]
fn buffer_uris_that_leave_the_folder_are_refused() {
    let m = torus();
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("asset");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let (doc, bin) = document(&m, ALL, identity());
    write(root.path(), "outside.bin", &bin);
    write(&dir.join("sub"), "t x.bin", &bin);
    std::os::unix::fs::symlink(root.path().join("outside.bin"), dir.join("link.bin")).unwrap();
    let load = |uri: &str| {
        let mut d = doc.clone();
        d["buffers"][0]["uri"] = json!(uri);
        Mesh::load_gltf(&write(&dir, "a.gltf", &serde_json::to_vec(&d).unwrap()))
    };
    for uri in [
        "../outside.bin",
        "../../../etc/passwd",
        "/etc/passwd",
        "file:///etc/passwd",
        "%2e%2e/outside.bin",
        "sub/../../outside.bin",
        "link.bin",
    ] {
        let e = load(uri).unwrap_err().to_string();
        assert!(e.contains("buffers[0].uri"), "{uri}: {e}");
        assert!(!e.contains('\n'), "{uri}: one line: {e}");
    }
    same(&load("sub/t%20x.bin").unwrap(), &m);
}

/// glTF is +Y up: a y-up file (`mesh.up = "y"`, the default) and its z-up twin (`up = "z"`)
/// are the same mesh bit for bit, and `furprt render` draws them as the same image; the
/// default camera sees a file from its front (−Y once upright), slightly above.
#[test]
fn a_y_up_file_and_its_z_up_twin_give_the_same_image() {
    let z_up = torus();
    let mut y_up = z_up.clone();
    // The inverse of the loader's (x, y, z) → (x, −z, y).
    let back = |v: Vec3| Vec3::new(v.x, v.z, -v.y);
    y_up.positions.iter_mut().for_each(|p| *p = back(*p));
    y_up.normals.iter_mut().for_each(|n| *n = back(*n));
    y_up.tangents
        .iter_mut()
        .for_each(|t| *t = back(t.truncate()).extend(t.w));
    let dir = tempfile::tempdir().unwrap();
    for (name, m) in [("z.glb", &z_up), ("y.glb", &y_up)] {
        let (doc, bin) = document(m, ALL, identity());
        write(dir.path(), name, &glb(&doc, &bin));
    }
    let scene = |file: &str, up: &str| file_scene(file, &format!("up = \"{up}\"\n"));
    std::fs::write(dir.path().join("z.toml"), scene("z.glb", "z")).unwrap();
    std::fs::write(dir.path().join("y.toml"), scene("y.glb", "y")).unwrap();
    let view = |toml: &str| {
        let s = furprt::Scene::load(&dir.path().join(toml)).unwrap();
        furprt::render::MeshView::from_scene(&s, Some(dir.path()))
            .unwrap()
            .unwrap()
    };
    let (a, b) = (view("z.toml"), view("y.toml"));
    // Positions bit for bit (the turn is a swap and a negation); frames to the loader's
    // renormalisation, whose sums run in another order.
    assert!(a.mesh.positions == b.mesh.positions, "positions differ");
    let near = |x: &[Vec3], y: &[Vec3]| x.iter().zip(y).all(|(p, q)| (*p - *q).length() < 1e-6);
    assert!(near(&a.mesh.normals, &b.mesh.normals), "normals differ");
    let t3 = |m: &Mesh| m.tangents.iter().map(|t| t.truncate()).collect::<Vec<_>>();
    assert!(near(&t3(&a.mesh), &t3(&b.mesh)), "tangents differ");
    assert!(a
        .mesh
        .tangents
        .iter()
        .zip(&b.mesh.tangents)
        .all(|(p, q)| p.w == q.w));
    assert!(a.mesh.indices == b.mesh.indices && a.mesh.uvs == b.mesh.uvs);
    assert_eq!(a.camera, b.camera);
    // Read as z-up, the y-up file lies on its side: not the same mesh.
    std::fs::write(dir.path().join("side.toml"), scene("y.glb", "z")).unwrap();
    assert!(view("side.toml").mesh.positions != a.mesh.positions);
    // The default camera: in front (−Y) and above the target, at 19° (the torus is round, so
    // any direction would frame it; the direction is the check).
    let d = (a.camera.position - a.camera.target).normalize();
    let want = Vec3::new(0.0, -1.0, 0.35).normalize();
    assert!((d - want).length() < 1e-5, "{d}");

    let render = |toml: &str, out: &str| render_png(dir.path(), toml, out);
    let (z, y) = (render("z.toml", "z.png"), render("y.toml", "y.png"));
    let (mean, frac, _) = difference(&z, &y);
    assert!(within_tolerance(mean, frac), "mean {mean}, {frac} over 8");
    // The check can fail: the file read on its side is another image.
    let side = render("side.toml", "side.png");
    let (mean, frac, _) = difference(&z, &side);
    assert!(
        !within_tolerance(mean, frac),
        "on its side: mean {mean}, {frac} over 8"
    );
}

/// Real assets reuse UV space. A file whose two halves share one mirrored UV square renders in
/// the default mode (the lit atlas) on a chart laid out at load; a unique TEXCOORD_1 is used as
/// the file gives it, and one that is not unique is replaced.
#[test]
fn mirrored_uvs_render_in_texture_mode_and_a_unique_texcoord_1_is_kept() {
    use furprt::mesh::chart::{is_unique, unique_chart, AtlasChart};
    let mirrored = common::meshes::mirrored_torus(24, 12);
    let dir = tempfile::tempdir().unwrap();
    let scene = |file: &str| file_scene(file, "up = \"z\"\nuv_repeat = [6.0, 4.0]\n");
    let view = |name: &str, m: &Mesh| {
        let (doc, bin) = document(m, ALL, identity());
        write(dir.path(), &format!("{name}.glb"), &glb(&doc, &bin));
        std::fs::write(
            dir.path().join(format!("{name}.toml")),
            scene(&format!("{name}.glb")),
        )
        .unwrap();
        let s = furprt::Scene::load(&dir.path().join(format!("{name}.toml"))).unwrap();
        furprt::render::MeshView::from_scene(&s, Some(dir.path()))
            .unwrap()
            .unwrap()
    };
    let size = furprt::render::lit_atlas_size([8, 8], [6.0, 4.0]);
    let v = view("mirrored", &mirrored);
    assert!(
        matches!(v.atlas, AtlasChart::Packed { charts: 2, .. }),
        "{:?}",
        v.atlas
    );
    assert!(is_unique(&v.mesh.atlas_uvs, &v.mesh.indices, size));

    let img = render_png(dir.path(), "mirrored.toml", "m.png");
    let lit = img.pixels().filter(|p| p.0.iter().any(|&c| c > 40)).count();
    assert!(lit > 200, "{lit} lit pixels: the fur is missing");

    // A unique TEXCOORD_1 (the layout above, written into the file) is kept bit for bit.
    let mut with_uv1 = unique_chart(&mirrored, size).unwrap().mesh;
    let v = view("uv1", &with_uv1);
    assert_eq!(v.atlas, AtlasChart::Texcoord1);
    assert!(v.mesh.atlas_uvs == with_uv1.atlas_uvs);
    // One that reuses space (UV0 again) is replaced by a laid-out chart.
    with_uv1.atlas_uvs = with_uv1.uvs.clone();
    let v = view("uv1_shared", &with_uv1);
    assert!(
        matches!(v.atlas, AtlasChart::Packed { .. }),
        "{:?}",
        v.atlas
    );
}

/// A file's fur height is relative to its size by default (`mesh.fur_height_rel`): the same
/// asset at 1 and at 80 units gets fur 80 times higher and, framed by the default camera, the
/// same image. With an absolute height (`fur_height` given) the two differ: the check can
/// fail.
#[test]
fn a_files_fur_height_follows_its_scale() {
    let small = torus();
    let mut big = small.clone();
    big.positions.iter_mut().for_each(|p| *p *= 80.0);
    let dir = tempfile::tempdir().unwrap();
    for (name, m) in [("small.glb", &small), ("big.glb", &big)] {
        let (doc, bin) = document(m, ALL, identity());
        write(dir.path(), name, &glb(&doc, &bin));
    }
    let scene = |file: &str, extra: &str| file_scene(file, &format!("up = \"z\"\n{extra}"));
    let cases = [
        ("small", "small.glb", ""),
        ("big", "big.glb", ""),
        ("small_abs", "small.glb", "fur_height = 0.1\n"),
        ("big_abs", "big.glb", "fur_height = 0.1\n"),
    ];
    for (name, file, extra) in cases {
        std::fs::write(dir.path().join(format!("{name}.toml")), scene(file, extra)).unwrap();
    }
    let height = |name: &str| {
        let s = furprt::Scene::load(&dir.path().join(format!("{name}.toml"))).unwrap();
        let v = furprt::render::MeshView::from_scene(&s, Some(dir.path()))
            .unwrap()
            .unwrap();
        (v.fur_height, v.mesh.bounding_diagonal())
    };
    let (h_small, d_small) = height("small");
    let (h_big, d_big) = height("big");
    let rel = furprt::scene::DEFAULT_FUR_HEIGHT_REL;
    assert!((h_small as f64 - rel * d_small).abs() < 1e-6 * d_small);
    assert!((d_big / d_small - 80.0).abs() < 1e-4, "{d_big} / {d_small}");
    assert!((h_big / h_small - 80.0).abs() < 1e-4, "{h_big} / {h_small}");
    assert_eq!(height("big_abs").0, 0.1);

    let render =
        |name: &str| render_png(dir.path(), &format!("{name}.toml"), &format!("{name}.png"));
    let (a, b) = (render("small"), render("big"));
    let (mean, frac, _) = difference(&a, &b);
    assert!(
        within_tolerance(mean, frac),
        "relative: mean {mean}, {frac} over 8"
    );
    let (a, b) = (render("small_abs"), render("big_abs"));
    let (mean, frac, _) = difference(&a, &b);
    assert!(
        !within_tolerance(mean, frac),
        "absolute: mean {mean}, {frac} over 8"
    );
}
