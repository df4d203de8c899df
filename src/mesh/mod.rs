//! Triangle meshes the fur grows on: indexed positions, normals, tangents and UV0, and the two
//! procedural meshes that need no file (a torus and a plane).
//!
//! # Frames
//! Each vertex carries its surface frame: the normal `N`, the tangent `T` along `∂P/∂u` (so
//! the fur tile's x axis follows the texture's u, as artists see it), and the handedness `w`
//! (±1) with the bitangent `B = w·(N × T)` along `∂P/∂v`. The baked transfer lives in the
//! tile's frame (z the skin normal, x and y the tile axes); a vertex's frame is where that
//! tile is laid down, and `sh::rotation` turns the environment into it.
//!
//! # The procedural torus
//! Major radius `R` (centre to tube centre), minor radius `r`, `u` once around the z axis and
//! `v` once around the tube, both in `[0, 1]`: `P(u, v) = ((R + r cos 2πv) cos 2πu,
//! (R + r cos 2πv) sin 2πu, r sin 2πv)`. Its outer half is curved positively and its inner half
//! negatively, so it exercises both signs of Gaussian curvature. The seam vertices are
//! duplicated (`u = 0` and `u = 1` at the same position, likewise `v`), so with a whole
//! `uv_repeat` the repeated tile continues across the seam without a jump.

pub mod anim;
pub mod chart;
pub mod clusters;
pub mod creature;
pub mod edges;
pub mod frames;
mod gltf;
pub mod skin;

pub use self::gltf::{FurSelect, MAX_INDICES};

use glam::{Vec2, Vec3, Vec4};

use crate::error::{Error, Result};

/// The most vertices a procedural mesh may have (its index type is `u32`).
pub const MAX_VERTICES: u64 = 1 << 24;

/// An indexed triangle mesh with one frame and one UV per vertex (`Default`: empty).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// Unit tangents along `∂P/∂u` in xyz, the handedness `±1` in w.
    pub tangents: Vec<Vec4>,
    pub uvs: Vec<Vec2>,
    /// The lit atlas's unique chart ([`chart`]): empty, the atlas is mapped over `uvs`; else
    /// one per vertex, inside `[0, 1]²`, no two triangles on the same texels.
    pub atlas_uvs: Vec<Vec2>,
    /// Where fur grows ([`Mesh::fur_mask`]'s note): empty, everywhere; else one factor per
    /// vertex in `[0, 1]` that scales the fur's opacity, 0 drawing the bare skin.
    pub fur_mask: Vec<f32>,
    /// Three per triangle, counter-clockwise seen from the side the normals point to.
    pub indices: Vec<u32>,
}

/// A mesh with what moves it: `bind` in bind space and its [`skin::Rig`], or a static mesh
/// (`rig` is `None`) as [`Mesh::load_gltf`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    pub bind: Mesh,
    pub rig: Option<skin::Rig>,
}

impl Character {
    /// The mesh at the rest pose (the bind mesh itself when there is no rig).
    pub fn rest(&self) -> Mesh {
        match &self.rig {
            Some(r) => r.rest_mesh(&self.bind),
            None => self.bind.clone(),
        }
    }

    /// The mesh posed by `animation` (a name or an index) at `t` seconds, on the CPU (f64).
    pub fn posed(&self, animation: &str, t: f32) -> Result<Mesh> {
        let rig = self.rig.as_ref().ok_or_else(|| Error::Argument {
            field: "animation",
            value: animation.to_string(),
            allowed: "none: the mesh has no skin or animation".into(),
        })?;
        let a = rig.find_animation(animation)?;
        Ok(rig.skin(&self.bind, &rig.joint_matrices(&rig.pose(Some(a), t))))
    }
}

fn grid_size(field: &'static str, value: u32, min: u32) -> Result<()> {
    if value < min || u64::from(value) + 1 > 4096 {
        return Err(Error::Argument {
            field,
            value: value.to_string(),
            allowed: format!("{min} ..= 4095"),
        });
    }
    Ok(())
}

/// Indices of a `(cols + 1) × (rows + 1)` vertex grid (row-major), two triangles per cell,
/// counter-clockwise in (u, v).
fn grid_indices(cols: u32, rows: u32) -> Vec<u32> {
    let stride = cols + 1;
    let mut out = Vec::with_capacity((cols * rows * 6) as usize);
    for j in 0..rows {
        for i in 0..cols {
            let a = j * stride + i;
            let (b, c, d) = (a + 1, a + stride, a + stride + 1);
            out.extend_from_slice(&[a, b, d, a, d, c]);
        }
    }
    out
}

