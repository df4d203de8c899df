//! Spatially coherent clusters of a mesh's triangles (meshlets), the unit the sorted order packs
//! into each frame's depth slabs (`render::mesh`'s `sorted.rs`; docs/meshes.md, "Three orders").
//!
//! # How they are grown
//! Triangles are joined across shared edges (vertices welded by position, as
//! [`super::edges`] welds them, so UV seams and hard edges do not split a cluster). A cluster
//! starts from a seed: the unassigned triangle next to the previous cluster with the fewest
//! unassigned neighbours (corners first), else the first unassigned one. It grows one triangle
//! at a time. Among the unassigned triangles that touch it, it takes the one nearest the
//! cluster's centroid, where the normal's turn from the cluster's mean normal counts as
//! distance (`NORMAL_WEIGHT`) and each neighbour already taken counts against it
//! (`FILL_WEIGHT`, so gaps fill first). A triangle never joins when it is more than 45° off
//! the seed's normal (`MIN_COS`) or farther from the seed than `REACH` radii of a disc of
//! `max_triangles` triangles of the mesh's mean area. Growth stops at `max_triangles` or when
//! no triangle may join. So a cluster is connected and compact, and faces one way.
//! Deterministic: no randomness, ties broken by triangle index.
//!
//! Invariants: every triangle is in exactly one cluster; each cluster holds 1 to
//! `max_triangles` triangles; each cluster's sphere holds its triangles' vertices; every
//! triangle's normal is within 90° of its cluster's axis (all lie within 45° of the seed's, and
//! so does their mean), so no cluster faces itself.

use std::collections::{BTreeSet, HashMap};

use glam::Vec3;

use super::Mesh;
use crate::error::{Error, Result};

/// The triangles a cluster may hold at most, by default.
pub const DEFAULT_MAX_TRIANGLES: usize = 128;

/// The range `max_triangles` may take.
pub const MAX_TRIANGLES_RANGE: std::ops::RangeInclusive<usize> = 1..=4096;

/// How much a triangle's turn from the cluster's mean normal counts against it, in cluster
/// radii per unit of `1 − cos`.
const NORMAL_WEIGHT: f32 = 2.0;

/// A triangle joins a cluster only within 45° of its seed's normal. Then every normal of the
/// cluster, and their mean, lie in that 45° cone, so each is within 90° of the mean: a cluster
/// on a thin part (a leg, a tail) stops before it wraps around it and faces itself.
const MIN_COS: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// A triangle joins a cluster only within this many radii of a disc of `max_triangles`
/// triangles of the mesh's mean area from the seed (centroid to centroid): a seed grows a
/// disc beside it, so large flat regions of big triangles still make small clusters.
const REACH: f32 = 2.5;

/// How much each of a triangle's neighbours already taken (by this cluster or another) counts
/// for it, in cluster radii: gaps and corners are filled first, so growth leaves no slivers.
const FILL_WEIGHT: f32 = 1.0;

/// A triangle list: what clusters are grown over.
struct Triangles<'a> {
    positions: &'a [Vec3],
    indices: &'a [u32],
}

impl Triangles<'_> {
    fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// One cluster: its triangles are `order[first..first + count]` of [`Clusters::order`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cluster {
    pub first: u32,
    pub count: u32,
    /// A sphere holding every vertex of its triangles (the bounding box's centre).
    pub centre: Vec3,
    pub radius: f32,
    /// The unit mean of its triangles' area-weighted normals, and the cosine of the widest
    /// angle a triangle's normal makes with it (the normal cone).
    pub axis: Vec3,
    pub cone_cos: f32,
}

/// A mesh's clusters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clusters {
    /// Triangle indices (into the mesh's `indices / 3`), cluster after cluster.
    pub order: Vec<u32>,
    pub clusters: Vec<Cluster>,
}

impl Clusters {
    /// Grows the clusters of `mesh` (module doc), each of at most `max_triangles` triangles.
    pub fn build(mesh: &Mesh, max_triangles: usize) -> Result<Clusters> {
        Clusters::of_triangles(&mesh.positions, &mesh.indices, max_triangles)
    }

