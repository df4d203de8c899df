//! The built-in creature (`[mesh] kind = "creature"`, `--mesh creature`): a four-legged
//! animal made in code, skinned, with a walk cycle, so a character needs no file and no
//! licence. It is built the way real assets are (docs/characters.md, "The creature"):
//!
//! * **Parts** are closed tubes around straight axes (torso, neck and head, tail, four legs),
//!   each its own primitive with its own UV island starting at the origin, so the islands share
//!   UV space as an artist's often do and the lit atlas is laid out at load
//!   ([`super::chart`]). The UVs are in surface units (u around, v along) scaled so that the
//!   default `uv_repeat` gives square tiles of [`TILE`] units everywhere.
//! * **A skeleton** of 11 nodes: the root (the body), the head, the tail, and an upper and a
//!   lower joint per leg. Every part is skinned to one to three joints with smooth weights at
//!   the neck, the tail's base, the hips and the knees.
//! * **A walk cycle**, `walk` (animation 0), [`WALK_PERIOD`] seconds, a trot in place:
//!   diagonal legs in phase, each hip swinging `±HIP_SWING` about the side axis and each
//!   knee bending on the forward swing; the body bobs twice a cycle, the head nods, the tail
//!   wags. Keys every 1/12 of the cycle, `LINEAR` (slerp), the last equal to the first.
//! * **A fur mask**: the hooves and the nose are bare skin ([`super::Mesh::fur_mask`] 0).
//!
//! +Z is up and the creature faces +X, its left side toward −Y (furprt's axes; it is not
//! turned on load).

use std::f32::consts::{PI, TAU};

use glam::{Quat, Vec2, Vec3, Vec4};

use super::anim::{Animation, Channel, Interpolation, Property, Trs};
use super::skin::{Joint, Rig, Skeleton};
use super::{frames, Character, Mesh};
use crate::error::{Error, Result};

/// World units per fur tile under the default `uv_repeat = [16, 6]`, along u and v alike.
pub const TILE: f32 = 0.12;
/// The walk cycle's length in seconds.
pub const WALK_PERIOD: f32 = 1.0;
/// The hips' swing either way, radians.
pub const HIP_SWING: f32 = 0.42;
/// The knees' largest bend, radians.
pub const KNEE_BEND: f32 = 0.6;
/// The root's height at rest and its bob's amplitude.
pub const BODY_HEIGHT: f32 = 0.95;
const BOB: f32 = 0.025;

/// Node indices.
const ROOT: usize = 0;
const HEAD: usize = 1;
const TAIL: usize = 2;
/// Upper leg joints front-left, front-right, back-left, back-right; each lower joint is 4 on.
const UPPER: [usize; 4] = [3, 4, 5, 6];
const LOWER: [usize; 4] = [7, 8, 9, 10];
/// The legs' hip positions in the root's frame (x forward, y left).
const HIPS: [Vec3; 4] = [
    Vec3::new(0.52, 0.2, -0.13),
    Vec3::new(0.52, -0.2, -0.13),
    Vec3::new(-0.55, 0.2, -0.13),
    Vec3::new(-0.55, -0.2, -0.13),
];
/// The knee below the hip.
const KNEE_DROP: f32 = 0.38;
/// Each leg's phase in the trot: diagonal pairs together.
const PHASE: [f32; 4] = [0.0, PI, PI, 0.0];

fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// One closed tube: `rings` rings around the straight axis `from → to`, `segments` around,
/// closed by a pole at each end.
struct Tube {
    from: Vec3,
    to: Vec3,
    /// The radius at `t ∈ [0, 1]` along the axis.
    radius: fn(f32) -> f32,
    rings: u32,
    segments: u32,
    /// The influences at `t`: up to four (node, weight).
    weights: Box<dyn Fn(f32) -> Vec<(usize, f32)>>,
    /// The fur mask at `t`.
    mask: fn(f32) -> f32,
}

/// The mesh under construction with each vertex's influences (nodes, weights).
#[derive(Default)]
struct Builder {
    mesh: Mesh,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
}

impl Builder {
    fn push(&mut self, p: Vec3, uv: Vec2, influence: &[(usize, f32)], mask: f32) {
        let mut j = [0u16; 4];
        let mut w = [0f32; 4];
        for (k, (node, weight)) in influence.iter().take(4).enumerate() {
            j[k] = *node as u16;
            w[k] = *weight;
        }
        self.mesh.positions.push(p);
        self.mesh.uvs.push(uv);
        self.mesh.fur_mask.push(mask);
        self.joints.push(j);
        self.weights.push(w);
    }

