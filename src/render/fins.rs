//! What the patch's and the meshes' fins share: the view-angle opacity (twin of
//! `shaders/include/fin.glsl`), and the patch's fin layout (twin of `shaders/shell_fin.vert`).
//!
//! A fin is a quad standing on a surface line, from the skin to the fur's top, showing the
//! volume's vertical slice under the line. Its opacity comes from its faces' `d = eye · N`
//! ([`fin_opacity`]): 1 at a true silhouette, fading to 0 as `min |d|` reaches the fade.
//!
//! **The patch's fins** ([`PatchFins`]) stand on the lines `x = const` and `y = const` every
//! `1/slices` of a tile, and on the patch's four edges; each line is cut into segments of
//! that length, so the opacity, taken at a segment's midpoint, follows the view across the
//! patch. All faces of the flat patch share the normal, so no inner line is a silhouette:
//! fins show where the patch is seen at grazing angles (`|d| < fade`), where the shells'
//! layers part, and along the patch's edges seen from the side ([docs/fins-lod-shading.md]).
//!
//! [docs/fins-lod-shading.md]: ../../../docs/fins-lod-shading.md

use glam::{Vec2, Vec3};

/// The opacity of a fin whose faces see the eye at `d0` and `d1` (`None`: a boundary edge),
/// fading over `fade` (`0`: only silhouettes and exactly edge-on faces).
pub fn fin_opacity(d0: f32, d1: Option<f32>, fade: f32) -> f32 {
    if let Some(d1) = d1 {
        if d0 * d1 <= 0.0 {
            return 1.0;
        }
    }
    let m = d1.map_or(d0.abs(), |d1| d0.abs().min(d1.abs()));
    if fade > 0.0 {
        (1.0 - m / fade).clamp(0.0, 1.0)
    } else if m == 0.0 {
        1.0
    } else {
        0.0
    }
}

/// `eye · N` of the face `p0 p1 p2` (counter-clockwise front) for the unit direction
/// `eye_dir` toward the eye; a degenerate face counts as facing the eye.
pub fn face_dot(eye_dir: Vec3, p0: Vec3, p1: Vec3, p2: Vec3) -> f32 {
    let n = (p1 - p0).cross(p2 - p0);
    let len = n.length();
    if len > 1e-30 {
        eye_dir.dot(n) / len
    } else {
        1.0
    }
}

/// The most fin slices per tile and axis (`render.fin_slices`).
pub const MAX_FIN_SLICES: u32 = 4096;

/// The most fin segments a side a frame of the patch may draw (the scene's check of
/// `render.repeat × fin_slices` states the same bound).
pub const MAX_SEGMENTS: u32 = 4096;

/// The patch's fins for a patch of half extent `half_extent` and tiles of `tile_size`, cut
/// `slices` times per tile along each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchFins {
    pub half_extent: f32,
    pub tile_size: [f32; 2],
    pub slices: u32,
}

/// One fin of the patch: its foot from `a` to `b` (patch space, z = 0), and whether it stands
/// on the patch's edge (one face).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchFin {
    pub a: Vec2,
    pub b: Vec2,
    pub boundary: bool,
}

impl PatchFins {
    /// The segments along x and along y: `ceil(2 half_extent / step)` each, the step
    /// `tile_size / slices` (a last, shorter segment ends on the edge; a remainder under 10⁻⁴
    /// of a step is rounding, not a segment).
    pub fn segments(&self) -> [u32; 2] {
        let n = |tile: f32| {
            let step = tile / self.slices.max(1) as f32;
            let n = (2.0 * self.half_extent / step - 1e-4).ceil();
            if n.is_finite() {
                n.clamp(1.0, u32::MAX as f32 / 4.0) as u32
            } else {
                1
            }
        };
        [n(self.tile_size[0]), n(self.tile_size[1])]
    }

    /// How many fins: `(n_y + 1) n_x` along x (on the lines y = const), then `(n_x + 1) n_y`
    /// along y.
    pub fn count(&self) -> u64 {
        let [nx, ny] = self.segments().map(u64::from);
        (ny + 1) * nx + (nx + 1) * ny
    }

