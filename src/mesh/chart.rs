//! A unique chart for the lit atlas: texture mode lights each atlas texel once, so the UVs it
//! is mapped over may not reuse space. Real assets share and mirror UV0, so when neither UV0
//! nor a file's TEXCOORD_1 is unique, [`unique_chart`] lays one out (docs/characters.md,
//! "The unique atlas"). The fur tile keeps UV0 × repeat; only the atlas lookup moves.
//!
//! # Rules
//! * **Charts.** Triangles joined across a shared edge (the same two vertex indices) whose UV0
//!   windings have the same sign. A mirrored half winds the other way, so it is its own chart
//!   even where the two halves share the seam's vertices.
//! * A chart whose UVs overlap themselves (rasterised to about [`CHECK_SIDE`] texels by
//!   [`rasterize`]'s rule) is split into its triangles. So is nothing else.
//! * A triangle without UV area is a chart of its own, laid out in its own plane.
//! * Each chart is scaled by `sqrt(surface area / UV area)`, so every chart gets the same
//!   texels per unit of surface, and its bounding box is shelf-packed (tallest first, ties
//!   by first triangle) with [`PAD`] texels between boxes and at the atlas's border, at the
//!   largest scale that fits (bisection, 48 steps). A chart is centred in its box.
//! * Vertices are split where charts meet: one vertex per (chart, vertex) pair, in order of
//!   first use; [`UniqueChart::source`] names each one's original.
//!
//! Everything is in f64 and in index order: the same bytes on any machine.

use std::collections::{HashMap, HashSet};

use glam::{DVec2, DVec3, Vec2};

use super::Mesh;
use crate::error::{Error, Result};

/// Texels between packed charts and at the border: the atlas's two rings of dilation on each
/// side, so bilinear reads along a chart's edge never reach its neighbour's texels.
pub const PAD: u32 = 4;

/// About how many texels a side the self-overlap check rasterises a chart at.
pub const CHECK_SIDE: f64 = 128.0;

/// The largest share of the covered texels that may be covered twice for a chart to count
/// as unique (a shared edge's texels, rounding, no reused area).
pub const MAX_OVERLAP: f64 = 0.005;

/// Barycentrics `(w0, w1, w2)` of `p` in the triangle `t`, or `None` if it has no area.
pub fn barycentric(t: [DVec2; 3], p: DVec2) -> Option<[f64; 3]> {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area.abs() < 1e-12 {
        return None;
    }
    let w1 = (p - t[0]).perp_dot(t[2] - t[0]) / area;
    let w2 = (t[1] - t[0]).perp_dot(p - t[0]) / area;
    Some([1.0 - w1 - w2, w1, w2])
}

/// Calls `visit(triangle, texel x, texel y, barycentrics)` for every texel centre
/// `(x + ½, y + ½)` of a `width × height` grid inside a closed triangle (given in texel
/// units), triangles in order; zero-area triangles cover nothing.
pub fn rasterize(
    triangles: usize,
    tri: impl Fn(usize) -> [DVec2; 3],
    [width, height]: [usize; 2],
    mut visit: impl FnMut(usize, usize, usize, [f64; 3]),
) {
    for t in 0..triangles {
        let q = tri(t);
        if barycentric(q, q[0]).is_none() {
            continue;
        }
        let lo = q[0].min(q[1]).min(q[2]);
        let hi = q[0].max(q[1]).max(q[2]);
        let x0 = (lo.x - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo.y - 0.5).ceil().max(0.0) as usize;
        // Exclusive ends; a triangle between texel centres covers none.
        let x1 = ((hi.x - 0.5).floor() + 1.0).clamp(0.0, width as f64) as usize;
        let y1 = ((hi.y - 0.5).floor() + 1.0).clamp(0.0, height as f64) as usize;
        for y in y0.min(y1)..y1 {
            for x in x0.min(x1)..x1 {
                let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let Some(b) = barycentric(q, p) else { continue };
                if b[0].min(b[1]).min(b[2]) >= -1e-9 {
                    visit(t, x, y, b);
                }
            }
        }
    }
}