impl Mesh {
    /// The torus of the module note, `segments` cells around z and `rings` around the tube.
    pub fn torus(major: f32, minor: f32, segments: u32, rings: u32) -> Result<Mesh> {
        if !(major.is_finite() && minor.is_finite() && minor > 0.0 && major > minor) {
            return Err(Error::Argument {
                field: "torus radii",
                value: format!("major {major}, minor {minor}"),
                allowed: "finite, 0 < minor < major".into(),
            });
        }
        grid_size("torus segments", segments, 3)?;
        grid_size("torus rings", rings, 3)?;
        let tau = std::f32::consts::TAU;
        let mut m = Mesh::with_capacity((segments + 1) * (rings + 1));
        for j in 0..=rings {
            let v = j as f32 / rings as f32;
            let (sv, cv) = (tau * v).sin_cos();
            for i in 0..=segments {
                let u = i as f32 / segments as f32;
                let (su, cu) = (tau * u).sin_cos();
                let ring = major + minor * cv;
                m.positions
                    .push(Vec3::new(ring * cu, ring * su, minor * sv));
                m.normals.push(Vec3::new(cv * cu, cv * su, sv));
                // ∂P/∂u ∝ (−sin 2πu, cos 2πu, 0); ∂P/∂v ∝ (−sin 2πv cos 2πu, −sin 2πv sin 2πu,
                // cos 2πv) = N × T, so the handedness is +1.
                m.tangents.push(Vec4::new(-su, cu, 0.0, 1.0));
                m.uvs.push(Vec2::new(u, v));
            }
        }
        m.indices = grid_indices(segments, rings);
        Ok(m)
    }

    /// A flat square in z = 0 spanning `[−half_extent, half_extent]²`, `segments` cells a side,
    /// u along +x and v along +y: the patch renderer's skin as a mesh.
    pub fn plane(half_extent: f32, segments: u32) -> Result<Mesh> {
        if !(half_extent.is_finite() && half_extent > 0.0) {
            return Err(Error::Argument {
                field: "plane half_extent",
                value: half_extent.to_string(),
                allowed: "finite, > 0".into(),
            });
        }
        grid_size("plane segments", segments, 1)?;
        let mut m = Mesh::with_capacity((segments + 1) * (segments + 1));
        for j in 0..=segments {
            let v = j as f32 / segments as f32;
            for i in 0..=segments {
                let u = i as f32 / segments as f32;
                m.positions.push(Vec3::new(
                    (2.0 * u - 1.0) * half_extent,
                    (2.0 * v - 1.0) * half_extent,
                    0.0,
                ));
                m.normals.push(Vec3::Z);
                m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
                m.uvs.push(Vec2::new(u, v));
            }
        }
        m.indices = grid_indices(segments, segments);
        Ok(m)
    }

    /// [`Mesh::plane`] with its UVs moved so that `uv · repeat` is the patch renderer's tile
    /// coordinate `x / tile size` (tile size `2·half_extent / repeat`): the patch's tile origin
    /// is world 0, the plane's UV origin its corner, half a tile apart when `repeat` is odd.
    /// UV0 moves by `frac(repeat / 2) / repeat` (nothing for an even repeat, the mesh is then
    /// [`Mesh::plane`]'s); the lit atlas keeps the square's own `[0, 1]²` as its unique chart
    /// (`atlas_uvs`). Maps over the UVs move with UV0.
    pub fn patch_plane(half_extent: f32, segments: u32, repeat: f32) -> Result<Mesh> {
        if !(repeat.is_finite() && repeat > 0.0) {
            return Err(Error::Argument {
                field: "plane repeat",
                value: repeat.to_string(),
                allowed: "finite, > 0".into(),
            });
        }
        let mut m = Mesh::plane(half_extent, segments)?;
        // The corner (uv 0) is −repeat/2 tiles from world 0: shift by its fraction.
        let shift = (0.5 * repeat).fract() / repeat;
        if shift != 0.0 {
            m.atlas_uvs = m.uvs.clone();
            m.uvs.iter_mut().for_each(|t| *t -= Vec2::splat(shift));
        }
        Ok(m)
    }

    fn with_capacity(n: u32) -> Mesh {
        let n = n as usize;
        Mesh {
            positions: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
            tangents: Vec::with_capacity(n),
            uvs: Vec::with_capacity(n),
            atlas_uvs: vec![],
            fur_mask: vec![],
            indices: vec![],
        }
    }

