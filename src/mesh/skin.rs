//! Skins: a node hierarchy, the joints that move a mesh's vertices, and linear blend skinning.
//!
//! # Linear blend skinning (glTF 2.0, "Skins")
//! Joint `j` is a node with an inverse bind matrix `B_j`. In a pose whose nodes have world
//! matrices `W`, the joint matrix is `J_j = W_{node(j)} · B_j`, and a vertex with joints
//! `j_0..j_3` and weights `w_0..w_3` (normalised to sum 1 at load) moves to
//! `p' = Σ w_i J_{j_i} p` with normals `n' ∝ Σ w_i J_{j_i}^{-T} n` and tangents
//! `t' = Σ w_i J_{j_i} t` (re-orthogonalised against `n'`).
//!
//! A file may join several skins and unskinned primitives into one mesh, so the joints of all
//! of them form one palette ([`Rig::palette`]): each skin's joints in order, and for each
//! unskinned primitive under an animated node one entry `(node, W_node(rest)^{-1})`, its
//! vertices bound to it with weight 1 (so they follow that node rigidly). Vertices are stored
//! in bind space: `J` at the rest pose gives the mesh a static viewer sees
//! ([`Rig::rest_mesh`]).

use glam::{DMat3, DMat4, DVec3, Mat4};

use super::anim::{Animation, Trs};
use super::{frames, Mesh};
use crate::error::{Error, Result};

/// The most joints one palette may have (the skinning pass's joint buffer is sized by it).
pub const MAX_JOINTS: usize = 1024;

/// The node hierarchy: each node's parent and its rest (file) transform.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    parents: Vec<Option<usize>>,
    /// Nodes sorted so that every parent comes before its children.
    order: Vec<usize>,
    pub rest: Vec<Trs>,
}

impl Skeleton {
    /// Checks that every parent index is in range and that the hierarchy has no cycle.
    pub fn new(parents: Vec<Option<usize>>, rest: Vec<Trs>) -> Result<Skeleton> {
        let n = parents.len();
        let bad = |field: String, value: String, allowed: &str| Error::Argument {
            field: "skeleton",
            value: format!("{field} = {value}"),
            allowed: allowed.to_string(),
        };
        if rest.len() != n {
            return Err(bad(
                "rest transforms".into(),
                rest.len().to_string(),
                "one per node",
            ));
        }
        if let Some(i) = parents.iter().position(|p| p.is_some_and(|p| p >= n)) {
            return Err(bad(
                format!("nodes[{i}].parent"),
                format!("{:?}", parents[i]),
                &format!("a node index below {n}"),
            ));
        }
        // Depth-first from the roots; a node never reached lies on a cycle.
        let mut children = vec![vec![]; n];
        for (i, p) in parents.iter().enumerate() {
            if let Some(p) = *p {
                children[p].push(i);
            }
        }
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = (0..n).filter(|&i| parents[i].is_none()).collect();
        while let Some(i) = stack.pop() {
            order.push(i);
            stack.extend(children[i].iter().copied());
        }
        if order.len() != n {
            let mut seen = vec![false; n];
            order.iter().for_each(|&i| seen[i] = true);
            let i = seen.iter().position(|s| !s).unwrap_or(0);
            return Err(bad(
                format!("nodes[{i}]"),
                "on a cycle of parents".into(),
                "a hierarchy without cycles",
            ));
        }
        Ok(Skeleton {
            parents,
            order,
            rest,
        })
    }

    pub fn len(&self) -> usize {
        self.parents.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// Every node's world matrix for the local transforms `pose` (one per node), in f64.
    pub fn world(&self, pose: &[Trs]) -> Vec<DMat4> {
        let mut world = vec![DMat4::IDENTITY; self.len()];
        for &i in &self.order {
            let local = pose.get(i).unwrap_or(&self.rest[i]).matrix().as_dmat4();
            world[i] = match self.parents[i] {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        world
    }
}

/// One palette entry: a node and its inverse bind matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    pub node: usize,
    pub inverse_bind: Mat4,
}

/// What moves a mesh: the hierarchy, the joint palette, each vertex's influences and the
/// file's animations.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub skeleton: Skeleton,
    pub palette: Vec<Joint>,
    /// Per vertex: four palette indices and their weights, which sum to 1.
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
    pub animations: Vec<Animation>,
}

impl Rig {
    /// Checks the palette (1 ..= [`MAX_JOINTS`] entries, nodes in range, finite invertible
    /// inverse bind matrices) and the influences (one per vertex of a `vertices`-vertex mesh,
    /// palette indices in range, finite non-negative weights with a positive sum, which are
    /// normalised here). `origin` names the mesh in the error.
    pub fn new(
        origin: &str,
        skeleton: Skeleton,
        palette: Vec<Joint>,
        joints: Vec<[u16; 4]>,
        mut weights: Vec<[f32; 4]>,
        animations: Vec<Animation>,
        vertices: usize,
    ) -> Result<Rig> {
        let bad = |field: String, value: String, allowed: String| Error::SceneField {
            origin: origin.to_string(),
            field,
            value,
            allowed,
        };
        if palette.is_empty() || palette.len() > MAX_JOINTS {
            return Err(bad(
                "joints".into(),
                palette.len().to_string(),
                format!("1 ..= {MAX_JOINTS}"),
            ));
        }
        for (j, joint) in palette.iter().enumerate() {
            if joint.node >= skeleton.len() {
                return Err(bad(
                    format!("joints[{j}]"),
                    format!("node {}", joint.node),
                    format!("a node index below {}", skeleton.len()),
                ));
            }
            let det = joint.inverse_bind.as_dmat4().determinant();
            if !joint.inverse_bind.is_finite() || !det.is_finite() || det.abs() < 1e-12 {
                return Err(bad(
                    format!("inverseBindMatrices[{j}]"),
                    format!("determinant {det}"),
                    "a finite, invertible matrix".into(),
                ));
            }
        }
        for (field, len) in [("JOINTS_0", joints.len()), ("WEIGHTS_0", weights.len())] {
            if len != vertices {
                return Err(bad(
                    field.into(),
                    format!("{len} values"),
                    format!("{vertices}, one per vertex"),
                ));
            }
        }
        if let Some(v) = joints
            .iter()
            .position(|js| js.iter().any(|&j| usize::from(j) >= palette.len()))
        {
            return Err(bad(
                format!("JOINTS_0[{v}]"),
                format!("{:?}", joints[v]),
                format!("joint indices below {} (the joint count)", palette.len()),
            ));
        }
        for (v, w) in weights.iter_mut().enumerate() {
            let sum: f32 = w.iter().sum();
            if !w.iter().all(|x| x.is_finite() && *x >= 0.0)
                || sum.is_nan()
                || sum <= 0.0
                || !sum.is_finite()
            {
                return Err(bad(
                    format!("WEIGHTS_0[{v}]"),
                    format!("{w:?}"),
                    "finite, non-negative weights with a positive sum".into(),
                ));
            }
            if sum != 1.0 {
                w.iter_mut().for_each(|x| *x /= sum);
            }
        }
        for (a, anim) in animations.iter().enumerate() {
            if let Some(c) = anim.channels.iter().find(|c| c.node >= skeleton.len()) {
                return Err(bad(
                    format!("animations[{a}].channels"),
                    format!("node {}", c.node),
                    format!("a node index below {}", skeleton.len()),
                ));
            }
        }
        Ok(Rig {
            skeleton,
            palette,
            joints,
            weights,
            animations,
        })
    }

