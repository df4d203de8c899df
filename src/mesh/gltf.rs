//! glTF 2.0 meshes (`.gltf` with its buffers, `.glb`) through the `gltf` crate.
//!
//! # What is read
//! Every triangle primitive reachable from the default scene (else the first scene; a file
//! without scenes: every mesh, untransformed), placed by its node's world transform and joined
//! into one [`Mesh`]. Per vertex: `POSITION`, `NORMAL`, `TANGENT` and `TEXCOORD_0`. Missing
//! normals are computed (area-weighted, [`super::frames`]); missing tangents are generated
//! with MikkTSpace, so the fur tile's x axis follows `∂P/∂u` as in the artists' tools; a
//! primitive without `TEXCOORD_0` is refused (the fur tile is laid out in UV).
//!
//! # Hostile files
//! Every accessor is checked before it is read: its type against what the attribute needs,
//! its count against [`super::MAX_VERTICES`] (indices: [`MAX_INDICES`]), and its bytes against
//! the buffer it lies in (a truncated buffer is an error, not a short read). Buffers come from
//! the GLB's binary chunk, from `data:` URIs, or from files beside the glTF (only when the
//! mesh was loaded from a path); a URI that leaves the glTF's folder (`..`, an absolute path,
//! another scheme, a symbolic link pointing out) is refused. Every failure is one [`Error::Gltf`] naming the file, the
//! mesh and the field. Nothing is written.

use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Semantic;

mod rig;
mod select;

pub use self::select::FurSelect;

use self::rig::{read_animations, read_influences, read_skin, skeleton};
use super::skin::{Joint, Rig, MAX_JOINTS};
use super::{frames, Character, Mesh, MAX_VERTICES};
use crate::error::{Error, Result};

/// The most indices (three per triangle) a loaded mesh may have.
pub const MAX_INDICES: u64 = 3 << 24;

/// The largest buffer file read beside a `.gltf`.
const MAX_BUFFER_BYTES: u64 = 1 << 31;

/// The deepest node hierarchy followed (deeper, or a cycle, is refused).
const MAX_NODE_DEPTH: usize = 64;

struct Ctx<'a> {
    path: &'a Path,
    /// Folder for external buffer files; `None` refuses them.
    base: Option<&'a Path>,
}

impl Ctx<'_> {
    fn err(&self, mesh: &str, field: &str, message: impl Into<String>) -> Error {
        Error::Gltf {
            path: self.path.to_path_buf(),
            mesh: mesh.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }
}

impl Mesh {
    /// Loads a `.gltf` or `.glb` file (see the module note).
    pub fn load_gltf(path: &Path) -> Result<Mesh> {
        let bytes = read_file(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        decode(&bytes, path, Some(base), &FurSelect::default())
    }

    /// Decodes glTF bytes (JSON or GLB) whose buffers are all inside them (the GLB binary
    /// chunk or `data:` URIs); `origin` names them in errors.
    pub fn decode_gltf(bytes: &[u8], origin: &str) -> Result<Mesh> {
        decode(bytes, &PathBuf::from(origin), None, &FurSelect::default())
    }
}

impl Character {
    /// [`Mesh::load_gltf`], keeping the mesh in bind space with its rig (skins and
    /// animations) when the file has one.
    pub fn load_gltf(path: &Path) -> Result<Character> {
        Character::load_gltf_with(path, &FurSelect::default())
    }

    /// [`Character::load_gltf`] with fur only where `select` says ([`Mesh::fur_mask`]).
    pub fn load_gltf_with(path: &Path, select: &FurSelect) -> Result<Character> {
        let bytes = read_file(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let (bind, rig) = decode_rigged(&bytes, path, Some(base), select)?;
        Ok(Character { bind, rig })
    }

    /// [`Mesh::decode_gltf`] with the rig.
    pub fn decode_gltf(bytes: &[u8], origin: &str) -> Result<Character> {
        Character::decode_gltf_with(bytes, origin, &FurSelect::default())
    }

    /// [`Character::decode_gltf`] with fur only where `select` says.
    pub fn decode_gltf_with(bytes: &[u8], origin: &str, select: &FurSelect) -> Result<Character> {
        let (bind, rig) = decode_rigged(bytes, &PathBuf::from(origin), None, select)?;
        Ok(Character { bind, rig })
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    if path.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "is a directory, expected a .gltf or .glb file",
            ),
        ));
    }
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