/// Texels covered, and texels clearly inside two triangles (every barycentric above 1e-3 in
/// both), of `triangles` rasterised on a `size` grid.
pub fn coverage(
    triangles: usize,
    tri: impl Fn(usize) -> [DVec2; 3],
    size: [usize; 2],
) -> (usize, usize) {
    // Per texel: the clearest claim so far (the smallest barycentric), if any.
    let mut best: Vec<f64> = vec![f64::NAN; size[0] * size[1]];
    let mut overlapping = 0;
    rasterize(triangles, tri, size, |_, x, y, b| {
        let min = b[0].min(b[1]).min(b[2]);
        let cell = &mut best[y * size[0] + x];
        if cell.is_nan() {
            *cell = min;
        } else {
            if min > 1e-3 && *cell > 1e-3 {
                overlapping += 1;
            }
            *cell = cell.max(min);
        }
    });
    (best.iter().filter(|b| !b.is_nan()).count(), overlapping)
}

/// Whether `uvs` (indexed by `indices`) can carry a `size` lit atlas as they are: all inside
/// `[0, 1]²` and reusing at most [`MAX_OVERLAP`] of their covered texels.
pub fn is_unique(uvs: &[Vec2], indices: &[u32], size: [u32; 2]) -> bool {
    let inside = |u: &Vec2| u.cmpge(Vec2::splat(-1e-4)).all() && u.cmple(Vec2::splat(1.0001)).all();
    if !indices
        .iter()
        .all(|&i| uvs.get(i as usize).is_some_and(inside))
    {
        return false;
    }
    let scale = DVec2::new(size[0] as f64, size[1] as f64);
    let tri = |t: usize| [0, 1, 2].map(|k| uvs[indices[3 * t + k] as usize].as_dvec2() * scale);
    let (covered, overlapping) =
        coverage(indices.len() / 3, tri, [size[0] as usize, size[1] as usize]);
    overlapping as f64 <= MAX_OVERLAP * covered.max(1) as f64
}

/// A mesh laid out for the lit atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct UniqueChart {
    /// The mesh with vertices split where charts meet, and `atlas_uvs` set.
    pub mesh: Mesh,
    /// For each vertex of `mesh`, the input vertex it copies.
    pub source: Vec<u32>,
    pub charts: usize,
    /// Triangles laid out alone because their chart overlapped itself.
    pub split_triangles: usize,
    /// Atlas texels per unit of surface length.
    pub texels_per_unit: f64,
}

/// Where a mesh's lit-atlas chart came from ([`with_unique_atlas`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AtlasChart {
    /// UV0 is unique: the atlas is laid over it.
    Uv0,
    /// The file's TEXCOORD_1 is unique.
    Texcoord1,
    /// Neither was: [`unique_chart`]'s layout.
    Packed {
        charts: usize,
        split_triangles: usize,
        /// Vertices the layout added where charts meet.
        added_vertices: usize,
        texels_per_unit: f64,
    },
}

/// `mesh` with a unique chart for a `size` lit atlas: its UV0 or its `atlas_uvs`
/// (TEXCOORD_1) where [`is_unique`], else [`unique_chart`]'s (dropping a TEXCOORD_1 that is
/// not unique). The second value says which; the third names, for each vertex of the result,
/// the input vertex it copies (`None`: the vertices are the input's).
pub fn with_unique_atlas(
    mut mesh: Mesh,
    size: [u32; 2],
) -> Result<(Mesh, AtlasChart, Option<Vec<u32>>)> {
    if mesh.atlas_uvs.is_empty() {
        if is_unique(&mesh.uvs, &mesh.indices, size) {
            return Ok((mesh, AtlasChart::Uv0, None));
        }
    } else if is_unique(&mesh.atlas_uvs, &mesh.indices, size) {
        return Ok((mesh, AtlasChart::Texcoord1, None));
    }
    mesh.atlas_uvs.clear();
    let c = unique_chart(&mesh, size)?;
    let how = AtlasChart::Packed {
        charts: c.charts,
        split_triangles: c.split_triangles,
        added_vertices: c.mesh.positions.len() - mesh.positions.len(),
        texels_per_unit: c.texels_per_unit,
    };
    Ok((c.mesh, how, Some(c.source)))
}