    fn tube(&mut self, t: &Tube) {
        let axis = t.to - t.from;
        let length = axis.length();
        let d = axis / length;
        let e1 = d.any_orthonormal_vector();
        let e2 = d.cross(e1);
        // Surface units to UV: the default repeat's tiles are TILE units square.
        let scale = Vec2::new(1.0 / (16.0 * TILE), 1.0 / (6.0 * TILE));
        let mean_r = (0..=8).map(|k| (t.radius)(k as f32 / 8.0)).sum::<f32>() / 9.0;
        let around = TAU * mean_r;
        let base = self.mesh.positions.len() as u32;
        let stride = t.segments + 1;
        // Rings just inside the ends; the poles close them.
        let eps = 0.5 / t.rings as f32;
        let at = |j: u32| eps + (1.0 - 2.0 * eps) * j as f32 / t.rings as f32;
        for j in 0..=t.rings {
            let s = at(j);
            let r = (t.radius)(s);
            let c = t.from + axis * s;
            let influence = (t.weights)(s);
            for i in 0..=t.segments {
                // The seam's copy is computed from the same angle, so it lies exactly on it.
                let a = TAU * (i % t.segments) as f32 / t.segments as f32;
                let p = c + r * (a.cos() * e1 + a.sin() * e2);
                let u = around * i as f32 / t.segments as f32;
                self.push(p, Vec2::new(u, length * s) * scale, &influence, (t.mask)(s));
            }
        }
        for j in 0..t.rings {
            for i in 0..t.segments {
                let a = base + j * stride + i;
                let (b, c, e) = (a + 1, a + stride, a + stride + 1);
                self.mesh.indices.extend_from_slice(&[a, b, e, a, e, c]);
            }
        }
        for (end, s, ring) in [(t.from, 0.0f32, 0u32), (t.to, 1.0, t.rings)] {
            let pole = self.mesh.positions.len() as u32;
            let uv = Vec2::new(0.5 * around, length * s) * scale;
            self.push(end, uv, &(t.weights)(s), (t.mask)(s));
            for i in 0..t.segments {
                let a = base + ring * stride + i;
                // Outward: (a, pole, a + 1) below the first ring, (a, a + 1, pole) past the last.
                let tri = if ring == 0 {
                    [a, pole, a + 1]
                } else {
                    [a, a + 1, pole]
                };
                self.mesh.indices.extend_from_slice(&tri);
            }
        }
    }
}

/// The nodes' rest transforms.
fn rest() -> Vec<Trs> {
    let at = |t: Vec3| Trs {
        translation: t,
        ..Trs::IDENTITY
    };
    let mut r = vec![
        at(Vec3::new(0.0, 0.0, BODY_HEIGHT)),
        at(Vec3::new(0.72, 0.0, 0.12)),
        at(Vec3::new(-0.72, 0.0, 0.06)),
    ];
    r.extend(HIPS.map(at));
    r.extend([at(Vec3::new(0.0, 0.0, -KNEE_DROP)); 4]);
    r
}

fn skeleton() -> Result<Skeleton> {
    let mut parents = vec![None, Some(ROOT), Some(ROOT)];
    parents.extend([Some(ROOT); 4]);
    parents.extend(UPPER.map(Some));
    Skeleton::new(parents, rest())
}

/// The walk cycle's channels, keyed every twelfth of [`WALK_PERIOD`].
fn walk() -> Result<Animation> {
    const KEYS: usize = 12;
    let times: Vec<f32> = (0..=KEYS)
        .map(|k| WALK_PERIOD * k as f32 / KEYS as f32)
        .collect();
    // The phase at key k (the last key's equals the first's exactly).
    let phase = |k: usize| TAU * (k % KEYS) as f32 / KEYS as f32;
    let rotation = |node: usize, f: &dyn Fn(f32) -> Quat| {
        let values = (0..=KEYS).map(|k| Vec4::from(f(phase(k)))).collect();
        Channel::new(
            "walk",
            node,
            Property::Rotation,
            Interpolation::Linear,
            times.clone(),
            values,
        )
    };
    let mut channels = vec![];
    for leg in 0..4 {
        let p = PHASE[leg];
        channels.push(rotation(UPPER[leg], &|x| {
            Quat::from_rotation_y(HIP_SWING * (x + p).sin())
        })?);
        // The knee bends while the foot swings forward.
        channels.push(rotation(LOWER[leg], &|x| {
            Quat::from_rotation_y(KNEE_BEND * (x + p + 0.5 * PI).sin().max(0.0))
        })?);
    }
    channels.push(rotation(ROOT, &|x| Quat::from_rotation_x(0.03 * x.sin()))?);
    channels.push(rotation(HEAD, &|x| {
        Quat::from_rotation_y(0.07 * (2.0 * x + 1.0).sin())
    })?);
    channels.push(rotation(TAIL, &|x| Quat::from_rotation_z(0.45 * x.sin()))?);
    let bob = (0..=KEYS)
        .map(|k| Vec4::new(0.0, 0.0, BODY_HEIGHT + BOB * (2.0 * phase(k)).cos(), 0.0))
        .collect();
    channels.push(Channel::new(
        "walk",
        ROOT,
        Property::Translation,
        Interpolation::Linear,
        times,
        bob,
    )?);
    Ok(Animation {
        name: "walk".into(),
        channels,
    })
}