    /// [`Clusters::build`] over a triangle list: `indices` (three per triangle) into
    /// `positions`.
    pub fn of_triangles(
        positions: &[Vec3],
        indices: &[u32],
        max_triangles: usize,
    ) -> Result<Clusters> {
        if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(Error::Argument {
                field: "Clusters::of_triangles indices",
                value: format!("index {i}"),
                allowed: format!("below the {} positions", positions.len()),
            });
        }
        let mesh = &Triangles { positions, indices };
        if !MAX_TRIANGLES_RANGE.contains(&max_triangles) {
            return Err(Error::Argument {
                field: "Clusters::build max_triangles",
                value: max_triangles.to_string(),
                allowed: format!(
                    "{}..={}",
                    MAX_TRIANGLES_RANGE.start(),
                    MAX_TRIANGLES_RANGE.end()
                ),
            });
        }
        let tris = mesh.triangle_count();
        let tri = |t: usize| {
            let i = &mesh.indices[3 * t..3 * t + 3];
            [0, 1, 2].map(|k| mesh.positions[i[k] as usize])
        };
        let centroids: Vec<Vec3> = (0..tris)
            .map(|t| tri(t).iter().sum::<Vec3>() / 3.0)
            .collect();
        // Area-weighted normals (twice the area) and unit normals.
        let crosses: Vec<Vec3> = (0..tris)
            .map(|t| {
                let [a, b, c] = tri(t);
                (b - a).cross(c - a)
            })
            .collect();
        let unit: Vec<Vec3> = crosses.iter().map(|n| n.normalize_or_zero()).collect();
        let neighbours = face_neighbours(mesh);
        // A disc of `max_triangles` triangles of the mean area has radius √(N a / π).
        let mean_area = crosses.iter().map(|n| 0.5 * n.length()).sum::<f32>() / tris.max(1) as f32;
        let disc = (max_triangles as f32 * mean_area / std::f32::consts::PI).sqrt();
        let reach = REACH * disc;

        let mut st = State {
            assigned: vec![false; tris],
            order: Vec::with_capacity(tris),
            frontier: BTreeSet::new(),
            sum_c: Vec3::ZERO,
            sum_n: Vec3::ZERO,
        };
        let mut clusters = vec![];
        let mut next_unassigned = 0;
        // Unassigned triangles that touch the last cluster: the next seed's candidates.
        let mut border: BTreeSet<u32> = BTreeSet::new();
        while st.order.len() < tris {
            // The border triangle with the fewest unassigned neighbours: corners first, so
            // growth leaves no slivers behind.
            let free = |t: u32| {
                neighbours[t as usize]
                    .iter()
                    .filter(|&&n| !st.assigned[n as usize])
                    .count()
            };
            let pick = border
                .iter()
                .filter(|&&t| !st.assigned[t as usize])
                .min_by_key(|&&t| (free(t), t));
            let seed = match pick {
                Some(&t) => t as usize,
                None => {
                    while st.assigned[next_unassigned] {
                        next_unassigned += 1;
                    }
                    next_unassigned
                }
            };
            let first = st.order.len();
            st.frontier.clear();
            st.sum_c = Vec3::ZERO;
            st.sum_n = Vec3::ZERO;
            let mut radius = 0.0f32;
            st.take(seed, &centroids, &crosses, &neighbours);
            while st.order.len() - first < max_triangles {
                let count = (st.order.len() - first) as f32;
                let centre = st.sum_c / count;
                let axis = st.sum_n.normalize_or_zero();
                let scale = radius.max(f32::MIN_POSITIVE);
                let best = st
                    .frontier
                    .iter()
                    .filter(|&&t| {
                        unit[t as usize].dot(unit[seed]) >= MIN_COS
                            && centroids[t as usize].distance(centroids[seed]) <= reach
                    })
                    .map(|&t| {
                        let t = t as usize;
                        let taken = neighbours[t]
                            .iter()
                            .filter(|&&n| st.assigned[n as usize])
                            .count() as f32;
                        let d = centroids[t].distance(centre)
                            + NORMAL_WEIGHT * scale * (1.0 - unit[t].dot(axis))
                            - FILL_WEIGHT * scale * taken;
                        (d, t)
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let Some((_, t)) = best else {
                    break;
                };
                radius = radius.max(centroids[t].distance(centre));
                st.take(t, &centroids, &crosses, &neighbours);
            }
            border = std::mem::take(&mut st.frontier);
            clusters.push(bounds(mesh, &st.order[first..], first, &crosses, &unit));
        }
        Ok(Clusters {
            order: st.order,
            clusters,
        })
    }
}

/// A growing cluster's state: which triangles are taken, the order so far, the unassigned
/// triangles touching the cluster, and its sums of centroids and of area-weighted normals.
struct State {
    assigned: Vec<bool>,
    order: Vec<u32>,
    frontier: BTreeSet<u32>,
    sum_c: Vec3,
    sum_n: Vec3,
}

impl State {
    /// Adds triangle `t` to the growing cluster.
    fn take(&mut self, t: usize, centroids: &[Vec3], crosses: &[Vec3], neighbours: &[Vec<u32>]) {
        self.assigned[t] = true;
        self.order.push(t as u32);
        self.frontier.remove(&(t as u32));
        self.sum_c += centroids[t];
        self.sum_n += crosses[t];
        for &n in &neighbours[t] {
            if !self.assigned[n as usize] {
                self.frontier.insert(n);
            }
        }
    }
}

/// The cluster of triangles `members`, which start at `first` in the order.
fn bounds(
    mesh: &Triangles<'_>,
    members: &[u32],
    first: usize,
    crosses: &[Vec3],
    unit: &[Vec3],
) -> Cluster {
    let verts = || {
        members.iter().flat_map(|&t| {
            let t = t as usize;
            mesh.indices[3 * t..3 * t + 3]
                .iter()
                .map(|&i| mesh.positions[i as usize])
        })
    };
    let (lo, hi) = verts().fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(p), h.max(p)));
    let centre = 0.5 * (lo + hi);
    let radius = verts().map(|p| p.distance(centre)).fold(0.0f32, f32::max);
    let axis = members
        .iter()
        .map(|&t| crosses[t as usize])
        .sum::<Vec3>()
        .normalize_or_zero();
    let cone_cos = members
        .iter()
        .map(|&t| unit[t as usize].dot(axis))
        .fold(1.0f32, f32::min);
    Cluster {
        first: first as u32,
        count: members.len() as u32,
        centre,
        radius,
        axis,
        cone_cos,
    }
}

