//! The lit atlas's map: which triangle of the mesh's atlas chart covers each atlas texel, and
//! where (barycentrics and UV0 at the texel's centre). Built once on the CPU from the UVs and
//! indices, which skinning does not change; every frame `mesh_lit.comp` interpolates the rotated light
//! of the three vertices there and relights every shell of that texel (docs/meshes.md).
//!
//! # Rules
//! * A texel is covered by the first triangle (in index order) whose closed UV triangle holds
//!   its centre; zero-area UV triangles cover nothing.
//! * A texel clearly inside two triangles (every barycentric above 1e-3 in both) is counted
//!   as overlapping: a chart that reuses UV space (mirrored halves) cannot be lit this way.
//! * Two rings of dilation: an uncovered texel next to a covered one takes that triangle,
//!   with barycentrics extrapolated to its centre, so bilinear reads along the chart's seams
//!   blend light rather than black.

use bytemuck::{Pod, Zeroable};
use glam::DVec2;

use super::MeshChart;
use crate::mesh::chart;

/// One atlas texel as `mesh_lit.comp` reads it (std430 `struct { uvec4 v; vec4 bary; }`):
/// the triangle's vertices (`v[0] = u32::MAX`: uncovered), the barycentrics of `v[1]` and
/// `v[2]`, and UV0 at the texel's centre.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(super) struct AtlasTexel {
    pub(super) v: [u32; 4],
    pub(super) bary: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<AtlasTexel>() == 32);

pub(super) const UNCOVERED: u32 = u32::MAX;

pub(super) struct AtlasMap {
    pub(super) texels: Vec<AtlasTexel>,
    /// Texels inside a triangle (before dilation).
    pub(super) covered: usize,
    /// Texels clearly inside two or more triangles.
    pub(super) overlapping: usize,
}

/// A texel's triangle, its barycentrics at the texel's centre (outside `[0, 1]` for a dilated
/// texel) and the smallest of them (how clearly inside the triangle the centre is).
#[derive(Clone, Copy)]
struct Claim {
    t: u32,
    b: [f64; 3],
    min: f64,
}