    /// Fin `i` as `shaders/shell_fin.vert` places it (`i < count()`).
    pub fn fin(&self, i: u64) -> PatchFin {
        let [nx, ny] = self.segments().map(u64::from);
        let first = (ny + 1) * nx;
        let along_x = i < first;
        let r = if along_x { i } else { i - first };
        let (segs, lines) = if along_x { (nx, ny) } else { (ny, nx) };
        let (line, seg) = (r / segs, r % segs);
        let step = |tile: f32| tile / self.slices.max(1) as f32;
        let (s_along, s_across) = if along_x {
            (step(self.tile_size[0]), step(self.tile_size[1]))
        } else {
            (step(self.tile_size[1]), step(self.tile_size[0]))
        };
        let h = self.half_extent;
        let a0 = -h + seg as f32 * s_along;
        let a1 = (a0 + s_along).min(h);
        let c = if line == lines {
            h
        } else {
            (-h + line as f32 * s_across).min(h)
        };
        let (a, b) = if along_x {
            (Vec2::new(a0, c), Vec2::new(a1, c))
        } else {
            (Vec2::new(c, a0), Vec2::new(c, a1))
        };
        PatchFin {
            a,
            b,
            boundary: line == 0 || line == lines,
        }
    }

    /// The opacity of fin `f` seen from the patch-space `eye`: both faces have the normal +z,
    /// so `d` is the eye direction's z at the fin's midpoint.
    pub fn opacity(f: &PatchFin, eye: Vec3, fade: f32) -> f32 {
        let mid = 0.5 * (f.a + f.b);
        let d = (eye - mid.extend(0.0)).normalize_or_zero().z;
        fin_opacity(d, (!f.boundary).then_some(d), fade)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fins cover every line of the grid once, end to end, and the patch's four edges are
    /// the boundary ones.
    #[test]
    fn the_patch_fins_tile_the_grid_lines_and_its_edges() {
        for (half, tile, slices) in [(96.0, [64.0, 64.0], 8), (10.0, [7.0, 3.0], 2)] {
            let p = PatchFins {
                half_extent: half,
                tile_size: tile,
                slices,
            };
            let [nx, ny] = p.segments();
            let fins: Vec<PatchFin> = (0..p.count()).map(|i| p.fin(i)).collect();
            // Length along each line: the patch's side.
            let mut lines: std::collections::BTreeMap<(bool, i64), f32> = Default::default();
            for f in &fins {
                let along_x = f.a.y == f.b.y;
                assert!(along_x || f.a.x == f.b.x);
                let across = if along_x { f.a.y } else { f.a.x };
                assert!(across.abs() <= half);
                let on_edge = across.abs() == half;
                assert_eq!(f.boundary, on_edge, "{f:?}");
                *lines
                    .entry((along_x, (across * 1000.0).round() as i64))
                    .or_default() += (f.b - f.a).length();
            }
            assert_eq!(lines.len() as u32, (ny + 1) + (nx + 1));
            for l in lines.values() {
                assert!((l - 2.0 * half).abs() < 1e-3 * half, "{l}");
            }
        }
        // 3 tiles of 8 slices: 24 segments, 25 lines a side.
        let p = PatchFins {
            half_extent: 96.0,
            tile_size: [64.0, 64.0],
            slices: 8,
        };
        assert_eq!(p.segments(), [24, 24]);
        assert_eq!(p.count(), 2 * 25 * 24);
    }

    /// From above no fin shows, edge-on every fin is opaque, and in between the opacity
    /// follows the fade.
    #[test]
    fn patch_fins_show_at_grazing_angles_only() {
        let p = PatchFins {
            half_extent: 1.0,
            tile_size: [1.0, 1.0],
            slices: 2,
        };
        let all = |eye: Vec3| (0..p.count()).map(move |i| PatchFins::opacity(&p.fin(i), eye, 0.3));
        assert!(all(Vec3::new(0.0, 0.0, 50.0)).all(|o| o == 0.0));
        assert!(all(Vec3::new(0.0, -1e6, 0.0)).all(|o| o == 1.0));
        let o = PatchFins::opacity(&p.fin(0), Vec3::new(0.0, -1e6, 0.15e6), 0.3);
        assert!((o - (1.0 - 0.1483 / 0.3)).abs() < 1e-3, "{o}");
    }
}
