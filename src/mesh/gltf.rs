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
//! mesh was loaded from a path). Every failure is one [`Error::Gltf`] naming the file, the
//! mesh and the field. Nothing is written.

use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Semantic;

use super::{frames, Mesh, MAX_VERTICES};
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
        if path.is_dir() {
            return Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a directory, expected a .gltf or .glb file",
                ),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let base = path.parent().unwrap_or(Path::new("."));
        decode(&bytes, path, Some(base))
    }

    /// Decodes glTF bytes (JSON or GLB) whose buffers are all inside them (the GLB binary
    /// chunk or `data:` URIs); `origin` names them in errors.
    pub fn decode_gltf(bytes: &[u8], origin: &str) -> Result<Mesh> {
        decode(bytes, &PathBuf::from(origin), None)
    }
}

fn decode(bytes: &[u8], path: &Path, base: Option<&Path>) -> Result<Mesh> {
    let cx = Ctx { path, base };
    let file = parse(&cx, bytes)?;
    let buffers = load_buffers(&cx, &file)?;
    let doc = &file.document;

    // (mesh, world transform) pairs in scene order.
    let mut placed = vec![];
    match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => {
            for node in scene.nodes() {
                walk(&cx, node, Mat4::IDENTITY, 0, &mut placed)?;
            }
        }
        None => placed.extend(doc.meshes().map(|m| (m, Mat4::IDENTITY))),
    }
    let mut out = Mesh {
        positions: vec![],
        normals: vec![],
        tangents: vec![],
        uvs: vec![],
        indices: vec![],
    };
    // Per vertex: whether its primitive brought its own tangent.
    let mut given = vec![];
    for (mesh, world) in placed {
        let name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("#{}", mesh.index()));
        for prim in mesh.primitives() {
            let had = read_primitive(&cx, &name, &prim, world, &buffers, &mut out)?;
            given.resize(out.positions.len(), had);
        }
    }
    if out.positions.is_empty() {
        return Err(cx.err("-", "meshes", "no triangle primitive in the scene"));
    }
    if given.contains(&false) {
        frames::generate_tangents(&mut out, &given)
            .map_err(|m| cx.err("-", "TANGENT (MikkTSpace)", m))?;
    }
    out.validate(&path.display().to_string())?;
    Ok(out)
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
    out: &mut Vec<(gltf::Mesh<'a>, Mat4)>,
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
        out.push((mesh, world));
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
                let file = base.join(uri);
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
    out.uvs.extend(uvs.iter().map(|t| Vec2::from(*t)));
    Ok(had_tangents)
}
