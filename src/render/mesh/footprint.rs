//! The mesh's level-zero bound (docs/filtering.md, "Meshes"): an estimate from above of the
//! most tile texels a pixel covers anywhere on the mesh, seen along the normal, so a frame in
//! which it is at most [`crate::render::shells::pipelines::LEVEL_ZERO_BOUND`] can be drawn by
//! the unfiltered shells, the same image at their cost.
//!
//! # The bound
//! * **The mesh**, once: the smallest world length of a texel step over every triangle and
//!   every grid its shells sample (the tile at `UV · repeat · tile size`, each map at
//!   `UV · map size`, the lit atlas at `atlas UV · atlas size`): `σ_min` of the 3 × 2 Jacobian
//!   from texel coordinates to the mesh's positions (the square root of the smaller eigenvalue
//!   of `JᵀJ`), and a bounding sphere. Triangles without UV or surface area are skipped (they
//!   cover nothing).
//! * **A frame**: a pixel's width across the ray is `2 w / (|P₁₁| × height)` at clip `w`
//!   (perspective and orthographic alike), largest at the sphere's largest `w`; the model
//!   scales lengths by at least `1 / ‖M⁻¹‖_F`. The bound is that width over the smallest
//!   texel.
//! * It counts the footprint along the normal. At a grazing angle a pixel covers more texels,
//!   which on a closed mesh happens at every silhouette; there the shells' parallax already
//!   averages the unfiltered frame (docs/filtering.md, "At an angle").
//! * A skinned pose must stay inside the bind pose's sphere, inflated by
//!   [`MeshFootprint::POSE_MARGIN`], and stretch no texel below `σ_min`.

use glam::{DVec2, DVec3, Mat4, Vec2, Vec3};

/// The bind pose's smallest texel and bounding sphere (the module's rules).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshFootprint {
    /// Model units of the shortest tile-texel step.
    pub texel: f32,
    pub centre: Vec3,
    pub radius: f32,
}

impl MeshFootprint {
    /// The radius's allowance for a pose (a limb's reach past the bind pose).
    pub const POSE_MARGIN: f32 = 1.5;

    /// The bound of a mesh with these `positions` and triangle `indices` over `grids`: per
    /// grid its UVs (one per vertex) and texels per unit of UV along u and v (the tile:
    /// `repeat × tile size`; a map: its size; the lit atlas: its size over its own UVs);
    /// `None` where no triangle has area in position and in a grid (nothing to bound).
    pub fn new(
        positions: &[Vec3],
        indices: &[u32],
        grids: &[(&[Vec2], [f64; 2])],
    ) -> Option<MeshFootprint> {
        let mut texel = f64::INFINITY;
        for &(uvs, [su, sv]) in grids {
            texel = texel.min(smallest_texel(positions, uvs, indices, DVec2::new(su, sv)));
        }
        if !texel.is_finite() || positions.is_empty() {
            return None;
        }
        let (lo, hi) = positions.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.as_dvec3()), hi.max(p.as_dvec3())),
        );
        let centre = 0.5 * (lo + hi);
        let radius = positions
            .iter()
            .map(|p| (p.as_dvec3() - centre).length())
            .fold(0.0, f64::max);
        Some(MeshFootprint {
            texel: texel as f32,
            centre: centre.as_vec3(),
            radius: radius as f32,
        })
    }

    /// The most tile texels a pixel covers along the normal in a frame through `clip_proj`
    /// (the projection after the host's clip matrix), `view` and `model`, on a viewport of
    /// `pixels` (width, height); infinite for a degenerate model.
    pub fn texels_per_pixel(&self, model: Mat4, view: Mat4, clip_proj: Mat4, pixels: Vec2) -> f32 {
        let mvp = clip_proj * view * model;
        let r = mvp.row(3);
        let radius = self.radius * Self::POSE_MARGIN;
        let w_max = r.truncate().dot(self.centre) + r.w + r.truncate().length() * radius;
        // σ_min(M) = 1 / ‖M⁻¹‖₂, from the largest eigenvalue of M⁻ᵀ M⁻¹.
        let inv = glam::DMat3::from_mat4(model.as_dmat4()).inverse();
        let inv_norm = largest_eigenvalue(inv.transpose() * inv).max(0.0).sqrt();
        let shortest = self.texel / inv_norm as f32;
        let pixel = pixel_width(clip_proj.x_axis.x, pixels.x)
            .max(pixel_width(clip_proj.y_axis.y, pixels.y));
        let bound = pixel * w_max.max(0.0) / shortest;
        if bound.is_finite() {
            bound
        } else {
            f32::INFINITY
        }
    }
}

