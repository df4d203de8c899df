//! Edge adjacency for fins: every edge of a triangle list with the third vertex of each of its
//! (at most two) faces. Vertices are welded by position (within 10⁻⁶ of the mesh's extent), so
//! an edge along a UV seam (split vertices at one position, up to rounding) is one edge with two
//! faces, not two boundary edges.

use std::collections::HashMap;

use glam::Vec3;

/// `c1` of an edge with one face (a boundary).
pub const NO_FACE: u32 = u32::MAX;

/// One edge: `a → b` in the winding of its first face, whose third vertex is `c0`; `c1` is the
/// third vertex of the second face (which runs `b → a`), or [`NO_FACE`]. Indices are the
/// mesh's own vertices (so a host's animated buffers move the fins with the mesh).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    pub a: u32,
    pub b: u32,
    pub c0: u32,
    pub c1: u32,
}

impl Edge {
    /// The GPU record (`uvec4` in `shaders/mesh_fin.vert`).
    pub fn record(&self) -> [u32; 4] {
        [self.a, self.b, self.c0, self.c1]
    }
}

/// For every vertex, the first vertex within `10⁻⁶ ×` the mesh's extent of it (itself if none
/// comes before): a grid of cells that size, each vertex compared with the 27 cells around it.
pub(crate) fn weld(positions: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    let eps = (1e-6 * (hi - lo).max_element()).max(f32::MIN_POSITIVE);
    let cell = |p: Vec3| ((p - lo) / eps).floor().as_ivec3().to_array();
    let mut grid: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
    let mut out = Vec::with_capacity(positions.len());
    for (i, p) in positions.iter().enumerate() {
        let c = cell(*p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let k = [c[0] + dx, c[1] + dy, c[2] + dz];
                    for &j in grid.get(&k).into_iter().flatten() {
                        if (positions[j as usize] - *p).abs().max_element() <= eps {
                            found = Some(out[j as usize]);
                            break 'search;
                        }
                    }
                }
            }
        }
        out.push(found.unwrap_or(i as u32));
        grid.entry(c).or_default().push(i as u32);
    }
    out
}

/// Every edge of the triangles `indices` over `positions`, in the order the triangles first
/// use them. An edge of more than two faces (non-manifold) keeps its first two.
pub fn edges(positions: &[Vec3], indices: &[u32]) -> Vec<Edge> {
    let welded = weld(positions);
    let key = |v: u32| welded[v as usize];
    let mut seen: HashMap<(u32, u32), usize> = HashMap::new();
    let mut out: Vec<Edge> = vec![];
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let (ka, kb) = (key(a), key(b));
            let id = (ka.min(kb), ka.max(kb));
            match seen.get(&id) {
                Some(&i) if out[i].c1 == NO_FACE => out[i].c1 = c,
                Some(_) => {}
                None => {
                    seen.insert(id, out.len());
                    out.push(Edge {
                        a,
                        b,
                        c0: c,
                        c1: NO_FACE,
                    });
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    /// A closed mesh (the torus, whose UV seams split vertices) has E = 3F/2 edges, each with
    /// two faces; a plane of n×n quads has 3n² + 2n edges, 4n of them on the boundary.
    #[test]
    fn closed_meshes_have_two_faces_per_edge_and_planes_a_boundary() {
        let torus = Mesh::torus(1.0, 0.4, 24, 12).unwrap();
        let e = edges(&torus.positions, &torus.indices);
        assert_eq!(e.len(), torus.indices.len() / 2);
        assert!(e.iter().all(|e| e.c1 != NO_FACE));
        for n in [1u32, 4] {
            let plane = Mesh::plane(5.0, n).unwrap();
            let e = edges(&plane.positions, &plane.indices);
            assert_eq!(e.len() as u32, 3 * n * n + 2 * n, "{n}×{n}");
            let boundary = e.iter().filter(|e| e.c1 == NO_FACE).count() as u32;
            assert_eq!(boundary, 4 * n);
        }
    }

    /// Each edge's faces are the triangles that contain it: `a, b, c0` is a triangle of the
    /// list (in its winding) and so is `b, a, c1` (positions compared to 10⁻⁵, for welded
    /// seams).
    #[test]
    fn the_faces_recorded_are_the_edges_own_triangles() {
        let torus = Mesh::torus(1.0, 0.4, 12, 8).unwrap();
        let p = |v: u32| torus.positions[v as usize];
        let tris: Vec<[Vec3; 3]> = torus
            .indices
            .chunks_exact(3)
            .map(|t| [p(t[0]), p(t[1]), p(t[2])])
            .collect();
        let same = |a: Vec3, b: Vec3| (a - b).length() < 1e-5;
        let has = |x: Vec3, y: Vec3, z: Vec3| {
            tris.iter().any(|t| {
                (0..3).any(|k| same(t[k], x) && same(t[(k + 1) % 3], y) && same(t[(k + 2) % 3], z))
            })
        };
        for e in edges(&torus.positions, &torus.indices) {
            assert!(has(p(e.a), p(e.b), p(e.c0)), "{e:?}");
            assert!(has(p(e.b), p(e.a), p(e.c1)), "{e:?}");
        }
    }
}