/// One chart's corners in its own 2D space (surface units once scaled).
struct Chart {
    triangles: Vec<usize>,
    /// Per (chart, vertex): the vertex and its 2D coordinate, in order of first use.
    corners: Vec<(u32, DVec2)>,
    lo: DVec2,
    hi: DVec2,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Lays `mesh` out as the module note says, for a `size` atlas.
pub fn unique_chart(mesh: &Mesh, size: [u32; 2]) -> Result<UniqueChart> {
    let tris = mesh.indices.len() / 3;
    let pos = |v: u32| mesh.positions[v as usize].as_dvec3();
    let uv = |v: u32| mesh.uvs[v as usize].as_dvec2();
    let corner = |t: usize, k: usize| mesh.indices[3 * t + k];
    let uv_area = |t: usize| {
        let [a, b, c] = [0, 1, 2].map(|k| uv(corner(t, k)));
        0.5 * (b - a).perp_dot(c - a)
    };
    let area3 = |t: usize| {
        let [a, b, c] = [0, 1, 2].map(|k| pos(corner(t, k)));
        0.5 * (b - a).cross(c - a).length()
    };
    let sign: Vec<i8> = (0..tris)
        .map(|t| {
            let a = uv_area(t);
            if a.abs() < 1e-14 {
                0
            } else if a > 0.0 {
                1
            } else {
                -1
            }
        })
        .collect();
    // Join triangles across shared edges of the same winding (edges sorted: deterministic).
    let mut edges: Vec<(u32, u32, usize)> = Vec::with_capacity(3 * tris);
    for t in 0..tris {
        for k in 0..3 {
            let (a, b) = (corner(t, k), corner(t, (k + 1) % 3));
            edges.push((a.min(b), a.max(b), t));
        }
    }
    edges.sort_unstable();
    let mut parent: Vec<usize> = (0..tris).collect();
    for w in edges.windows(2) {
        let ((a0, b0, t0), (a1, b1, t1)) = (w[0], w[1]);
        if (a0, b0) == (a1, b1) && sign[t0] != 0 && sign[t0] == sign[t1] {
            let (r0, r1) = (find(&mut parent, t0), find(&mut parent, t1));
            if r0 != r1 {
                parent[r0.max(r1)] = r0.min(r1);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = vec![];
    let mut group_of: HashMap<usize, usize> = HashMap::new();
    for t in 0..tris {
        let r = find(&mut parent, t);
        let g = *group_of.entry(r).or_insert_with(|| {
            groups.push(vec![]);
            groups.len() - 1
        });
        groups[g].push(t);
    }
    let mut split_triangles = 0;
    let mut charts: Vec<Chart> = vec![];
    for g in groups {
        let planar = g.len() == 1 && sign[g[0]] == 0;
        if !planar && g.len() > 1 && overlaps_itself(mesh, &g) {
            split_triangles += g.len();
            for t in g {
                charts.push(uv_chart(mesh, vec![t], uv_area(t).abs(), area3(t)));
            }
        } else if planar {
            charts.push(planar_chart(mesh, g[0]));
        } else {
            let a_uv: f64 = g.iter().map(|&t| uv_area(t).abs()).sum();
            let a3: f64 = g.iter().map(|&t| area3(t)).sum();
            charts.push(uv_chart(mesh, g, a_uv, a3));
        }
    }
    let (scale, origins) = pack(&charts, size)?;
    let mut source = vec![];
    let mut atlas_uvs = vec![];
    let mut index = vec![0u32; mesh.indices.len()];
    for (c, o) in charts.iter().zip(&origins) {
        let mut local: HashMap<u32, u32> = HashMap::new();
        for &(v, p) in &c.corners {
            local.insert(v, source.len() as u32);
            let texel = *o + (p - c.lo) * scale;
            atlas_uvs.push(Vec2::new(
                (texel.x / size[0] as f64) as f32,
                (texel.y / size[1] as f64) as f32,
            ));
            source.push(v);
        }
        for &t in &c.triangles {
            for k in 0..3 {
                index[3 * t + k] = local[&corner(t, k)];
            }
        }
    }
    if source.len() as u64 > super::MAX_VERTICES {
        return Err(Error::Argument {
            field: "mesh (unique atlas chart)",
            value: format!("{} vertices after splitting", source.len()),
            allowed: format!("at most {}", super::MAX_VERTICES),
        });
    }
    let mut out = mesh.gather(&source);
    out.atlas_uvs = atlas_uvs;
    out.indices = index;
    Ok(UniqueChart {
        mesh: out,
        source,
        charts: charts.len(),
        split_triangles,
        texels_per_unit: scale,
    })
}

/// The triangles `g` in UV0, scaled to surface units (`sqrt(a3 / a_uv)`).
fn uv_chart(mesh: &Mesh, triangles: Vec<usize>, a_uv: f64, a3: f64) -> Chart {
    let k = if a_uv > 0.0 { (a3 / a_uv).sqrt() } else { 0.0 };
    let at = |v: u32| mesh.uvs[v as usize].as_dvec2() * k;
    chart_of(mesh, triangles, at)
}

/// A triangle without UV area, in its own plane (surface units).
fn planar_chart(mesh: &Mesh, t: usize) -> Chart {
    let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[mesh.indices[3 * t + k] as usize].as_dvec3());
    let e1 = (b - a).try_normalize().unwrap_or(DVec3::X);
    let n = (b - a).cross(c - a);
    let e2 = n.cross(e1).try_normalize().unwrap_or(DVec3::ZERO);
    let at = |v: u32| {
        let d = mesh.positions[v as usize].as_dvec3() - a;
        DVec2::new(d.dot(e1), d.dot(e2))
    };
    chart_of(mesh, vec![t], at)
}

fn chart_of(mesh: &Mesh, triangles: Vec<usize>, at: impl Fn(u32) -> DVec2) -> Chart {
    let mut corners: Vec<(u32, DVec2)> = vec![];
    let mut seen: HashSet<u32> = HashSet::new();
    let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
    for &t in &triangles {
        for k in 0..3 {
            let v = mesh.indices[3 * t + k];
            if seen.insert(v) {
                let p = at(v);
                lo = lo.min(p);
                hi = hi.max(p);
                corners.push((v, p));
            }
        }
    }
    Chart {
        triangles,
        corners,
        lo,
        hi,
    }
}

/// Whether the triangles `g` overlap one another in UV0 (at about [`CHECK_SIDE`] texels).
fn overlaps_itself(mesh: &Mesh, g: &[usize]) -> bool {
    let uv = |t: usize, k: usize| mesh.uvs[mesh.indices[3 * t + k] as usize].as_dvec2();
    let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
    for &t in g {
        for k in 0..3 {
            lo = lo.min(uv(t, k));
            hi = hi.max(uv(t, k));
        }
    }
    let span = (hi - lo).max_element();
    if span <= 0.0 {
        return false;
    }
    let s = CHECK_SIDE / span;
    let side = |d: f64| ((d * s).ceil() as usize).clamp(1, 2 * CHECK_SIDE as usize);
    let size = [side(hi.x - lo.x), side(hi.y - lo.y)];
    let tri = |i: usize| [0, 1, 2].map(|k| (uv(g[i], k) - lo) * s);
    let (covered, overlapping) = coverage(g.len(), tri, size);
    overlapping as f64 > MAX_OVERLAP * covered.max(1) as f64
}

/// The largest scale (texels per surface unit) at which the charts' boxes shelf-pack into
/// `size`, and each chart's origin (texels) at it.
fn pack(charts: &[Chart], size: [u32; 2]) -> Result<(f64, Vec<DVec2>)> {
    let mut order: Vec<usize> = (0..charts.len()).collect();
    let height = |c: &Chart| c.hi.y - c.lo.y;
    order.sort_by(|&a, &b| {
        height(&charts[b])
            .total_cmp(&height(&charts[a]))
            .then(a.cmp(&b))
    });
    let (w, h) = (size[0] as f64, size[1] as f64);
    let pad = PAD as f64;
    let place = |s: f64| -> Option<Vec<DVec2>> {
        let mut origins = vec![DVec2::ZERO; charts.len()];
        let (mut x, mut y, mut shelf) = (pad, pad, 0.0f64);
        for &i in &order {
            let c = &charts[i];
            let ext = (c.hi - c.lo) * s;
            let (bw, bh) = (ext.x.ceil().max(1.0), ext.y.ceil().max(1.0));
            if x + bw + pad > w {
                y += shelf + pad;
                x = pad;
                shelf = 0.0;
            }
            if x + bw + pad > w || y + bh + pad > h {
                return None;
            }
            // Centred in its box.
            origins[i] = DVec2::new(x + 0.5 * (bw - ext.x), y + 0.5 * (bh - ext.y));
            x += bw + pad;
            shelf = shelf.max(bh);
        }
        Some(origins)
    };
    let Some(mut best) = place(0.0) else {
        return Err(Error::Argument {
            field: "mesh (unique atlas chart)",
            value: format!("{} charts", charts.len()),
            allowed: format!(
                "as many as fit a {}×{} lit atlas at one texel each with {PAD} texels between \
                 (raise volume.width/height or mesh.uv_repeat, or use fragment mode)",
                size[0], size[1]
            ),
        });
    };
    let area: f64 = charts
        .iter()
        .map(|c| (c.hi - c.lo).x * (c.hi - c.lo).y)
        .sum();
    let span = charts
        .iter()
        .map(|c| (c.hi - c.lo).max_element())
        .fold(0.0, f64::max);
    let mut hi = (w * h / area.max(1e-300))
        .sqrt()
        .min(w.max(h) / span.max(1e-300));
    let mut lo = 0.0;
    if let Some(o) = place(hi) {
        return Ok((hi, o));
    }
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        match place(mid) {
            Some(o) => {
                lo = mid;
                best = o;
            }
            None => hi = mid,
        }
    }
    Ok((lo, best))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec3, Vec4};

    /// Two unit quads side by side in 3D whose UVs are the same square (shared UV space), the
    /// second one mirrored in u.
    fn mirrored_quads() -> Mesh {
        let mut m = Mesh::default();
        for (dx, mirror) in [(0.0f32, false), (1.0, true)] {
            let b = m.positions.len() as u32;
            for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                m.positions.push(Vec3::new(x + dx, y, 0.0));
                m.normals.push(Vec3::Z);
                m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
                let u = if mirror { 1.0 - x } else { x };
                m.uvs.push(Vec2::new(u, y));
            }
            m.indices.extend([b, b + 1, b + 3, b, b + 3, b + 2]);
        }
        m
    }