fn decode(bytes: &[u8], path: &Path, base: Option<&Path>, select: &FurSelect) -> Result<Mesh> {
    let (bind, rig) = decode_rigged(bytes, path, base, select)?;
    match rig {
        Some(rig) => {
            let rest = rig.rest_mesh(&bind);
            rest.validate(&path.display().to_string())?;
            Ok(rest)
        }
        None => Ok(bind),
    }
}

/// The mesh in bind space and, when the file has skins or animations, its rig.
fn decode_rigged(
    bytes: &[u8],
    path: &Path,
    base: Option<&Path>,
    select: &FurSelect,
) -> Result<(Mesh, Option<Rig>)> {
    let cx = Ctx { path, base };
    let file = parse(&cx, bytes)?;
    let buffers = load_buffers(&cx, &file)?;
    let doc = &file.document;
    let skeleton = skeleton(&cx, doc)?;
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    // Without a scene no node places anything, so nothing can move.
    let rigged =
        scene.is_some() && (doc.skins().next().is_some() || doc.animations().next().is_some());

    // (node, mesh, world transform) in scene order.
    let mut placed = vec![];
    match scene {
        Some(scene) => {
            for node in scene.nodes() {
                walk(&cx, node, Mat4::IDENTITY, 0, &mut placed)?;
            }
        }
        None => placed.extend(doc.meshes().map(|m| (None, m, Mat4::IDENTITY))),
    }
    let mut out = Mesh::default();
    // Per vertex: whether its primitive brought its own tangent.
    let mut given = vec![];
    let mut palette: Vec<Joint> = vec![];
    // Each skin's first palette entry, once it is in the palette.
    let mut skin_base: Vec<Option<usize>> = vec![None; doc.skins().count()];
    let (mut joints, mut weights) = (vec![], vec![]);
    let mut matches = select::Matches::new(select);
    for (node, mesh, world) in placed {
        let name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("#{}", mesh.index()));
        // How this mesh's vertices are bound: a skin's joints (placed by them, the node's own
        // transform ignored, as glTF says), or rigidly to their node in a rigged file.
        let skin = node.as_ref().and_then(|n| n.skin());
        let binding = match (&skin, &node) {
            (Some(skin), _) => {
                let first = match skin_base[skin.index()] {
                    Some(b) => b,
                    None => {
                        let b = palette.len();
                        palette.extend(read_skin(&cx, skin, &buffers)?);
                        skin_base[skin.index()] = Some(b);
                        b
                    }
                };
                Binding::Skin(first)
            }
            (None, Some(n)) if rigged => {
                palette.push(Joint {
                    node: n.index(),
                    inverse_bind: Mat4::IDENTITY,
                });
                Binding::Node(palette.len() - 1)
            }
            _ => Binding::None,
        };
        if palette.len() > MAX_JOINTS {
            return Err(cx.err(
                &name,
                "skins",
                format!(
                    "{} joints in all; allowed 1 ..= {MAX_JOINTS}",
                    palette.len()
                ),
            ));
        }
        let place = if binding == Binding::None {
            world
        } else {
            Mat4::IDENTITY
        };
        for prim in mesh.primitives() {
            let had = read_primitive(&cx, &name, &prim, place, &buffers, &mut out)?;
            given.resize(out.positions.len(), had);
            let n = out.positions.len() - joints.len();
            let added = out.positions.len() - out.fur_mask.len();
            if let Some(m) = matches.primitive(&cx, &mesh, &prim, &buffers, added)? {
                out.fur_mask.extend(m);
            }
            match binding {
                Binding::None => {}
                Binding::Node(j) => {
                    joints.resize(out.positions.len(), [j as u16, 0, 0, 0]);
                    weights.resize(out.positions.len(), [1.0, 0.0, 0.0, 0.0]);
                }
                Binding::Skin(first) => {
                    let (js, ws) =
                        read_influences(&cx, &name, &prim, &buffers, n, first, palette.len())?;
                    joints.extend(js);
                    weights.extend(ws);
                }
            }
        }
    }
    if out.positions.is_empty() {
        return Err(cx.err("-", "meshes", "no triangle primitive in the scene"));
    }
    matches.finish(&cx)?;
    if out.atlas_uvs.len() != out.uvs.len() {
        out.atlas_uvs.clear();
    }
    if given.contains(&false) {
        let copies = frames::generate_tangents(&mut out, &given)
            .map_err(|m| cx.err("-", "TANGENT (MikkTSpace)", m))?;
        // A vertex split at a seam keeps the influences of the vertex it copies.
        if rigged {
            for v in copies {
                joints.push(joints[v as usize]);
                weights.push(weights[v as usize]);
            }
        }
    }
    let origin = path.display().to_string();
    out.validate(&origin)?;
    if !rigged {
        return Ok((out, None));
    }
    let animations = read_animations(&cx, doc, &buffers)?;
    let n = out.vertex_count();
    let rig = Rig::new(&origin, skeleton, palette, joints, weights, animations, n)?;
    Ok((out, Some(rig)))
}