    /// Turns a +Y-up mesh (glTF's convention, front facing +Z) to furprt's +Z up:
    /// `(x, y, z) → (x, −z, y)`, a rotation by +90° about x applied to positions, normals and
    /// tangents. Exact (a swap and a negation), so a y-up file and its z-up twin are the same
    /// mesh bit for bit; the front then faces −Y.
    pub fn y_up_to_z_up(&mut self) {
        let turn = |v: Vec3| Vec3::new(v.x, -v.z, v.y);
        self.positions.iter_mut().for_each(|p| *p = turn(*p));
        self.normals.iter_mut().for_each(|n| *n = turn(*n));
        self.tangents
            .iter_mut()
            .for_each(|t| *t = turn(t.truncate()).extend(t.w));
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Checks what every later stage assumes: the attribute arrays agree in length, every
    /// value is finite, normals and tangents are unit, handedness is ±1, the indices form
    /// whole triangles inside the vertex range, and the size is within [`MAX_VERTICES`].
    /// `origin` names the mesh in the error.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let n = self.positions.len();
        let bad = |field: &str, value: String, allowed: &str| Error::SceneField {
            origin: origin.to_string(),
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if n as u64 > MAX_VERTICES || n == 0 {
            return Err(bad(
                "vertices",
                n.to_string(),
                &format!("1 ..= {MAX_VERTICES}"),
            ));
        }
        for (field, len) in [
            ("normals", self.normals.len()),
            ("tangents", self.tangents.len()),
            ("uvs", self.uvs.len()),
        ] {
            if len != n {
                return Err(bad(
                    field,
                    format!("{len} values"),
                    &format!("{n}, one per vertex"),
                ));
            }
        }
        if !self.atlas_uvs.is_empty() && self.atlas_uvs.len() != n {
            return Err(bad(
                "atlas_uvs",
                format!("{} values", self.atlas_uvs.len()),
                &format!("none, or {n}: one per vertex"),
            ));
        }
        if !self.fur_mask.is_empty() && self.fur_mask.len() != n {
            return Err(bad(
                "fur_mask",
                format!("{} values", self.fur_mask.len()),
                &format!("none, or {n}: one per vertex"),
            ));
        }
        if let Some(i) = self.fur_mask.iter().position(|m| !(0.0..=1.0).contains(m)) {
            return Err(bad(
                &format!("fur_mask[{i}]"),
                self.fur_mask[i].to_string(),
                "0 ..= 1",
            ));
        }
        let finite = self.positions.iter().all(|p| p.is_finite())
            && self
                .uvs
                .iter()
                .chain(&self.atlas_uvs)
                .all(|t| t.is_finite());
        if !finite {
            return Err(bad("positions / uvs", "NaN or Inf".into(), "finite values"));
        }
        let unit = |v: Vec3| (v.length() - 1.0).abs() < 1e-3;
        if let Some(i) = self.normals.iter().position(|v| !unit(*v)) {
            return Err(bad(
                &format!("normals[{i}]"),
                format!("{}", self.normals[i]),
                "unit length",
            ));
        }
        if let Some(i) = self
            .tangents
            .iter()
            .position(|t| !unit(t.truncate()) || t.w.abs() != 1.0)
        {
            return Err(bad(
                &format!("tangents[{i}]"),
                format!("{}", self.tangents[i]),
                "unit xyz and w = ±1",
            ));
        }
        if self.indices.len() % 3 != 0 {
            return Err(bad(
                "indices",
                format!("{} values", self.indices.len()),
                "a multiple of 3",
            ));
        }
        if let Some(i) = self.indices.iter().position(|&i| i as usize >= n) {
            return Err(bad(
                &format!("indices[{i}]"),
                self.indices[i].to_string(),
                &format!("0 ..< {n} (the vertex count)"),
            ));
        }
        Ok(())
    }

    /// The per-vertex attributes at `source` (vertex `i` of the result copies vertex
    /// `source[i]`), without triangles: the vertices of a split of this mesh.
    pub fn gather(&self, source: &[u32]) -> Mesh {
        fn pick<T: Copy>(v: &[T], source: &[u32]) -> Vec<T> {
            if v.is_empty() {
                return vec![];
            }
            source.iter().map(|&s| v[s as usize]).collect()
        }
        Mesh {
            positions: pick(&self.positions, source),
            normals: pick(&self.normals, source),
            tangents: pick(&self.tangents, source),
            uvs: pick(&self.uvs, source),
            atlas_uvs: pick(&self.atlas_uvs, source),
            fur_mask: pick(&self.fur_mask, source),
            indices: vec![],
        }
    }

    /// Appends a copy of each vertex `source[i]`, every per-vertex attribute as [`Mesh::gather`]
    /// picks them; the triangles are left as they are.
    pub fn extend_copies(&mut self, source: &[u32]) {
        let copies = self.gather(source);
        fn append<T>(to: &mut Vec<T>, from: Vec<T>) {
            if !to.is_empty() {
                to.extend(from);
            }
        }
        append(&mut self.positions, copies.positions);
        append(&mut self.normals, copies.normals);
        append(&mut self.tangents, copies.tangents);
        append(&mut self.uvs, copies.uvs);
        append(&mut self.atlas_uvs, copies.atlas_uvs);
        append(&mut self.fur_mask, copies.fur_mask);
    }

    /// The length of the diagonal of the positions' axis-aligned bounding box (0 when empty).
    pub fn bounding_diagonal(&self) -> f64 {
        let Some(first) = self.positions.first() else {
            return 0.0;
        };
        let (lo, hi) = self
            .positions
            .iter()
            .fold((*first, *first), |(l, h), p| (l.min(*p), h.max(*p)));
        (hi - lo).as_dvec3().length()
    }

    /// The sum of the triangles' areas.
    pub fn area(&self) -> f64 {
        self.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.positions[t[k] as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}
