//! Fins: one quad per mesh edge, standing on it along the vertex normals to the fur height,
//! textured by the vertical slice of the fur volume under the edge and lit by the same
//! transfer as the shells (`shaders/mesh_fin.vert`, `mesh_fin.frag`; no geometry shader).
//!
//! A fin's opacity comes from its two faces' `d = eye · N` ([`fin_opacity`], twin of
//! `fin_opacity` in `shaders/include/fin.glsl`): 1 at a true silhouette (the signs differ), else
//! falling linearly from 1 to 0 as `min |d|` grows from 0 to `fade`, so fins fade in before the
//! silhouette instead of popping; a boundary edge has one face and uses its `|d|`. A fin of
//! opacity 0 is collapsed in the vertex shader (no fragments). Fins are drawn after the skin
//! and before the shells, blended, depth-tested without depth writes
//! ([docs/fins-lod-shading.md]).
//!
//! [docs/fins-lod-shading.md]: ../../../docs/fins-lod-shading.md

use ash::vk;
use glam::Vec3;

use crate::error::Result;
use crate::gpu::memory::Buffer;
use crate::gpu::Context;
use crate::mesh::edges::{self, Edge, NO_FACE};
pub use crate::render::fins::{face_dot, fin_opacity};

/// The opacity of `edge`'s fin over `positions` (world space) seen from `eye`.
pub fn edge_opacity(eye: Vec3, positions: &[Vec3], edge: &Edge, fade: f32) -> f32 {
    let p = |v: u32| positions[v as usize];
    let (a, b) = (p(edge.a), p(edge.b));
    let e = (eye - 0.5 * (a + b)).normalize_or_zero();
    let d0 = face_dot(e, a, b, p(edge.c0));
    let d1 = (edge.c1 != NO_FACE).then(|| face_dot(e, b, a, p(edge.c1)));
    fin_opacity(d0, d1, fade)
}

/// The fins' records on the GPU (`uvec4 a, b, c0, c1` per edge, host-visible).
pub(super) struct FinRecords {
    pub(super) buffer: Buffer,
    pub(super) count: u32,
}

impl FinRecords {
    /// The edges of `indices` over `positions` ([`edges::edges`]) as a storage buffer; with
    /// `clusters` (the sorted order), grouped by the cluster of each edge's first face, with
    /// each cluster's `(first, count)` of them (else no ranges).
    pub(super) fn new(
        ctx: &Context,
        positions: &[Vec3],
        indices: &[u32],
        clusters: Option<&crate::mesh::clusters::Clusters>,
    ) -> Result<(FinRecords, Vec<(u32, u32)>)> {
        let edges = edges::edges(positions, indices);
        let (records, ranges) = match clusters {
            Some(c) => super::sorted::group_fins(&edges, indices, c),
            None => (edges.iter().map(Edge::record).collect(), vec![]),
        };
        // One record at least: a zero-sized buffer is invalid (an empty mesh draws no fins).
        let bytes: Vec<u8> = if records.is_empty() {
            vec![0; 16]
        } else {
            bytemuck::cast_slice(&records).to_vec()
        };
        let buffer = ctx.create_upload(
            "furprt mesh fin records",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &bytes,
        )?;
        let fins = FinRecords {
            buffer,
            count: records.len() as u32,
        };
        Ok((fins, ranges))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    #[test]
    fn silhouettes_are_opaque_face_on_edges_bare_and_the_ramp_is_monotone() {
        // A true silhouette: the faces' signs differ.
        assert_eq!(fin_opacity(0.3, Some(-0.2), 0.25), 1.0);
        assert_eq!(fin_opacity(-0.9, Some(0.0), 0.25), 1.0);
        // Face-on: no fin.
        assert_eq!(fin_opacity(0.9, Some(0.8), 0.25), 0.0);
        assert_eq!(fin_opacity(-0.9, Some(-0.95), 0.25), 0.0);
        // The ramp: continuous at 0 (meets the silhouette's 1) and at `fade` (meets 0), and
        // monotone in between.
        let ramp: Vec<f32> = (0..=100)
            .map(|i| fin_opacity(0.8, Some(i as f32 * 0.003), 0.25))
            .collect();
        assert_eq!(ramp[0], 1.0);
        assert!(ramp.windows(2).all(|w| w[1] <= w[0] && w[0] - w[1] < 0.013));
        assert_eq!(*ramp.last().unwrap(), 0.0);
        // A boundary edge fades with its one face.
        assert_eq!(fin_opacity(0.0, None, 0.25), 1.0);
        assert_eq!(fin_opacity(0.5, None, 0.25), 0.0);
    }

    /// A closed convex mesh (a torus's outer half is not convex, so a UV sphere built here),
    /// seen from many directions with `fade = 0`: the fins at full opacity are exactly the
    /// silhouette edges (one face toward the eye, one away), and no other fin shows.
    #[test]
    fn a_convex_mesh_has_fins_on_exactly_its_silhouette() {
        let sphere = uv_sphere(16, 10);
        let edges = edges::edges(&sphere.positions, &sphere.indices);
        let p = |v: u32| sphere.positions[v as usize];
        let front = |eye: Vec3, a: Vec3, b: Vec3, c: Vec3| (b - a).cross(c - a).dot(eye - a) > 0.0;
        let mut silhouettes = 0;
        for k in 0..40 {
            let t = k as f32 * 0.7;
            let eye = 7.0
                * Vec3::new(
                    t.cos() * (0.3 * t).cos(),
                    t.sin() * (0.3 * t).cos(),
                    (0.3 * t).sin(),
                );
            for e in &edges {
                let f0 = front(eye, p(e.a), p(e.b), p(e.c0));
                let f1 = front(eye, p(e.b), p(e.a), p(e.c1));
                let o = edge_opacity(eye, &sphere.positions, e, 0.0);
                if f0 != f1 {
                    silhouettes += 1;
                    assert_eq!(o, 1.0, "a silhouette edge without a full fin: {e:?}");
                } else {
                    assert_eq!(o, 0.0, "a fin off the silhouette: {e:?}");
                }
            }
        }
        assert!(silhouettes > 40 * 16, "{silhouettes}");
    }

    /// A closed UV sphere of radius 1 (poles shared, seams welded by [`edges::edges`]).
    fn uv_sphere(segments: u32, rings: u32) -> Mesh {
        let mut m = Mesh::plane(1.0, 1).unwrap();
        m.positions.clear();
        m.indices.clear();
        let tau = std::f32::consts::TAU;
        for j in 0..=rings {
            let v = std::f32::consts::PI * j as f32 / rings as f32;
            for i in 0..=segments {
                let u = tau * i as f32 / segments as f32;
                let pos = if j == 0 || j == rings {
                    Vec3::new(0.0, 0.0, v.cos())
                } else {
                    Vec3::new(v.sin() * u.cos(), v.sin() * u.sin(), v.cos())
                };
                m.positions.push(pos);
            }
        }
        let stride = segments + 1;
        for j in 0..rings {
            for i in 0..segments {
                let (a, b) = (j * stride + i, j * stride + i + 1);
                let (c, d) = (a + stride, b + stride);
                if j != 0 {
                    m.indices.extend([a, c, b]);
                }
                if j != rings - 1 {
                    m.indices.extend([b, c, d]);
                }
            }
        }
        m
    }
}