/// How a mesh's vertices follow the rig.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Binding {
    /// Not rigged: placed once by the node's world transform.
    None,
    /// Rigidly to one palette entry (its node).
    Node(usize),
    /// By a skin whose joints start at this palette entry.
    Skin(usize),
}

/// Parses and validates the document. `gltf-json` 1.4's validation indexes `accessors` by a
/// primitive's `POSITION` before checking that index, so that index is checked here first; any
/// other panic inside the parser becomes an error too, rather than unwinding into the host.
fn parse(cx: &Ctx<'_>, bytes: &[u8]) -> Result<gltf::Gltf> {
    let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice_without_validation(bytes));
    let file = match parsed {
        Ok(r) => r.map_err(|e| cx.err("-", "file", e.to_string()))?,
        Err(_) => return Err(cx.err("-", "file", "the glTF parser panicked on this input")),
    };
    let json = file.document.as_json();
    for (i, m) in json.meshes.iter().enumerate() {
        for (j, p) in m.primitives.iter().enumerate() {
            for (sem, a) in &p.attributes {
                if a.value() >= json.accessors.len() {
                    return Err(cx.err(
                        &format!("#{i}"),
                        &format!("primitives[{j}].attributes.{sem:?}"),
                        format!("accessor {} of {}", a.value(), json.accessors.len()),
                    ));
                }
            }
        }
    }
    let gltf::Gltf { document, blob } = file;
    let root = document.into_json();
    match std::panic::catch_unwind(|| gltf::Document::from_json(root)) {
        Ok(r) => Ok(gltf::Gltf {
            document: r.map_err(|e| cx.err("-", "file", e.to_string()))?,
            blob,
        }),
        Err(_) => Err(cx.err("-", "file", "the glTF validator panicked on this input")),
    }
}

fn walk<'a>(
    cx: &Ctx<'_>,
    node: gltf::Node<'a>,
    parent: Mat4,
    depth: usize,
    out: &mut Vec<(Option<gltf::Node<'a>>, gltf::Mesh<'a>, Mat4)>,
) -> Result<()> {
    if depth > MAX_NODE_DEPTH {
        return Err(cx.err(
            "-",
            &format!("nodes[{}].children", node.index()),
            format!("deeper than {MAX_NODE_DEPTH} levels (or a cycle)"),
        ));
    }
    let m = Mat4::from_cols_array_2d(&node.transform().matrix());
    if !m.is_finite() {
        return Err(cx.err(
            "-",
            &format!("nodes[{}].matrix", node.index()),
            "NaN or Inf",
        ));
    }
    let world = parent * m;
    if let Some(mesh) = node.mesh() {
        out.push((Some(node.clone()), mesh, world));
    }
    for child in node.children() {
        walk(cx, child, world, depth + 1, out)?;
    }
    Ok(())
}