/// A pixel's width across the ray per unit of clip `w`, along an axis the projection scales
/// by `scale` into a viewport of `pixels` pixels: `2 / (|scale| × pixels)` (perspective and
/// orthographic alike).
pub(super) fn pixel_width(scale: f32, pixels: f32) -> f32 {
    2.0 / (scale.abs() * pixels.abs()).max(f32::MIN_POSITIVE)
}

/// The smallest world length of a texel step of a grid of `scale` texels per unit of `uvs`,
/// over every triangle with area (infinite where none has).
fn smallest_texel(positions: &[Vec3], uvs: &[Vec2], indices: &[u32], scale: DVec2) -> f64 {
    let mut texel = f64::INFINITY;
    for t in indices.chunks_exact(3) {
        let p = [0, 1, 2].map(|k| positions[t[k] as usize].as_dvec3());
        let q = [0, 1, 2].map(|k| uvs[t[k] as usize].as_dvec2() * scale);
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let (d1, d2) = (q[1] - q[0], q[2] - q[0]);
        let det = d1.perp_dot(d2);
        let area = e1.cross(e2).length();
        let extent = e1.length().max(e2.length());
        if det.abs() < 1e-12 || area <= 1e-9 * extent * extent {
            continue;
        }
        // J = [e1 e2] [d1 d2]⁻¹: the world step of one texel along tile x and y.
        let jx = (e1 * d2.y - e2 * d1.y) / det;
        let jy = (e2 * d1.x - e1 * d2.x) / det;
        let (a, b, c) = (jx.dot(jx), jx.dot(jy), jy.dot(jy));
        // The smaller eigenvalue of [[a, b], [b, c]].
        let half = 0.5 * (a + c);
        let low = half - (0.25 * (a - c) * (a - c) + b * b).sqrt();
        texel = texel.min(low.max(0.0).sqrt());
    }
    texel
}

