//! The shells' extrusion normal (docs/characters.md, "The extrusion normal"). At a hard edge
//! or a UV seam a file splits one surface point into copies, each with its own normal; shells
//! moved along each copy's normal open a gap along every crease. Each copy moves instead along
//! the area-weighted average of the normals of all the copies at its position, read from the
//! host's normal stream every frame (so a skinned crease stays closed), with each copy weighed
//! by the area of the triangles around it in the mesh as given at creation. Shading keeps every
//! vertex's own normal.
//!
//! # The table (`shaders/include/extrude.glsl` reads it)
//! `uvec2` entries. The first `n` are per vertex `(start, count)`; `count = 0`: the vertex
//! moves along its own normal (it is alone at its position, or its copies' normals agree bit
//! for bit, as at a UV seam of a smooth mesh). Then from `start`, `count` entries
//! `(copy, weight as f32 bits)`, shared by all the copies of one position.

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::MeshGeometry;
use crate::error::{Error, Result};
use crate::gpu::memory::Buffer;
use crate::gpu::Context;
use crate::mesh::frames::weld;

/// One table entry (`uvec2`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub(super) struct WeldEntry(pub(super) [u32; 2]);

const _: () = assert!(std::mem::size_of::<WeldEntry>() == 8);

/// The table on the GPU and the vertices it covers (0: no table, one empty entry bound so the
/// binding is written).
pub(super) struct Welds {
    pub(super) buffer: Buffer,
    pub(super) vertices: u32,
}

impl Welds {
    /// The table of `geometry`, or the empty one.
    pub(super) fn new(ctx: &Context, geometry: Option<MeshGeometry<'_>>) -> Result<Welds> {
        let (table, vertices) = match geometry {
            Some(g) => (
                weld_table(g.positions, g.normals, g.indices)?,
                g.positions.len() as u32,
            ),
            None => (vec![WeldEntry([0, 0])], 0),
        };
        let buffer = ctx.create_upload(
            "furprt mesh extrusion welds",
            ash::vk::BufferUsageFlags::STORAGE_BUFFER,
            bytemuck::cast_slice(&table),
        )?;
        Ok(Welds { buffer, vertices })
    }
}

/// The module note's table for a mesh's positions, normals and triangles.
pub(super) fn weld_table(
    positions: &[Vec3],
    normals: &[Vec3],
    indices: &[u32],
) -> Result<Vec<WeldEntry>> {
    let n = positions.len();
    if normals.len() != n {
        return Err(Error::Argument {
            field: "MeshGeometry::normals",
            value: format!("{} values", normals.len()),
            allowed: format!("{n}, one per position"),
        });
    }
    if let Some(i) = indices.iter().position(|&i| i as usize >= n) {
        return Err(Error::Argument {
            field: "MeshGeometry::indices",
            value: format!("indices[{i}] = {}", indices[i]),
            allowed: format!("0 ..< {n} (the position count)"),
        });
    }
    let group = weld(positions);
    // Each copy's weight: the area of the triangles around it.
    let mut area = vec![0.0f64; n];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize].as_dvec3());
        let twice = (b - a).cross(c - a).length();
        for &v in t {
            area[v as usize] += 0.5 * twice;
        }
    }
    let mut members: HashMap<usize, Vec<u32>> = HashMap::new();
    for (v, g) in group.iter().enumerate() {
        members.entry(*g).or_default().push(v as u32);
    }
    let mut table = vec![WeldEntry([0, 0]); n];
    // Each group once, at its first vertex (`weld` names it), in order.
    for (v, g) in group.iter().enumerate() {
        if *g != v {
            continue;
        }
        let copies = &members[g];
        let first = normals[copies[0] as usize].to_array();
        if copies
            .iter()
            .all(|&c| normals[c as usize].to_array() == first)
        {
            continue;
        }
        let start = table.len() as u32;
        table.extend(
            copies
                .iter()
                .map(|&c| WeldEntry([c, (area[c as usize] as f32).to_bits()])),
        );
        for &c in copies {
            table[c as usize] = WeldEntry([start, copies.len() as u32]);
        }
    }
    if table.len() as u64 > u32::MAX as u64 {
        return Err(Error::Argument {
            field: "MeshGeometry::positions",
            value: format!("{n} vertices"),
            allowed: "a weld table below 2^32 entries".into(),
        });
    }
    Ok(table)
}

/// The extrusion normal the table gives vertex `v` (what `extrude.glsl` computes), from the
/// normals `normals` (the host's, this frame): how the tests read a table.
#[cfg(test)]
fn extrusion_normal(table: &[WeldEntry], normals: &[Vec3], v: usize) -> Vec3 {
    let [s, count] = table[v].0;
    if count == 0 {
        return normals[v];
    }
    let sum: Vec3 = (s..s + count)
        .map(|i| table[i as usize].0)
        .map(|[c, w]| f32::from_bits(w) * normals[c as usize])
        .sum();
    if sum.length_squared() > 1e-30 {
        sum.normalize()
    } else {
        normals[v]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat-shaded cube corner: three faces meet at (1, 1, 1), each with its own copy and
    /// normal; every copy moves along the diagonal. A smooth seam (copies with one normal)
    /// gets no entries.
    #[test]
    fn a_cube_corner_moves_along_its_diagonal_and_a_smooth_seam_is_left_alone() {
        // Three unit right triangles at the corner, one per face, each of area ½.
        let c = Vec3::ONE;
        let positions = vec![
            c,
            c - Vec3::Y,
            c - Vec3::Z,
            c,
            c - Vec3::Z,
            c - Vec3::X,
            c,
            c - Vec3::X,
            c - Vec3::Y,
        ];
        let normals = vec![
            Vec3::X,
            Vec3::X,
            Vec3::X,
            Vec3::Y,
            Vec3::Y,
            Vec3::Y,
            Vec3::Z,
            Vec3::Z,
            Vec3::Z,
        ];
        let indices = vec![0, 1, 2, 3, 4, 5, 6, 7, 8];
        let t = weld_table(&positions, &normals, &indices).unwrap();
        let diag = Vec3::ONE.normalize();
        for v in [0, 3, 6] {
            let e = extrusion_normal(&t, &normals, v);
            assert!((e - diag).length() < 1e-6, "{v}: {e}");
        }
        // (1, 0, 1) is shared by the x face (1) and the z face (8): halfway between.
        let e = extrusion_normal(&t, &normals, 1);
        assert!(
            (e - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6,
            "{e}"
        );
        // A seam of a smooth mesh: two copies, one normal.
        let seam = weld_table(&[Vec3::ZERO, Vec3::ZERO], &[Vec3::Z, Vec3::Z], &[]).unwrap();
        assert_eq!(seam, vec![WeldEntry([0, 0]); 2]);
    }

    /// Weights are the areas around each copy: a copy on a larger face pulls harder.
    #[test]
    fn larger_faces_weigh_more() {
        // At the origin: a copy on a triangle of area 2 (normal +x), one on area ½ (+y).
        let positions = vec![
            Vec3::ZERO,
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 0.0),
        ];
        let normals = vec![Vec3::X, Vec3::X, Vec3::X, Vec3::Y, Vec3::Y, Vec3::Y];
        let t = weld_table(&positions, &normals, &[0, 1, 2, 3, 4, 5]).unwrap();
        let e = extrusion_normal(&t, &normals, 3);
        assert!(
            (e - Vec3::new(2.0, 0.5, 0.0).normalize()).length() < 1e-6,
            "{e}"
        );
    }
}