    #[test]
    fn shared_uv_space_is_not_unique_and_the_chart_is() {
        let m = mirrored_quads();
        assert!(!is_unique(&m.uvs, &m.indices, [64, 32]));
        let c = unique_chart(&m, [64, 32]).unwrap();
        assert_eq!(c.charts, 2);
        assert_eq!(c.split_triangles, 0);
        assert!(is_unique(&c.mesh.atlas_uvs, &c.mesh.indices, [64, 32]));
        // No vertex is split (the two quads share none); both charts get the same texel
        // density (equal areas), filling most of the atlas's height.
        assert_eq!(c.mesh.positions.len(), 8);
        assert!(c.texels_per_unit > 20.0, "{}", c.texels_per_unit);
        // Every atlas coordinate is inside the padded atlas.
        for a in &c.mesh.atlas_uvs {
            assert!(a.x * 64.0 >= PAD as f32 - 1e-3 && a.x * 64.0 <= 64.0 - PAD as f32 + 1e-3);
            assert!(a.y * 32.0 >= PAD as f32 - 1e-3 && a.y * 32.0 <= 32.0 - PAD as f32 + 1e-3);
        }
    }

    /// A strip whose two halves share the middle vertices but are mapped onto the same UV
    /// square, mirrored: one connected piece of mesh, two charts, the seam's vertices split.
    #[test]
    fn a_welded_mirror_seam_splits_into_two_charts() {
        let mut m = Mesh::default();
        for (x, u) in [(-1.0f32, 1.0f32), (0.0, 0.0), (1.0, 1.0)] {
            for y in [0.0f32, 1.0] {
                m.positions.push(Vec3::new(x, y, 0.0));
                m.normals.push(Vec3::Z);
                m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
                m.uvs.push(Vec2::new(u, y));
            }
        }
        // Vertices 0,1 (x = −1), 2,3 (x = 0), 4,5 (x = 1); counter-clockwise in 3D.
        m.indices = vec![0, 2, 3, 0, 3, 1, 2, 4, 5, 2, 5, 3];
        let c = unique_chart(&m, [32, 32]).unwrap();
        assert_eq!(c.charts, 2);
        assert_eq!(
            c.mesh.positions.len(),
            8,
            "the seam's two vertices are split"
        );
        assert_eq!(c.source, vec![0, 2, 3, 1, 2, 4, 5, 3]);
        assert!(is_unique(&c.mesh.atlas_uvs, &c.mesh.indices, [32, 32]));
    }

