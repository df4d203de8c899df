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
//! * **Islands** for the atlas's mip chain ([`apart_levels`]): covered texels that touch (the
//!   eight neighbours, across the atlas's border too: it wraps as the sampler does) are one
//!   island, and a dilated texel belongs to its triangle's. Hard edges that split vertices but
//!   not UVs leave one island; charts packed [`chart::PAD`] texels apart are two.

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
    /// Each texel's island (the rules), [`UNCOVERED`] where no triangle covers it, and
    /// whether it is in the dilation rings.
    pub(super) islands: Vec<u32>,
    pub(super) dilated: Vec<bool>,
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
    let island_of_triangle = islands(&owner, [w, h], indices.len() / 3);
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
    let islands = owner
        .iter()
        .map(|o| o.map_or(UNCOVERED, |c| island_of_triangle[c.t as usize]))
        .collect();
    // A dilated claim has `min` −1; a covered one at least about −1e-9.
    let dilated = owner
        .iter()
        .map(|o| o.is_some_and(|c| c.min < -0.5))
        .collect();
    AtlasMap {
        texels,
        covered,
        overlapping,
        islands,
        dilated,
    }
}

/// Each triangle's island (the rules): the least texel index of the island of the first
/// texel it covers before dilation; [`UNCOVERED`] for a triangle that covers none.
fn islands(owner: &[Option<Claim>], [w, h]: [usize; 2], triangles: usize) -> Vec<u32> {
    // Union-find over the covered texels, each joined to its covered neighbours.
    let mut parent: Vec<usize> = (0..owner.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for y in 0..h {
        for x in 0..w {
            if owner[y * w + x].is_none() {
                continue;
            }
            for (dx, dy) in [(1, 0), (0, 1), (1, 1), (w - 1, 1)] {
                let n = ((y + dy) % h) * w + (x + dx) % w;
                if owner[n].is_some() {
                    let (a, b) = (find(&mut parent, y * w + x), find(&mut parent, n));
                    // The smaller index is the root: the labels do not depend on the order.
                    let (lo, hi) = (a.min(b), a.max(b));
                    parent[hi] = lo;
                }
            }
        }
    }
    let mut of_triangle = vec![UNCOVERED; triangles];
    for (i, o) in owner.iter().enumerate() {
        if let Some(c) = o {
            let t = &mut of_triangle[c.t as usize];
            if *t == UNCOVERED {
                *t = find(&mut parent, i) as u32;
            }
        }
    }
    of_triangle
}

/// How many levels of a mip chain of a `width × height` atlas keep its islands apart: level 0
/// and every level `k` at which the texels that a chart's own fragments read hold no other
/// island's light. `islands` gives each texel's island ([`UNCOVERED`] where none) and
/// `dilated` marks the dilation rings (read by no fragment of their island). Level `k`'s
/// texel `x` covers the texels `[⌊x r⌋, ⌈(x + 1) r⌉)` of level `k − 1`, `r` the ratio of
/// their sizes (`gpu::downsample`'s spans). A fragment inside a texel that holds its
/// island's own (undilated) texels reads, bilinearly, that texel and its eight neighbours
/// (wrapping, as the sampler does): each must hold texels of that island alone, or none.
/// At most the whole chain ([`crate::gpu::memory::full_levels`]).
pub(super) fn apart_levels(islands: &[u32], dilated: &[bool], [width, height]: [u32; 2]) -> u32 {
    const MIXED: u32 = u32::MAX - 1;
    let merge = |a: u32, b: u32| match (a, b) {
        (UNCOVERED, x) | (x, UNCOVERED) => x,
        (a, b) if a == b => a,
        _ => MIXED,
    };
    let full = crate::gpu::memory::full_levels(width, height);
    let (mut w, mut h) = (width as usize, height as usize);
    // Per texel: every island it holds (the light it carries), and the islands whose own
    // fragments land in it.
    let mut held = islands.to_vec();
    let mut own: Vec<u32> = islands
        .iter()
        .zip(dilated)
        .map(|(&i, &d)| if d { UNCOVERED } else { i })
        .collect();
    for k in 1..full {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let span = |x: usize, n: usize, m: usize| x * n / m..((x + 1) * n).div_ceil(m).min(n);
        let down = |level: &[u32]| {
            let mut next = vec![UNCOVERED; nw * nh];
            for y in 0..nh {
                for x in 0..nw {
                    let mut s = UNCOVERED;
                    for sy in span(y, h, nh) {
                        for sx in span(x, w, nw) {
                            s = merge(s, level[sy * w + sx]);
                        }
                    }
                    next[y * nw + x] = s;
                }
            }
            next
        };
        let (next_held, next_own) = (down(&held), down(&own));
        let mixed = (0..nh * nw).any(|t| {
            let island = next_own[t];
            if island == UNCOVERED {
                return false;
            }
            let (x, y) = (t % nw, t / nw);
            island == MIXED
                || [nh - 1, 0, 1].iter().any(|dy| {
                    [nw - 1, 0, 1].iter().any(|dx| {
                        let n = next_held[((y + dy) % nh) * nw + (x + dx) % nw];
                        n != UNCOVERED && n != island
                    })
                })
        });
        if mixed {
            return k;
        }
        (w, h, held, own) = (nw, nh, next_held, next_own);
    }
    full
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

    /// The mip levels that keep islands apart: a chart over the whole (wrapping) atlas keeps
    /// every level; two charts [`chart::PAD`] texels apart, dilated toward each other, keep
    /// level 1 (a chart's fragments read its own rings there) and not level 2, where a texel
    /// beside each chart's edge holds both; charts 20 texels apart keep four levels.
    #[test]
    fn mip_levels_stop_where_two_islands_would_mix() {
        let whole = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
        let q = [0, 1, 3, 0, 3, 2];
        let m = over(&whole, &q, 64, 16);
        assert_eq!(apart_levels(&m.islands, &m.dilated, [64, 16]), 7);
        // Two strips across the atlas, `gap` texels apart at both ends (it wraps).
        let strips = |gap: f32| {
            let (w, a) = (128.0, (128.0 - 2.0 * gap) / 2.0);
            let x = [0.5 * gap, 0.5 * gap + a, 1.5 * gap + a, 1.5 * gap + 2.0 * a];
            let uvs: Vec<Vec2> = [(x[0], x[1]), (x[2], x[3])]
                .iter()
                .flat_map(|&(l, r)| {
                    [(l, 0.0), (r, 0.0), (l, 1.0), (r, 1.0)].map(|(u, v)| Vec2::new(u / w, v))
                })
                .collect();
            let idx: Vec<u32> = [0u32, 4].iter().flat_map(|o| q.map(|i| i + o)).collect();
            let m = over(&uvs, &idx, 128, 16);
            assert_eq!(
                m.islands.iter().filter(|i| **i == UNCOVERED).count() as f32,
                16.0 * (2.0 * gap - 8.0).max(0.0)
            );
            apart_levels(&m.islands, &m.dilated, [128, 16])
        };
        assert_eq!(strips(chart::PAD as f32), 2);
        assert_eq!(strips(20.0), 4);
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
