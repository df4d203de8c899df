//! The lit atlas's map: which triangle of the mesh's UV chart covers each atlas texel, and
//! where (barycentrics at the texel's centre). Built once on the CPU from the UVs and indices,
//! which skinning does not change; every frame `mesh_lit.comp` interpolates the rotated light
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
use glam::{DVec2, Vec2};

/// One atlas texel as `mesh_lit.comp` reads it (std430 `struct { uvec4 v; vec4 bary; }`):
/// the triangle's vertices (`v[0] = u32::MAX`: uncovered) and the barycentrics of `v[1]` and
/// `v[2]`.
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

/// Barycentrics `(w0, w1, w2)` of `p` in the triangle `t`, or `None` if it has no area.
fn barycentric(t: [DVec2; 3], p: DVec2) -> Option<[f64; 3]> {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area.abs() < 1e-12 {
        return None;
    }
    let w1 = (p - t[0]).perp_dot(t[2] - t[0]) / area;
    let w2 = (t[1] - t[0]).perp_dot(p - t[0]) / area;
    Some([1.0 - w1 - w2, w1, w2])
}

/// A texel's triangle, its barycentrics at the texel's centre (outside `[0, 1]` for a dilated
/// texel) and the smallest of them (how clearly inside the triangle the centre is).
#[derive(Clone, Copy)]
struct Claim {
    t: u32,
    b: [f64; 3],
    min: f64,
}

/// Maps a `width × height` atlas over the chart `uvs` (UV `[0, 1]²`, texel `(x, y)` centred
/// at `((x + ½)/width, (y + ½)/height)`) for the triangles `indices`.
pub(super) fn build(uvs: &[Vec2], indices: &[u32], width: u32, height: u32) -> AtlasMap {
    let (w, h) = (width as usize, height as usize);
    let scale = DVec2::new(width as f64, height as f64);
    let mut owner: Vec<Option<Claim>> = vec![None; w * h];
    let mut overlapping = 0usize;
    let tri_uv = |t: usize| -> [DVec2; 3] {
        [0, 1, 2].map(|k| uvs[indices[3 * t + k] as usize].as_dvec2() * scale)
    };
    for t in 0..indices.len() / 3 {
        let q = tri_uv(t);
        if barycentric(q, q[0]).is_none() {
            continue;
        }
        let lo = q[0].min(q[1]).min(q[2]);
        let hi = q[0].max(q[1]).max(q[2]);
        let x0 = (lo.x - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo.y - 0.5).ceil().max(0.0) as usize;
        // Exclusive ends; a triangle between texel centres covers none.
        let x1 = ((hi.x - 0.5).floor() + 1.0).clamp(0.0, w as f64) as usize;
        let y1 = ((hi.y - 0.5).floor() + 1.0).clamp(0.0, h as f64) as usize;
        for y in y0.min(y1)..y1 {
            for x in x0.min(x1)..x1 {
                let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let Some(b) = barycentric(q, p) else { continue };
                let min = b[0].min(b[1]).min(b[2]);
                if min < -1e-9 {
                    continue;
                }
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
            }
        }
    }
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
                    let b = barycentric(tri_uv(c.t as usize), p).unwrap_or([1.0, 0.0, 0.0]);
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
                AtlasTexel {
                    v: [indices[3 * t], indices[3 * t + 1], indices[3 * t + 2], 0],
                    bary: [b[1] as f32, b[2] as f32, 0.0, 0.0],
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

    /// Two triangles tiling the unit square: every texel covered once, the barycentrics
    /// reproduce the texel's centre, nothing overlaps.
    #[test]
    fn a_square_chart_covers_every_texel_once() {
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        let m = build(&uvs, &[0, 1, 3, 0, 3, 2], 16, 8);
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
        }
    }

    /// A chart drawn twice over (a mirrored half) is counted; a half-covered chart is dilated
    /// by two texels and no further.
    #[test]
    fn overlaps_are_counted_and_dilation_stops_after_two_rings() {
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        let twice = build(&uvs, &[0, 1, 3, 0, 3, 2, 0, 1, 3], 16, 16);
        assert!(twice.overlapping > 50, "{}", twice.overlapping);
        let half = [
            Vec2::ZERO,
            Vec2::new(0.5, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.5, 1.0),
        ];
        let m = build(&half, &[0, 1, 3, 0, 3, 2], 16, 4);
        assert_eq!(m.covered, 32);
        for (i, t) in m.texels.iter().enumerate() {
            let x = i % 16;
            assert_eq!(t.v[0] == UNCOVERED, x >= 10, "texel column {x}");
        }
    }
}
