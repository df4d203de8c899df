//! Surface frames a mesh file may lack: area-weighted vertex normals, and tangents by
//! MikkTSpace (the `mikktspace` crate), the convention of the tools artists paint fur
//! direction in.

use std::collections::HashMap;

use glam::{Vec3, Vec4};

use super::{Mesh, MAX_VERTICES};

/// Vertex normals as the sum of the incident triangles' `(b − a) × (c − a)` (twice their
/// area, so larger triangles weigh more), normalised. Vertices at the same position (to a
/// millionth of the mesh's size) share the sum, so a UV seam, where a file duplicates its
/// vertices, stays smooth. A vertex on no triangle gets `+z` (it is never drawn); `Err(i)`:
/// vertex `i` lies only on degenerate triangles.
///
/// glTF asks for flat normals when a file has none; fur lit per facet shows the facets, so
/// furprt smooths instead (docs/meshes.md).
pub fn area_weighted_normals(p: &[Vec3], indices: &[u32]) -> Result<Vec<Vec3>, usize> {
    let group = weld(p);
    let mut sum = vec![Vec3::ZERO; p.len()];
    let mut used = vec![false; p.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| t[k] as usize);
        let n = (p[b] - p[a]).cross(p[c] - p[a]);
        for v in [a, b, c] {
            sum[group[v]] += n;
            used[v] = true;
        }
    }
    (0..p.len())
        .map(|i| (i, sum[group[i]], used[i]))
        .map(|(i, n, used)| match (n.try_normalize(), used) {
            (Some(n), true) => Ok(n),
            (None, true) => Err(i),
            (_, false) => Ok(Vec3::Z),
        })
        .collect()
}

/// For each vertex, the first vertex at its position (to a millionth of the mesh's
/// bounding-box diagonal, on a grid, so the same bytes on any machine): the groups a UV seam or
/// a hard edge splits a surface point into.
pub fn weld(p: &[Vec3]) -> Vec<usize> {
    let (lo, hi) = p
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let cell = ((hi - lo).length() * 1e-6).max(f32::MIN_POSITIVE);
    let mut first: HashMap<[i64; 3], usize> = HashMap::new();
    p.iter()
        .enumerate()
        .map(|(i, v)| {
            let k = ((*v - lo) / cell).round().as_i64vec3().to_array();
            *first.entry(k).or_insert(i)
        })
        .collect()
}

/// `t` made orthogonal to the unit normal `n` (Gram–Schmidt) and unit; when `t` is parallel to
/// `n` (or zero), a fixed unit vector orthogonal to `n`.
pub fn orthogonal_tangent(n: Vec3, t: Vec3) -> Vec3 {
    (t - n * n.dot(t))
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector())
}

struct Corners<'a> {
    mesh: &'a Mesh,
    /// Per triangle corner (`3·face + vert`): MikkTSpace's tangent and sign.
    out: Vec<Vec4>,
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.mesh.indices[face * 3 + vert] as usize].into()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.mesh.indices[face * 3 + vert] as usize].into()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.mesh.uvs[self.mesh.indices[face * 3 + vert] as usize].into()
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.out[face * 3 + vert] = Vec4::from(tangent);
    }
}

/// Replaces the tangents of the vertices not `given` by MikkTSpace's. MikkTSpace gives a
/// tangent per triangle corner; corners of one vertex that disagree (a UV seam or mirror)
/// split the vertex, so the mesh may gain vertices: the result names, for each vertex added
/// (in order, after the mesh's first ones), the vertex it copies.
pub fn generate_tangents(mesh: &mut Mesh, given: &[bool]) -> Result<Vec<u32>, String> {
    let mut c = Corners {
        mesh,
        out: vec![Vec4::ZERO; mesh.indices.len()],
    };
    if !mikktspace::generate_tangents(&mut c) {
        return Err("the geometry is unsuitable (no faces)".into());
    }
    let corners = c.out;
    let mut assigned: Vec<Option<Vec4>> = vec![None; mesh.positions.len()];
    let mut splits: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    let mut sources = vec![];
    // The tangents of the copies, which are appended after the loop.
    let mut copied = vec![];
    let first = mesh.positions.len();
    for (k, t) in corners.into_iter().enumerate() {
        let v = mesh.indices[k] as usize;
        if given[v] {
            continue;
        }
        let n = mesh.normals[v];
        let w = if t.w < 0.0 { -1.0 } else { 1.0 };
        let t = orthogonal_tangent(n, t.truncate()).extend(w);
        match assigned[v] {
            None => {
                assigned[v] = Some(t);
                mesh.tangents[v] = t;
            }
            Some(a) if a.w == t.w && a.truncate().dot(t.truncate()) > 0.9999 => {}
            Some(_) => {
                let key = (v as u32, t.to_array().map(f32::to_bits));
                let next = (first + sources.len()) as u32;
                let idx = *splits.entry(key).or_insert(next);
                if idx == next {
                    if next as u64 >= MAX_VERTICES {
                        return Err(format!("splitting seams exceeds {MAX_VERTICES} vertices"));
                    }
                    sources.push(v as u32);
                    copied.push(t);
                }
                mesh.indices[k] = idx;
            }
        }
    }
    // A copy keeps everything of the vertex it copies but its tangent.
    mesh.extend_copies(&sources);
    mesh.tangents[first..].copy_from_slice(&copied);
    Ok(sources)
}