    /// A fan folded over itself with one winding: the chart overlaps itself and its triangles
    /// are laid out alone; a triangle without UV area gets its own plane.
    #[test]
    fn a_folded_chart_splits_and_a_degenerate_triangle_is_planar() {
        let mut m = Mesh::default();
        let uvs = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
        for (i, (u, v)) in uvs.iter().enumerate() {
            m.positions
                .push(Vec3::new(i as f32, (i * i) as f32 * 0.3, 0.0));
            m.normals.push(Vec3::Z);
            m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
            m.uvs.push(Vec2::new(*u, *v));
        }
        // (0,1,2) and (1,3,2) tile the square once; (0,1,3) covers half of it again with the
        // same winding, sharing edge 0-1.
        m.indices = vec![0, 1, 2, 0, 1, 3];
        m.positions.push(Vec3::new(0.0, 0.0, 1.0));
        m.normals.push(Vec3::Z);
        m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
        m.uvs.push(Vec2::new(0.5, 0.5));
        // A triangle whose three corners have the same UV.
        m.positions.push(Vec3::new(1.0, 0.0, 1.0));
        m.normals.push(Vec3::Z);
        m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
        m.uvs.push(Vec2::new(0.5, 0.5));
        m.positions.push(Vec3::new(0.0, 1.0, 1.0));
        m.normals.push(Vec3::Z);
        m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
        m.uvs.push(Vec2::new(0.5, 0.5));
        m.indices.extend([4, 5, 6]);
        let c = unique_chart(&m, [64, 64]).unwrap();
        assert_eq!(c.split_triangles, 2);
        assert_eq!(c.charts, 3);
        assert!(is_unique(&c.mesh.atlas_uvs, &c.mesh.indices, [64, 64]));
        // The planar triangle keeps its shape: a right isoceles triangle of legs 1.
        let t = &c.mesh.indices[6..9];
        let a = t
            .iter()
            .map(|&i| c.mesh.atlas_uvs[i as usize])
            .collect::<Vec<_>>();
        let l1 = (a[1] - a[0]).length() as f64 * 64.0;
        let l2 = (a[2] - a[0]).length() as f64 * 64.0;
        assert!(
            (l1 - c.texels_per_unit).abs() < 1e-3 * l1,
            "{l1} {}",
            c.texels_per_unit
        );
        assert!((l2 - c.texels_per_unit).abs() < 1e-3 * l2);
    }

    /// Too many charts for the atlas: one line naming the count and the size.
    #[test]
    fn too_many_charts_are_refused() {
        let m = mirrored_quads();
        let e = unique_chart(&m, [8, 8]).unwrap_err().to_string();
        assert!(e.contains("2 charts") && e.contains("8×8"), "{e}");
    }
}