/// Maps a `width × height` atlas over `chart.atlas_uvs` (`[0, 1]²`, texel `(x, y)` centred at
/// `((x + ½)/width, (y + ½)/height)`) for the triangles `chart.indices`; each texel also
/// carries UV0 at its centre, where the relighting reads the tile.
pub(super) fn build(chart: MeshChart<'_>, width: u32, height: u32) -> AtlasMap {
    let (uvs, indices) = (chart.atlas_uvs, chart.indices);
    let (w, h) = (width as usize, height as usize);
    let scale = DVec2::new(width as f64, height as f64);
    let mut owner: Vec<Option<Claim>> = vec![None; w * h];
    let mut overlapping = 0usize;
    let tri_uv = |t: usize| -> [DVec2; 3] {
        [0, 1, 2].map(|k| uvs[indices[3 * t + k] as usize].as_dvec2() * scale)
    };
    chart::rasterize(indices.len() / 3, tri_uv, [w, h], |t, x, y, b| {
        let min = b[0].min(b[1]).min(b[2]);
        let cell = &mut owner[y * w + x];
        match cell {
            None => {
                *cell = Some(Claim {
                    t: t as u32,
                    b,
                    min,
                })
            }
            Some(other) => {
                if min > 1e-3 && other.min > 1e-3 {
                    overlapping += 1;
                }
            }
        }
    });
    let covered = owner.iter().filter(|o| o.is_some()).count();
    // Two rings of dilation, each from the previous ring only (deterministic).
    for _ in 0..2 {
        let prev = owner.clone();
        for y in 0..h {
            for x in 0..w {
                if prev[y * w + x].is_some() {
                    continue;
                }
                let near = [
                    (-1, 0),
                    (1, 0),
                    (0, -1),
                    (0, 1),
                    (-1, -1),
                    (1, -1),
                    (-1, 1),
                    (1, 1),
                ]
                .iter()
                .filter_map(|(dx, dy)| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    let inside = nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64;
                    inside
                        .then(|| prev[ny as usize * w + nx as usize])
                        .flatten()
                })
                .next();
                if let Some(c) = near {
                    // Extrapolated to this centre (the triangle has area).
                    let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                    let b = chart::barycentric(tri_uv(c.t as usize), p).unwrap_or([1.0, 0.0, 0.0]);
                    owner[y * w + x] = Some(Claim {
                        t: c.t,
                        b,
                        min: -1.0,
                    });
                }
            }
        }
    }
    let texels = owner
        .iter()
        .map(|o| match o {
            None => AtlasTexel {
                v: [UNCOVERED, 0, 0, 0],
                bary: [0.0; 4],
            },
            Some(Claim { t, b, .. }) => {
                let t = *t as usize;
                let v = [0, 1, 2].map(|k| indices[3 * t + k]);
                let uv0 = v
                    .iter()
                    .zip(b)
                    .map(|(&v, w)| chart.uvs[v as usize].as_dvec2() * *w)
                    .sum::<DVec2>();
                AtlasTexel {
                    v: [v[0], v[1], v[2], 0],
                    bary: [b[1] as f32, b[2] as f32, uv0.x as f32, uv0.y as f32],
                }
            }
        })
        .collect();
    AtlasMap {
        texels,
        covered,
        overlapping,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn over(uvs: &[Vec2], indices: &[u32], w: u32, h: u32) -> AtlasMap {
        build(
            MeshChart {
                uvs,
                atlas_uvs: uvs,
                indices,
            },
            w,
            h,
        )
    }

    /// Two triangles tiling the unit square: every texel covered once, the barycentrics
    /// reproduce the texel's centre, nothing overlaps.
    #[test]
    fn a_square_chart_covers_every_texel_once() {
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        let m = over(&uvs, &[0, 1, 3, 0, 3, 2], 16, 8);
        assert_eq!(m.covered, 128);
        assert_eq!(m.overlapping, 0);
        for (i, t) in m.texels.iter().enumerate() {
            let centre = Vec2::new(
                ((i % 16) as f32 + 0.5) / 16.0,
                ((i / 16) as f32 + 0.5) / 8.0,
            );
            let w0 = 1.0 - t.bary[0] - t.bary[1];
            let at = uvs[t.v[0] as usize] * w0
                + uvs[t.v[1] as usize] * t.bary[0]
                + uvs[t.v[2] as usize] * t.bary[1];
            assert!((at - centre).length() < 1e-6, "texel {i}: {at} vs {centre}");
            // Over UV0 itself, UV0 at the centre is the centre.
            assert!((Vec2::new(t.bary[2], t.bary[3]) - centre).length() < 1e-6);
        }
    }

    /// An atlas chart apart from UV0 (UV0 the square, the atlas its image turned a quarter
    /// and shrunk into the right half): each texel carries UV0 at its centre, the inverse map.
    #[test]
    fn a_separate_atlas_chart_carries_uv0_at_each_texel() {
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        // atlas(u, v) = (0.5 + 0.5 (1 − v), u): a quarter turn, x squeezed into [0.5, 1].
        let atlas = uvs.map(|p| Vec2::new(0.5 + 0.5 * (1.0 - p.y), p.x));
        let m = build(
            MeshChart {
                uvs: &uvs,
                atlas_uvs: &atlas,
                indices: &[0, 1, 3, 0, 3, 2],
            },
            16,
            8,
        );
        assert_eq!(m.covered, 64);
        for (i, t) in m.texels.iter().enumerate() {
            let (x, y) = ((i % 16) as f32, (i / 16) as f32);
            if x < 8.0 {
                continue;
            }
            let c = Vec2::new((x + 0.5) / 16.0, (y + 0.5) / 8.0);
            let expected = Vec2::new(c.y, 1.0 - (c.x - 0.5) / 0.5);
            let got = Vec2::new(t.bary[2], t.bary[3]);
            assert!(
                (got - expected).length() < 1e-6,
                "texel {i}: {got} vs {expected}"
            );
        }
    }

    /// A chart drawn twice over (a mirrored half) is counted; a half-covered chart is dilated
    /// by two texels and no further.
    #[test]
    fn overlaps_are_counted_and_dilation_stops_after_two_rings() {
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        let twice = over(&uvs, &[0, 1, 3, 0, 3, 2, 0, 1, 3], 16, 16);
        assert!(twice.overlapping > 50, "{}", twice.overlapping);
        let half = [
            Vec2::ZERO,
            Vec2::new(0.5, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.5, 1.0),
        ];
        let m = over(&half, &[0, 1, 3, 0, 3, 2], 16, 4);
        assert_eq!(m.covered, 32);
        for (i, t) in m.texels.iter().enumerate() {
            let x = i % 16;
            assert_eq!(t.v[0] == UNCOVERED, x >= 10, "texel column {x}");
        }
    }
}
