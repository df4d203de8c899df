//! Node animation as glTF 2.0 stores it: keyframe channels that drive one node's translation,
//! rotation or scale, sampled at any time.
//!
//! # Sampling
//! A channel has key times `t_0 < t_1 < … < t_{n−1}` and a value per key (three per key for
//! `CUBICSPLINE`: in-tangent `a_k`, value `v_k`, out-tangent `b_k`). At time `t` the key
//! interval `t_k ≤ t < t_{k+1}` and `s = (t − t_k)/Δ`, `Δ = t_{k+1} − t_k`, give:
//! - `STEP`: `v_k`;
//! - `LINEAR`: `(1 − s)·v_k + s·v_{k+1}`; rotations by spherical linear interpolation along the
//!   shorter arc (glTF: "slerp");
//! - `CUBICSPLINE`: the cubic Hermite spline
//!   `(2s³ − 3s² + 1)·v_k + Δ(s³ − 2s² + s)·b_k + (−2s³ + 3s²)·v_{k+1} + Δ(s³ − s²)·a_{k+1}`,
//!   rotations normalised afterwards (the glTF specification, Appendix C).
//!
//! Before the first key a channel holds its first value, after the last its last value. An
//! animation's duration is its latest key time; [`Animation::pose`] takes any time and
//! callers loop it (`t mod duration`) if they want a cycle.

use glam::{Mat4, Quat, Vec3, Vec4};

use crate::error::{Error, Result};

/// A node's local transform, `T · R · S` (glTF's order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Trs {
    pub const IDENTITY: Trs = Trs {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// Which of a node's properties a channel drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    Translation,
    Rotation,
    Scale,
}

/// How a channel interpolates between keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    CubicSpline,
}

/// One animated property of one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub node: usize,
    pub property: Property,
    pub interpolation: Interpolation,
    times: Vec<f32>,
    /// xyz (translation, scale; w unused) or xyzw (rotation); three per key for cubic splines.
    values: Vec<Vec4>,
}

impl Channel {
    /// Checks what sampling assumes: at least one key, finite times strictly increasing, one
    /// value per key (three for `CubicSpline`), finite values, and unit-length rotation keys
    /// (to 1e-3; they are normalised). `field` names the channel in the error.
    pub fn new(
        field: &str,
        node: usize,
        property: Property,
        interpolation: Interpolation,
        times: Vec<f32>,
        mut values: Vec<Vec4>,
    ) -> Result<Channel> {
        let bad = |what: &str, value: String, allowed: &str| Error::Argument {
            field: "animation channel",
            value: format!("{field}.{what} = {value}"),
            allowed: allowed.to_string(),
        };
        if times.is_empty() {
            return Err(bad("input", "no keys".into(), "at least one key time"));
        }
        if let Some(i) = times.iter().position(|t| !t.is_finite()) {
            return Err(bad(&format!("input[{i}]"), times[i].to_string(), "finite"));
        }
        if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(bad(
                &format!("input[{}]", i + 1),
                format!("{} after {}", times[i + 1], times[i]),
                "key times strictly increasing",
            ));
        }
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.len() != per_key * times.len() {
            return Err(bad(
                "output",
                format!("{} values for {} keys", values.len(), times.len()),
                &format!("{per_key} per key ({})", per_key * times.len()),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(bad(
                &format!("output[{i}]"),
                format!("{}", values[i]),
                "finite",
            ));
        }
        if property == Property::Rotation {
            for (i, v) in values.iter_mut().enumerate() {
                // Cubic-spline tangents are not unit quaternions; only the key values are.
                let is_value = per_key == 1 || i % 3 == 1;
                if is_value {
                    if (v.length() - 1.0).abs() > 1e-3 {
                        return Err(bad(
                            &format!("output[{i}]"),
                            format!("{v} (length {})", v.length()),
                            "a unit quaternion",
                        ));
                    }
                    *v = v.normalize();
                }
            }
        }
        Ok(Channel {
            node,
            property,
            interpolation,
            times,
            values,
        })
    }

    /// The latest key time.
    pub fn end(&self) -> f32 {
        self.times[self.times.len() - 1]
    }

    /// The channel's value at time `t` (the module note).
    pub fn sample(&self, t: f32) -> Vec4 {
        let n = self.times.len();
        let key = |k: usize| match self.interpolation {
            Interpolation::CubicSpline => self.values[3 * k + 1],
            _ => self.values[k],
        };
        if n == 1 || t.is_nan() || t <= self.times[0] {
            return key(0);
        }
        if t >= self.times[n - 1] {
            return key(n - 1);
        }
        // The last key at or before t: t_k ≤ t < t_{k+1}.
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        let rotation = self.property == Property::Rotation;
        match self.interpolation {
            Interpolation::Step => key(k),
            Interpolation::Linear if rotation => {
                let a = Quat::from_vec4(key(k));
                let b = Quat::from_vec4(key(k + 1));
                Vec4::from(slerp(a, b, s))
            }
            Interpolation::Linear => key(k).lerp(key(k + 1), s),
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let v0 = self.values[3 * k + 1];
                let b0 = self.values[3 * k + 2];
                let a1 = self.values[3 * (k + 1)];
                let v1 = self.values[3 * (k + 1) + 1];
                let v = (2.0 * s3 - 3.0 * s2 + 1.0) * v0
                    + dt * (s3 - 2.0 * s2 + s) * b0
                    + (-2.0 * s3 + 3.0 * s2) * v1
                    + dt * (s3 - s2) * a1;
                if rotation {
                    v.normalize_or(v0)
                } else {
                    v
                }
            }
        }
    }
}

/// Spherical linear interpolation along the shorter arc between unit quaternions.
fn slerp(a: Quat, b: Quat, s: f32) -> Quat {
    // q and −q are the same rotation: take the one on a's side.
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, s).normalize()
}

/// A named set of channels played together.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    pub name: String,
    pub channels: Vec<Channel>,
}

impl Animation {
    /// The latest key time of any channel (0 without channels).
    pub fn duration(&self) -> f32 {
        self.channels.iter().map(Channel::end).fold(0.0, f32::max)
    }

    /// The nodes' local transforms at time `t`: `rest` with every animated property replaced
    /// by its channel's value. A channel whose node is outside `rest` is ignored (the loader
    /// refuses those).
    pub fn pose(&self, rest: &[Trs], t: f32) -> Vec<Trs> {
        let mut pose = rest.to_vec();
        for c in &self.channels {
            let Some(node) = pose.get_mut(c.node) else {
                continue;
            };
            let v = c.sample(t);
            match c.property {
                Property::Translation => node.translation = v.truncate(),
                Property::Rotation => node.rotation = Quat::from_vec4(v),
                Property::Scale => node.scale = v.truncate(),
            }
        }
        pose
    }
}