/// For every triangle, the triangles that share an edge with it (vertices welded by
/// position), in index order.
fn face_neighbours(mesh: &Triangles<'_>) -> Vec<Vec<u32>> {
    let welded = super::edges::weld(mesh.positions);
    let mut by_edge: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
        for k in 0..3 {
            let (a, b) = (welded[tri[k] as usize], welded[tri[(k + 1) % 3] as usize]);
            by_edge
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(t as u32);
        }
    }
    let mut out = vec![BTreeSet::new(); mesh.triangle_count()];
    for faces in by_edge.values() {
        for &f in faces {
            for &g in faces {
                if f != g {
                    out[f as usize].insert(g);
                }
            }
        }
    }
    out.into_iter().map(|s| s.into_iter().collect()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle once, each cluster within the size and its sphere around its vertices.
    fn check_partition(mesh: &Mesh, c: &Clusters, max: usize) {
        let mut seen = vec![0u32; mesh.triangle_count()];
        let mut next = 0;
        for k in &c.clusters {
            assert_eq!(k.first as usize, next);
            assert!(k.count >= 1 && k.count as usize <= max, "{}", k.count);
            next += k.count as usize;
            for &t in &c.order[k.first as usize..next] {
                seen[t as usize] += 1;
                for &i in &mesh.indices[3 * t as usize..3 * t as usize + 3] {
                    let d = mesh.positions[i as usize].distance(k.centre);
                    assert!(d <= k.radius * (1.0 + 1e-5) + 1e-6, "{d} > {}", k.radius);
                }
            }
        }
        assert_eq!(next, mesh.triangle_count());
        assert!(seen.iter().all(|&n| n == 1));
    }

    /// On a plane of 64 × 64 unit quads (8192 triangles) clusters of 128 triangles are
    /// compact: the best is an 8 × 8-quad square, radius 4√2 ≈ 5.66 (its corner from its
    /// centre); a cluster grown as a strip of 64 quads would reach 32. Every cluster stays
    /// within 1.25× the square's radius on average and 1.5× at worst.
    #[test]
    fn clusters_on_a_plane_are_compact_squares() {
        let mesh = Mesh::plane(32.0, 64).unwrap();
        let c = Clusters::build(&mesh, 128).unwrap();
        check_partition(&mesh, &c, 128);
        let square = 4.0 * 2f32.sqrt();
        let mean = c.clusters.iter().map(|k| k.radius).sum::<f32>() / c.clusters.len() as f32;
        let worst = c.clusters.iter().map(|k| k.radius).fold(0.0, f32::max);
        assert!(mean <= 1.25 * square, "mean radius {mean}");
        assert!(worst <= 1.5 * square, "worst radius {worst}");
        let under = c.clusters.iter().filter(|k| k.count < 32).count();
        println!(
            "{} clusters, {under} under 32 triangles; radius mean {mean:.2}, worst {worst:.2} (the square's {square:.2})",
            c.clusters.len()
        );
        // 8192 / 128 = 64 clusters at the fewest; the pockets growth leaves add some.
        assert!(
            c.clusters.len() >= 64 && c.clusters.len() <= 80,
            "{}",
            c.clusters.len()
        );
        assert!(c
            .clusters
            .iter()
            .all(|k| k.cone_cos > 0.9999 && k.axis.z > 0.9999));
    }

    /// On the torus (a closed surface, UV seams split its vertices) each cluster faces one
    /// way: its normal cone is narrower than a hemisphere, so none folds over itself; and the
    /// seams do not stop growth (clusters across them exist).
    #[test]
    fn clusters_on_the_torus_face_one_way_and_cross_the_seams() {
        let mesh = Mesh::torus(1.0, 0.35, 96, 48).unwrap();
        let c = Clusters::build(&mesh, 128).unwrap();
        check_partition(&mesh, &c, 128);
        let widest = c.clusters.iter().map(|k| k.cone_cos).fold(1.0, f32::min);
        println!(
            "torus: {} triangles, {} clusters, widest cone {:.0}°",
            mesh.triangle_count(),
            c.clusters.len(),
            widest.acos().to_degrees()
        );
        assert!(
            widest > 0.0,
            "a cluster's normals span {}°",
            widest.acos().to_degrees()
        );
        // A cluster holding triangles on both sides of the u seam (u near 0 and near 1).
        let across = c.clusters.iter().any(|k| {
            let tris = &c.order[k.first as usize..(k.first + k.count) as usize];
            let us = tris
                .iter()
                .map(|&t| mesh.uvs[mesh.indices[3 * t as usize] as usize].x);
            let (lo, hi) = us.fold((1.0f32, 0.0f32), |(l, h), u| (l.min(u), h.max(u)));
            lo < 0.05 && hi > 0.95
        });
        assert!(across, "no cluster crosses the u seam");
    }

    /// Two meshes apart never share a cluster (clusters are connected), and a cluster of one
    /// triangle each is the mesh's triangles one by one.
    #[test]
    fn separate_parts_never_share_a_cluster() {
        let mut mesh = Mesh::torus(1.0, 0.3, 24, 12).unwrap();
        let one = mesh.triangle_count();
        let mut other = Mesh::torus(1.0, 0.3, 24, 12).unwrap();
        for p in &mut other.positions {
            p.x += 0.5;
            p.z += 0.05;
        }
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(other.positions);
        mesh.normals.extend(other.normals);
        mesh.tangents.extend(other.tangents);
        mesh.uvs.extend(other.uvs);
        mesh.indices.extend(other.indices.iter().map(|i| i + base));
        let c = Clusters::build(&mesh, 64).unwrap();
        check_partition(&mesh, &c, 64);
        for k in &c.clusters {
            let tris = &c.order[k.first as usize..(k.first + k.count) as usize];
            let firsts = tris.iter().filter(|&&t| (t as usize) < one).count();
            assert!(
                firsts == 0 || firsts == tris.len(),
                "a cluster spans both tori"
            );
        }
        let single = Clusters::build(&mesh, 1).unwrap();
        check_partition(&mesh, &single, 1);
        assert_eq!(single.clusters.len(), mesh.triangle_count());
        let e = Clusters::build(&mesh, 0).unwrap_err().to_string();
        assert!(e.contains("max_triangles") && e.contains("1..=4096"), "{e}");
    }

    /// The built-in creature (several parts: body, legs, head; hard edges, a skin): every
    /// cluster faces one way and lies on one part of the body, so its sphere is small against
    /// the creature. Its curved parts and small triangles need more clusters than its count
    /// alone would (117 against the fewest 30 on 2026-12-24): at least 16 triangles a
    /// cluster on average, so a draw per cluster stays cheap.
    #[test]
    fn clusters_on_the_creature_are_small_and_face_one_way() {
        let mesh = super::super::Character::creature().unwrap().bind;
        let c = Clusters::build(&mesh, DEFAULT_MAX_TRIANGLES).unwrap();
        check_partition(&mesh, &c, DEFAULT_MAX_TRIANGLES);
        let fewest = mesh.triangle_count().div_ceil(DEFAULT_MAX_TRIANGLES);
        let widest = c.clusters.iter().map(|k| k.cone_cos).fold(1.0, f32::min);
        let largest = c.clusters.iter().map(|k| k.radius).fold(0.0, f32::max);
        let extent = mesh.bounding_diagonal() as f32;
        println!(
            "creature: {} triangles, {} clusters (fewest {fewest}), widest cone {:.0}°, largest radius {:.3} of a diagonal {extent:.3}",
            mesh.triangle_count(),
            c.clusters.len(),
            widest.acos().to_degrees(),
            largest
        );
        // Each cluster is one draw of the sorted order: at least 16 triangles a draw on average.
        assert!(
            c.clusters.len() * 16 <= mesh.triangle_count(),
            "{}",
            c.clusters.len()
        );
        assert!(widest > 0.0);
        assert!(largest < 0.25 * extent, "{largest} of {extent}");
    }
}