    /// The joint matrices `J_j = W_{node(j)} · B_j` for the nodes' local transforms `pose`.
    pub fn joint_matrices(&self, pose: &[Trs]) -> Vec<DMat4> {
        let world = self.skeleton.world(pose);
        self.palette
            .iter()
            .map(|j| world[j.node] * j.inverse_bind.as_dmat4())
            .collect()
    }

    /// The local transforms of animation `animation` at time `t` (the rest pose for `None`).
    pub fn pose(&self, animation: Option<usize>, t: f32) -> Vec<Trs> {
        match animation.and_then(|a| self.animations.get(a)) {
            Some(a) => a.pose(&self.skeleton.rest, t),
            None => self.skeleton.rest.clone(),
        }
    }

    /// The animation named `name`, or with that index.
    pub fn find_animation(&self, name: &str) -> Result<usize> {
        if let Some(i) = self.animations.iter().position(|a| a.name == name) {
            return Ok(i);
        }
        match name.parse::<usize>() {
            Ok(i) if i < self.animations.len() => Ok(i),
            _ => {
                let names: Vec<String> = self
                    .animations
                    .iter()
                    .enumerate()
                    .map(|(i, a)| format!("{i} `{}`", a.name))
                    .collect();
                Err(Error::Argument {
                    field: "animation",
                    value: name.to_string(),
                    allowed: if names.is_empty() {
                        "none: the mesh has no animations".into()
                    } else {
                        format!("a name or index of {}", names.join(", "))
                    },
                })
            }
        }
    }

    /// `bind` (the mesh in bind space) skinned by `joints` (one matrix per palette entry), in
    /// f64: the reference the GPU skinning pass is tested against.
    pub fn skin(&self, bind: &Mesh, joints: &[DMat4]) -> Mesh {
        let mut out = bind.clone();
        for v in 0..bind.vertex_count() {
            let mut m = DMat4::ZERO;
            let mut sum = 0.0;
            for k in 0..4 {
                let w = f64::from(self.weights[v][k]);
                if w != 0.0 {
                    m += joints[usize::from(self.joints[v][k])] * w;
                    sum += w;
                }
            }
            // The weights sum to 1 up to f32 rounding; dividing by their sum makes a blend of
            // identical joint matrices that matrix exactly (x / x = 1), so identity joints
            // leave the vertex as it is, bit for bit.
            let m = m.div_scalar(sum);
            if m == DMat4::IDENTITY {
                continue;
            }
            let p = m.transform_point3(bind.positions[v].as_dvec3());
            let lin = DMat3::from_mat4(m);
            let n = (lin.inverse().transpose() * bind.normals[v].as_dvec3()).normalize_or_zero();
            let t4 = bind.tangents[v];
            let t = lin * t4.truncate().as_dvec3();
            let handed = if lin.determinant() < 0.0 { -t4.w } else { t4.w };
            out.positions[v] = p.as_vec3();
            let n = if n == DVec3::ZERO {
                bind.normals[v]
            } else {
                n.as_vec3()
            };
            out.normals[v] = n;
            out.tangents[v] = frames::orthogonal_tangent(n, t.as_vec3()).extend(handed);
        }
        out
    }

    /// The same rig over a mesh whose vertex `i` copies vertex `source[i]` of this one's.
    pub fn remap(&self, source: &[u32]) -> Rig {
        Rig {
            joints: source.iter().map(|&s| self.joints[s as usize]).collect(),
            weights: source.iter().map(|&s| self.weights[s as usize]).collect(),
            ..self.clone()
        }
    }

    /// The mesh at the rest pose (what a static frame draws).
    pub fn rest_mesh(&self, bind: &Mesh) -> Mesh {
        self.skin(bind, &self.joint_matrices(&self.skeleton.rest))
    }
}