fn load_buffers(cx: &Ctx<'_>, file: &gltf::Gltf) -> Result<Vec<Vec<u8>>> {
    let mut out = vec![];
    for b in file.document.buffers() {
        let field = format!("buffers[{}]", b.index());
        let data = match b.source() {
            gltf::buffer::Source::Bin => file.blob.clone().ok_or_else(|| {
                cx.err("-", &field, "refers to a GLB binary chunk the file lacks")
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let payload = uri
                    .split_once(";base64,")
                    .map(|(_, p)| p)
                    .ok_or_else(|| cx.err("-", &field, "a data: URI that is not base64"))?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| cx.err("-", &field, format!("base64: {e}")))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let Some(base) = cx.base else {
                    return Err(cx.err(
                        "-",
                        &field,
                        format!("external file `{uri}` (not read here)"),
                    ));
                };
                let file = base
                    .join(buffer_path(uri).map_err(|m| cx.err("-", &format!("{field}.uri"), m))?);
                inside(base, &file).map_err(|m| cx.err("-", &format!("{field}.uri"), m))?;
                let len = std::fs::metadata(&file)
                    .map_err(|e| cx.err("-", &field, format!("{}: {e}", file.display())))?
                    .len();
                if len > MAX_BUFFER_BYTES || !file.is_file() {
                    return Err(cx.err(
                        "-",
                        &field,
                        format!(
                            "{}: not a file of at most {MAX_BUFFER_BYTES} bytes",
                            file.display()
                        ),
                    ));
                }
                std::fs::read(&file)
                    .map_err(|e| cx.err("-", &field, format!("{}: {e}", file.display())))?
            }
        };
        if data.len() < b.length() {
            return Err(cx.err(
                "-",
                &field,
                format!(
                    "{} bytes, fewer than its byteLength {} (truncated)",
                    data.len(),
                    b.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// The relative path a buffer's URI names, percent-decoded (glTF URIs are RFC 3986
/// references). Refused: another scheme (`file:`, `http:`), an absolute path, a `..` step, or
/// a drive or backslash path: a buffer lies in the glTF's own folder or below it.
fn buffer_path(uri: &str) -> std::result::Result<PathBuf, String> {
    let refuse = |why: &str| {
        Err(format!(
            "`{uri}` {why}; a buffer lies in the glTF's own folder or below it"
        ))
    };
    let bytes = uri.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            match hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                Some(b) => decoded.push(b),
                None => return refuse("has a malformed %-escape"),
            }
            i += 3;
        } else {
            decoded.push(bytes[i]);
            i += 1;
        }
    }
    let Ok(path) = String::from_utf8(decoded) else {
        return refuse("is not UTF-8 once decoded");
    };
    if let Some((scheme, _)) = uri.split_once(':') {
        if !scheme.is_empty()
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        {
            return refuse(&format!(
                "has the scheme `{scheme}:` (only relative paths and data: are read)"
            ));
        }
    }
    if path.contains('\\') || path.contains('\0') {
        return refuse("has a backslash or NUL");
    }
    let p = Path::new(&path);
    if p.is_absolute() || path.starts_with('/') {
        return refuse("is an absolute path");
    }
    if p.components().any(|c| {
        !matches!(
            c,
            std::path::Component::Normal(_) | std::path::Component::CurDir
        )
    }) {
        return refuse("leaves its folder (`..`)");
    }
    Ok(p.to_path_buf())
}

/// `file` resolves (through any symbolic link) inside `base`.
fn inside(base: &Path, file: &Path) -> std::result::Result<(), String> {
    let (Ok(b), Ok(f)) = (base.canonicalize(), file.canonicalize()) else {
        return Ok(()); // a missing file is reported by the read that follows
    };
    if f.starts_with(&b) {
        Ok(())
    } else {
        Err(format!(
            "{} resolves to {}, outside the glTF's folder {}",
            file.display(),
            f.display(),
            b.display()
        ))
    }
}

/// Checks an accessor before the `gltf` reader touches it: its element type, and a count in
/// `1 ..= max`. The reader bounds-checks the bytes itself (returning `None`), and `read_all`
/// checks that it returned `count` elements.
fn check_accessor(
    cx: &Ctx<'_>,
    mesh: &str,
    field: &str,
    a: &gltf::Accessor<'_>,
    dims: Dimensions,
    types: &[DataType],
    max: u64,
) -> Result<usize> {
    if a.dimensions() != dims || !types.contains(&a.data_type()) {
        return Err(cx.err(
            mesh,
            field,
            format!(
                "accessor {} is {:?} of {:?}; needs {dims:?} of {types:?}",
                a.index(),
                a.dimensions(),
                a.data_type()
            ),
        ));
    }
    let n = a.count() as u64;
    if n == 0 || n > max {
        return Err(cx.err(
            mesh,
            field,
            format!(
                "accessor {} has {n} elements; allowed 1 ..= {max}",
                a.index()
            ),
        ));
    }
    if a.view().is_none() && a.sparse().is_none() {
        return Err(cx.err(mesh, field, format!("accessor {} has no data", a.index())));
    }
    Ok(n as usize)
}

fn read_all<T>(
    cx: &Ctx<'_>,
    mesh: &str,
    field: &str,
    n: usize,
    iter: Option<impl Iterator<Item = T>>,
) -> Result<Vec<T>> {
    let v: Vec<T> = iter
        .ok_or_else(|| {
            cx.err(
                mesh,
                field,
                "accessor bytes lie outside their buffer (truncated)",
            )
        })?
        .take(n + 1)
        .collect();
    if v.len() != n {
        return Err(cx.err(
            mesh,
            field,
            format!("{} elements readable of {n} (truncated)", v.len()),
        ));
    }
    Ok(v)
}

/// Appends one primitive to `out`; returns whether it had tangents.
fn read_primitive(
    cx: &Ctx<'_>,
    mesh: &str,
    prim: &gltf::Primitive<'_>,
    world: Mat4,
    buffers: &[Vec<u8>],
    out: &mut Mesh,
) -> Result<bool> {
    let at = |f: &str| format!("primitives[{}].{f}", prim.index());
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(cx.err(
            mesh,
            &at("mode"),
            format!("{:?}; only triangle lists carry fur", prim.mode()),
        ));
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|v| &v[..]));
    let f32s = [DataType::F32];
    let pos_a = prim
        .get(&Semantic::Positions)
        .ok_or_else(|| cx.err(mesh, &at("POSITION"), "missing"))?;
    let base = out.positions.len() as u64;
    let n = check_accessor(
        cx,
        mesh,
        &at("POSITION"),
        &pos_a,
        Dimensions::Vec3,
        &f32s,
        MAX_VERTICES - base.min(MAX_VERTICES),
    )?;
    let positions = read_all(cx, mesh, &at("POSITION"), n, reader.read_positions())?;
    let uv_a = prim.get(&Semantic::TexCoords(0)).ok_or_else(|| {
        cx.err(
            mesh,
            &at("TEXCOORD_0"),
            "missing; the fur tile is laid out in UV",
        )
    })?;
    check_accessor(
        cx,
        mesh,
        &at("TEXCOORD_0"),
        &uv_a,
        Dimensions::Vec2,
        &[DataType::F32, DataType::U8, DataType::U16],
        n as u64,
    )?;
    let uvs = read_all(
        cx,
        mesh,
        &at("TEXCOORD_0"),
        n,
        reader.read_tex_coords(0).map(|t| t.into_f32()),
    )?;
    // A lightmap-style second set, kept for the lit atlas (docs/characters.md).
    let uv1 = match prim.get(&Semantic::TexCoords(1)) {
        Some(a) => {
            check_accessor(
                cx,
                mesh,
                &at("TEXCOORD_1"),
                &a,
                Dimensions::Vec2,
                &[DataType::F32, DataType::U8, DataType::U16],
                n as u64,
            )?;
            Some(read_all(
                cx,
                mesh,
                &at("TEXCOORD_1"),
                n,
                reader.read_tex_coords(1).map(|t| t.into_f32()),
            )?)
        }
        None => None,
    };
    let normals = match prim.get(&Semantic::Normals) {
        Some(a) => {
            check_accessor(
                cx,
                mesh,
                &at("NORMAL"),
                &a,
                Dimensions::Vec3,
                &f32s,
                n as u64,
            )?;
            Some(read_all(cx, mesh, &at("NORMAL"), n, reader.read_normals())?)
        }
        None => None,
    };
    let tangents = match prim.get(&Semantic::Tangents) {
        Some(a) => {
            check_accessor(
                cx,
                mesh,
                &at("TANGENT"),
                &a,
                Dimensions::Vec4,
                &f32s,
                n as u64,
            )?;
            Some(read_all(
                cx,
                mesh,
                &at("TANGENT"),
                n,
                reader.read_tangents(),
            )?)
        }
        None => None,
    };
    let indices = match prim.indices() {
        Some(a) => {
            let types = [DataType::U8, DataType::U16, DataType::U32];
            let m = check_accessor(
                cx,
                mesh,
                &at("indices"),
                &a,
                Dimensions::Scalar,
                &types,
                MAX_INDICES,
            )?;
            read_all(
                cx,
                mesh,
                &at("indices"),
                m,
                reader.read_indices().map(|i| i.into_u32()),
            )?
        }
        None => (0..n as u32).collect(),
    };
    if indices.len() % 3 != 0 {
        return Err(cx.err(
            mesh,
            &at("indices"),
            format!("{} indices, not whole triangles", indices.len()),
        ));
    }
    if (out.indices.len() + indices.len()) as u64 > MAX_INDICES {
        return Err(cx.err(
            mesh,
            &at("indices"),
            format!("the file's meshes exceed {MAX_INDICES} indices"),
        ));
    }
    if let Some(i) = indices.iter().position(|&i| i as usize >= n) {
        return Err(cx.err(
            mesh,
            &at("indices"),
            format!(
                "indices[{i}] = {} is outside 0 ..< {n} (the vertex count)",
                indices[i]
            ),
        ));
    }
    let finite = |field: &str, ok: bool| -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(cx.err(mesh, &at(field), "NaN or Inf"))
        }
    };
    finite(
        "POSITION",
        positions.iter().flatten().all(|v| v.is_finite()),
    )?;
    finite("TEXCOORD_0", uvs.iter().flatten().all(|v| v.is_finite()))?;
    finite(
        "TEXCOORD_1",
        uv1.iter().flatten().flatten().all(|v| v.is_finite()),
    )?;
    finite(
        "NORMAL",
        normals.iter().flatten().flatten().all(|v| v.is_finite()),
    )?;
    finite(
        "TANGENT",
        tangents.iter().flatten().flatten().all(|v| v.is_finite()),
    )?;

    let linear = Mat3::from_mat4(world);
    let det = linear.determinant();
    if !det.is_finite() || det.abs() < 1e-20 {
        return Err(cx.err(
            mesh,
            "node transform",
            format!("singular (determinant {det})"),
        ));
    }
    let normal_m = linear.inverse().transpose();
    let p: Vec<Vec3> = positions
        .iter()
        .map(|p| world.transform_point3(Vec3::from(*p)))
        .collect();
    let normals_given = normals.is_some();
    let nrm: Vec<Vec3> = match normals {
        Some(ns) => {
            let mut v = Vec::with_capacity(n);
            for (i, x) in ns.iter().enumerate() {
                let w = (normal_m * Vec3::from(*x)).normalize_or_zero();
                if w == Vec3::ZERO {
                    return Err(cx.err(mesh, &at(&format!("NORMAL[{i}]")), "zero length"));
                }
                v.push(w);
            }
            v
        }
        None => frames::area_weighted_normals(&p, &indices).map_err(|i| {
            cx.err(
                mesh,
                &at("NORMAL (computed)"),
                format!("vertex {i} lies only on degenerate triangles"),
            )
        })?,
    };
    // glTF: without normals, a file's tangents are ignored (they were made for other normals).
    let tangents = if normals_given { tangents } else { None };
    let had_tangents = tangents.is_some();
    let tan: Vec<Vec4> = match tangents {
        Some(ts) => ts
            .iter()
            .zip(&nrm)
            .map(|(t, n)| {
                let w = if t[3] < 0.0 { -1.0 } else { 1.0 } * det.signum();
                let t = frames::orthogonal_tangent(*n, linear * Vec3::new(t[0], t[1], t[2]));
                t.extend(w)
            })
            .collect(),
        // Filled by MikkTSpace once the whole mesh is joined.
        None => vec![Vec4::new(1.0, 0.0, 0.0, 1.0); n],
    };
    out.indices.extend(indices.iter().map(|i| i + base as u32));
    out.positions.extend(p);
    out.normals.extend(nrm);
    out.tangents.extend(tan);
    // TEXCOORD_1 is kept only while every primitive so far has it.
    match uv1 {
        Some(t) if out.atlas_uvs.len() == out.uvs.len() => {
            out.atlas_uvs.extend(t.iter().map(|t| Vec2::from(*t)))
        }
        _ => out.atlas_uvs.clear(),
    }
    out.uvs.extend(uvs.iter().map(|t| Vec2::from(*t)));
    Ok(had_tangents)
}