/// The largest eigenvalue of the symmetric `a` (the trigonometric closed form for 3 × 3).
fn largest_eigenvalue(a: glam::DMat3) -> f64 {
    let m = |r: usize, c: usize| a.col(c)[r];
    let p1 = m(0, 1).powi(2) + m(0, 2).powi(2) + m(1, 2).powi(2);
    let q = (m(0, 0) + m(1, 1) + m(2, 2)) / 3.0;
    let p2 = (m(0, 0) - q).powi(2) + (m(1, 1) - q).powi(2) + (m(2, 2) - q).powi(2) + 2.0 * p1;
    if p2 <= 0.0 {
        return q;
    }
    let p = (p2 / 6.0).sqrt();
    let b = (a - glam::DMat3::from_diagonal(glam::DVec3::splat(q))) * (1.0 / p);
    let phi = (0.5 * b.determinant()).clamp(-1.0, 1.0).acos() / 3.0;
    q + 2.0 * p * phi.cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    /// On the patch's plane mesh the smallest texel is the tile's texel; stretching the mesh
    /// along x leaves the texel along y the smallest; a sheared chart's is the Jacobian's
    /// smaller singular value, against a brute-force minimum over directions.
    #[test]
    fn the_smallest_texel_is_the_jacobians_smaller_singular_value() {
        let m = Mesh::patch_plane(2.0, 8, 4.0).unwrap();
        let f = MeshFootprint::new(&m.positions, &m.indices, &[(&m.uvs, [128.0, 128.0])]).unwrap();
        // 4 units across, 4 tiles of 32 texels.
        assert!((f.texel - 4.0 / 128.0).abs() < 1e-6, "{}", f.texel);
        let stretched: Vec<Vec3> = m
            .positions
            .iter()
            .map(|p| *p * Vec3::new(3.0, 1.0, 1.0))
            .collect();
        let g = MeshFootprint::new(&stretched, &m.indices, &[(&m.uvs, [128.0, 128.0])]).unwrap();
        assert!((g.texel - f.texel).abs() < 1e-6, "{} {}", g.texel, f.texel);
        // One triangle, its UVs sheared: brute force over 3600 directions.
        let p = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.2, 0.1),
            Vec3::new(0.3, 0.8, -0.2),
        ];
        let uv = [Vec2::ZERO, Vec2::new(0.5, 0.1), Vec2::new(0.2, 0.7)];
        let h = MeshFootprint::new(&p, &[0, 1, 2], &[(&uv, [1.0, 1.0])]).unwrap();
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
        let brute = (0..3600)
            .map(|i| {
                let a = i as f32 * std::f32::consts::PI / 1800.0;
                let dir = Vec2::new(a.cos(), a.sin());
                // dir = s d1 + t d2, the world step s e1 + t e2.
                let det = d1.perp_dot(d2);
                let (s, t) = (dir.perp_dot(d2) / det, d1.perp_dot(dir) / det);
                (e1 * s + e2 * t).length()
            })
            .fold(f32::INFINITY, f32::min);
        assert!(
            (h.texel - brute).abs() < 1e-3 * brute,
            "{} {}",
            h.texel,
            brute
        );
    }

    /// Seen straight down through an orthographic projection of the plane, one pixel covering
    /// `k` texels, the bound reads `k` (the orthographic pixel does not grow with depth); a
    /// perspective camera twice as far reads about twice its nearer value.
    #[test]
    fn the_bound_is_the_pixels_width_over_the_texel() {
        let m = Mesh::patch_plane(2.0, 8, 4.0).unwrap();
        let f = MeshFootprint::new(&m.positions, &m.indices, &[(&m.uvs, [128.0, 128.0])]).unwrap();
        let pixels = Vec2::splat(64.0);
        // 64 pixels over `span` world units: span / 64 / texel texels a pixel.
        for k in [0.5f32, 2.0] {
            let span = k * 64.0 * f.texel;
            // Orthographic: x and y scaled to [-1, 1] over the span, w = 1.
            let proj = Mat4::from_scale(Vec3::new(2.0 / span, -2.0 / span, 0.1));
            let b = f.texels_per_pixel(Mat4::IDENTITY, Mat4::IDENTITY, proj, pixels);
            assert!((b - k).abs() < 1e-4 * k, "{k}: {b}");
        }
        let at = |d: f32| {
            let cam = crate::render::camera::Camera {
                position: Vec3::new(0.0, 0.0, d),
                target: Vec3::ZERO,
                fov_deg: 30.0,
            };
            f.texels_per_pixel(Mat4::IDENTITY, cam.view(), cam.proj(1.0), pixels)
        };
        let (near, far) = (at(20.0), at(40.0));
        // A model scaled by 2 along x and 0.5 along z: its shortest step is halved.
        let squashed = Mat4::from_scale(Vec3::new(2.0, 1.0, 0.5));
        let cam = crate::render::camera::Camera {
            position: Vec3::new(0.0, 0.0, 20.0),
            target: Vec3::ZERO,
            fov_deg: 30.0,
        };
        let s = f.texels_per_pixel(squashed, cam.view(), cam.proj(1.0), pixels);
        let r0 = f.radius * MeshFootprint::POSE_MARGIN;
        // The sphere's far side at 20 + r0 / 2 (z scaled by 0.5): w grows by the radius times
        // the row's length, |(0, 0, −0.5)| r0.
        let expected = near * 2.0 * (20.0 + 0.5 * r0) / (20.0 + r0);
        assert!((s - expected).abs() < 1e-3 * expected, "{s} {expected}");
        let r = f.radius * MeshFootprint::POSE_MARGIN;
        let expected = (40.0 + r) / (20.0 + r);
        assert!((far / near - expected).abs() < 1e-4, "{near} {far}");
    }
}