impl Character {
    /// The built-in creature of the module note, in bind space (its rest pose), with its rig.
    pub fn creature() -> Result<Character> {
        let skeleton = skeleton()?;
        let world = skeleton.world(&skeleton.rest);
        let at = |node: usize| world[node].transform_point3(glam::DVec3::ZERO).as_vec3();
        let mut b = Builder::default();
        let body = |_: f32| vec![(ROOT, 1.0)];
        let furred = |_: f32| 1.0;
        b.tube(&Tube {
            from: Vec3::new(-0.85, 0.0, BODY_HEIGHT + 0.02),
            to: Vec3::new(0.85, 0.0, BODY_HEIGHT + 0.02),
            radius: |t| 0.3 * (4.0 * t * (1.0 - t)).powf(0.3),
            rings: 20,
            segments: 28,
            weights: Box::new(body),
            mask: furred,
        });
        b.tube(&Tube {
            from: Vec3::new(0.55, 0.0, BODY_HEIGHT + 0.06),
            to: Vec3::new(1.3, 0.0, BODY_HEIGHT + 0.32),
            radius: |t| (0.2 - 0.06 * t) * (4.0 * t * (1.0 - t)).powf(0.35),
            rings: 14,
            segments: 20,
            weights: Box::new(|t| {
                let w = smoothstep(0.15, 0.45, t);
                vec![(ROOT, 1.0 - w), (HEAD, w)]
            }),
            // A bare nose.
            mask: |t| 1.0 - smoothstep(0.88, 0.94, t),
        });
        b.tube(&Tube {
            from: Vec3::new(-0.7, 0.0, BODY_HEIGHT + 0.05),
            to: Vec3::new(-1.45, 0.0, BODY_HEIGHT + 0.4),
            radius: |t| (0.1 - 0.06 * t) * (4.0 * t * (1.0 - t)).powf(0.3).max(0.25),
            rings: 12,
            segments: 12,
            weights: Box::new(|t| {
                let w = smoothstep(0.0, 0.3, t);
                vec![(ROOT, 1.0 - w), (TAIL, w)]
            }),
            mask: furred,
        });
        for leg in 0..4 {
            let hip = at(UPPER[leg]);
            let top = hip + Vec3::new(0.0, 0.0, 0.12);
            let length = top.z;
            // Where the knee lies along the leg, from the top.
            let knee = (top.z - at(LOWER[leg]).z) / length;
            let (upper, lower) = (UPPER[leg], LOWER[leg]);
            b.tube(&Tube {
                from: top,
                to: Vec3::new(top.x, top.y, 0.0),
                radius: |t| {
                    let taper = 0.11 - 0.035 * t;
                    taper * (4.0 * t * (1.0 - t)).powf(0.12).max(0.35)
                },
                rings: 16,
                segments: 12,
                weights: Box::new(move |t| {
                    let wu = smoothstep(0.0, 0.22, t);
                    let wl = smoothstep(knee - 0.08, knee + 0.08, t);
                    vec![(ROOT, 1.0 - wu), (upper, wu * (1.0 - wl)), (lower, wu * wl)]
                }),
                // Bare hooves.
                mask: |t| 1.0 - smoothstep(0.86, 0.9, t),
            });
        }
        let Builder {
            mut mesh,
            mut joints,
            mut weights,
        } = b;
        mesh.normals = frames::area_weighted_normals(&mesh.positions, &mesh.indices)
            .map_err(|v| creature_error(format!("vertex {v} on degenerate triangles only")))?;
        mesh.tangents = vec![Vec4::new(1.0, 0.0, 0.0, 1.0); mesh.positions.len()];
        let given = vec![false; mesh.positions.len()];
        let copies = frames::generate_tangents(&mut mesh, &given).map_err(creature_error)?;
        for v in copies {
            joints.push(joints[v as usize]);
            weights.push(weights[v as usize]);
        }
        mesh.validate("the creature")?;
        let palette = (0..skeleton.len())
            .map(|node| Joint {
                node,
                inverse_bind: world[node].inverse().as_mat4(),
            })
            .collect();
        let n = mesh.vertex_count();
        let rig = Rig::new(
            "the creature",
            skeleton,
            palette,
            joints,
            weights,
            vec![walk()?],
            n,
        )?;
        Ok(Character {
            bind: mesh,
            rig: Some(rig),
        })
    }
}

fn creature_error(message: String) -> Error {
    Error::Argument {
        field: "the creature",
        value: message,
        allowed: "a valid mesh (a bug in furprt)".into(),
    }
}
