//! Skins and animations against closed forms: keyframe sampling (step, linear, cubic Hermite
//! with known tangents, slerp between known quaternions) at keys, between them and out of
//! range; a two-bone cylinder bent by θ, whose vertices land on the analytic arc (and the
//! blended ones on the closed form of linear blend skinning); a skinned, animated glTF written
//! here, read back and posed at t; the rest pose of identity joints equal to the unskinned mesh
//! bit for bit; and hostile skins and animations refused in one line each.

mod common;

use std::f32::consts::{FRAC_PI_2, PI};

use base64::Engine as _;
use furprt::mesh::anim::{Channel, Interpolation, Property};
use furprt::mesh::{Character, Mesh};
use glam::{Quat, Vec2, Vec3, Vec4};
use serde_json::{json, Value};

fn channel(interp: Interpolation, property: Property, times: &[f32], values: &[Vec4]) -> Channel {
    Channel::new("test", 0, property, interp, times.to_vec(), values.to_vec()).unwrap()
}

fn close(a: Vec4, b: Vec4, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn step_and_linear_keys_sample_as_their_closed_forms() {
    let times = [1.0, 2.0, 4.0];
    let values = [
        Vec4::new(0.0, 0.0, 0.0, 0.0),
        Vec4::new(2.0, -4.0, 6.0, 0.0),
        Vec4::new(4.0, 0.0, 0.0, 0.0),
    ];
    let lin = channel(
        Interpolation::Linear,
        Property::Translation,
        &times,
        &values,
    );
    let step = channel(Interpolation::Step, Property::Translation, &times, &values);
    // Between keys: (1 − s) v_k + s v_{k+1}; at 3.0, s = 0.5 of the second interval.
    assert!(close(
        lin.sample(1.25),
        Vec4::new(0.5, -1.0, 1.5, 0.0),
        1e-6
    ));
    assert!(close(lin.sample(3.0), Vec4::new(3.0, -2.0, 3.0, 0.0), 1e-6));
    assert!(close(step.sample(1.25), values[0], 0.0));
    assert!(close(step.sample(3.99), values[1], 0.0));
    // At the keys, and out of range on both sides.
    for (t, v) in [
        (1.0, 0),
        (2.0, 1),
        (4.0, 2),
        (-5.0, 0),
        (0.999, 0),
        (4.001, 2),
        (100.0, 2),
    ] {
        assert_eq!(lin.sample(t), values[v], "linear at {t}");
        assert_eq!(step.sample(t), values[v], "step at {t}");
    }
    assert_eq!(lin.end(), 4.0);
}

#[test]
fn cubic_splines_follow_the_hermite_basis_with_their_tangents() {
    // One interval [0, 2] from 1 to 3 with out-tangent b0 = 5 and in-tangent a1 = −1:
    // p(s) = h00 v0 + Δ h10 b0 + h01 v1 + Δ h11 a1, Δ = 2.
    let k = |a: f32, v: f32, b: f32| [Vec4::splat(a), Vec4::splat(v), Vec4::splat(b)];
    let values: Vec<Vec4> = [k(9.0, 1.0, 5.0), k(-1.0, 3.0, 7.0)].concat();
    let c = channel(
        Interpolation::CubicSpline,
        Property::Scale,
        &[0.0, 2.0],
        &values,
    );
    for s in [0.0f32, 0.1, 0.25, 0.5, 0.9, 1.0] {
        let (s2, s3) = (s * s, s * s * s);
        let want = (2.0 * s3 - 3.0 * s2 + 1.0) * 1.0
            + 2.0 * (s3 - 2.0 * s2 + s) * 5.0
            + (-2.0 * s3 + 3.0 * s2) * 3.0
            - 2.0 * (s3 - s2);
        let got = c.sample(2.0 * s).x;
        assert!((got - want).abs() < 1e-5, "s = {s}: {got} against {want}");
    }
    // The tangent at the start is the out-tangent: dp/dt = b0.
    let h = 1e-3;
    let slope = (c.sample(h).x - c.sample(0.0).x) / h;
    assert!((slope - 5.0).abs() < 0.02, "{slope}");
    assert_eq!(c.sample(-1.0).x, 1.0);
    assert_eq!(c.sample(3.0).x, 3.0);
}

#[test]
fn rotations_slerp_along_the_shorter_arc() {
    let axis = Vec3::new(1.0, 2.0, 2.0) / 3.0;
    let q = |deg: f32| Vec4::from(Quat::from_axis_angle(axis, deg.to_radians()));
    let c = channel(
        Interpolation::Linear,
        Property::Rotation,
        &[0.0, 1.0],
        &[q(10.0), q(130.0)],
    );
    for s in [0.0, 0.3, 0.5, 0.75, 1.0] {
        let want = q(10.0 + 120.0 * s);
        let got = c.sample(s);
        assert!(
            close(got, want, 1e-5) || close(got, -want, 1e-5),
            "s {s}: {got} {want}"
        );
    }
    // −q is q: the path from 10° to −q(60°) is the 50° one, not the long way round.
    let neg = channel(
        Interpolation::Linear,
        Property::Rotation,
        &[0.0, 1.0],
        &[q(10.0), -q(60.0)],
    );
    let got = Quat::from_vec4(neg.sample(0.5));
    let want = Quat::from_vec4(q(35.0));
    assert!(got.angle_between(want) < 1e-4, "{got} {want}");
}

/// A cylinder along +x from 0 to 2 (radius 0.2, 9 rings of 8), two bones: bone 0 at the
/// origin, bone 1 at x = 1; weight on bone 1 ramps from 0 at x = 0.75 to 1 at x = 1.25.
struct Cylinder {
    mesh: Mesh,
    weight1: Vec<f32>,
}

fn cylinder() -> Cylinder {
    let (rings, segs) = (9, 8);
    let mut m = Mesh::default();
    let mut weight1 = vec![];
    for i in 0..rings {
        let x = 2.0 * i as f32 / (rings - 1) as f32;
        for j in 0..segs {
            let a = 2.0 * PI * j as f32 / segs as f32;
            let n = Vec3::new(0.0, a.cos(), a.sin());
            m.positions.push(Vec3::new(x, 0.0, 0.0) + 0.2 * n);
            m.normals.push(n);
            m.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
            m.uvs.push(Vec2::new(x / 2.0, j as f32 / segs as f32));
            weight1.push(ramp(x));
        }
    }
    for i in 0..rings - 1 {
        for j in 0..segs {
            let a = i * segs + j;
            let b = i * segs + (j + 1) % segs;
            let (c, d) = (a + segs, b + segs);
            m.indices.extend_from_slice(&[a, c, d, a, d, b]);
        }
    }
    Cylinder { mesh: m, weight1 }
}

/// The weight on bone 1 at `x`.
fn ramp(x: f32) -> f32 {
    ((x - 0.75) / 0.5).clamp(0.0, 1.0)
}

/// glTF accessors over one buffer.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn add(
        &mut self,
        bytes: &[u8],
        component: u32,
        count: usize,
        ty: &str,
        normalized: bool,
    ) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        let mut a = json!({"bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": ty});
        if normalized {
            a["normalized"] = json!(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], count: usize, ty: &str) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
        self.add(&bytes, 5126, count, ty, false)
    }
}

/// How the written file stores the influences.
#[derive(Clone, Copy)]
enum Store {
    F32U16,
    U8U8,
    U16U16,
}

/// The cylinder as a skinned glTF: nodes 0 (bone 0, root), 1 (bone 1, child, at x = 1) and 2
/// (the mesh, skin 0, with a transform glTF says to ignore), and an animation `bend` turning
/// bone 1 about z from 0 at t = 0 to 90° at t = 2 (LINEAR). `edit` may spoil the document.
fn skinned_file(store: Store, edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let c = cylinder();
    let m = &c.mesh;
    let n = m.vertex_count();
    let mut b = Builder::default();
    let flat3 = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let pos = b.floats(&flat3(&m.positions), n, "VEC3");
    let (lo, hi) = m
        .positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    b.accessors[pos]["min"] = json!(lo.to_array());
    b.accessors[pos]["max"] = json!(hi.to_array());
    let nrm = b.floats(&flat3(&m.normals), n, "VEC3");
    let uv: Vec<f32> = m.uvs.iter().flat_map(|t| t.to_array()).collect();
    let uv = b.floats(&uv, n, "VEC2");
    let idx: Vec<u8> = m.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let idx = b.add(&idx, 5125, m.indices.len(), "SCALAR", false);
    // Joints (0, 1, 0, 0) with weights (1 − w, w, 0, 0).
    let (joints, weights) = match store {
        Store::F32U16 | Store::U16U16 => {
            let j: Vec<u8> = (0..n)
                .flat_map(|_| [0u16, 1, 0, 0])
                .flat_map(|x| x.to_le_bytes())
                .collect();
            (b.add(&j, 5123, n, "VEC4", false), None)
        }
        Store::U8U8 => {
            let j: Vec<u8> = (0..n).flat_map(|_| [0u8, 1, 0, 0]).collect();
            (b.add(&j, 5121, n, "VEC4", false), None::<usize>)
        }
    };
    let weights = weights.unwrap_or_else(|| match store {
        Store::F32U16 => {
            let w: Vec<f32> = c
                .weight1
                .iter()
                .flat_map(|w| [1.0 - w, *w, 0.0, 0.0])
                .collect();
            b.floats(&w, n, "VEC4")
        }
        Store::U8U8 => {
            let w: Vec<u8> = c
                .weight1
                .iter()
                .flat_map(|w| {
                    let q = (w * 255.0).round() as u8;
                    [255 - q, q, 0, 0]
                })
                .collect();
            b.add(&w, 5121, n, "VEC4", true)
        }
        Store::U16U16 => {
            let w: Vec<u8> = c
                .weight1
                .iter()
                .flat_map(|w| {
                    let q = (w * 65535.0).round() as u16;
                    [65535 - q, q, 0, 0]
                })
                .flat_map(|x| x.to_le_bytes())
                .collect();
            b.add(&w, 5123, n, "VEC4", true)
        }
    });
    // Inverse bind matrices (column-major): identity, and translate(−1, 0, 0).
    let mut ibm = glam::Mat4::IDENTITY.to_cols_array().to_vec();
    ibm.extend(glam::Mat4::from_translation(Vec3::new(-1.0, 0.0, 0.0)).to_cols_array());
    let ibm = b.floats(&ibm, 2, "MAT4");
    let times = b.floats(&[0.0, 2.0], 2, "SCALAR");
    let rot: Vec<f32> = [Quat::IDENTITY, Quat::from_rotation_z(FRAC_PI_2)]
        .iter()
        .flat_map(|q| q.to_array())
        .collect();
    let rot = b.floats(&rot, 2, "VEC4");
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "bone0", "children": [1]},
            {"name": "bone1", "translation": [1.0, 0.0, 0.0]},
            {"name": "body", "mesh": 0, "skin": 0, "translation": [50.0, 50.0, 50.0]}
        ],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": ibm}],
        "animations": [{
            "name": "bend",
            "samplers": [{"input": times, "output": rot, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]
        }],
        "meshes": [{"name": "cylinder", "primitives": [{
            "attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv, "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": idx
        }]}],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    let b64 = base64::engine::general_purpose::STANDARD.encode(&b.bin);
    doc["buffers"] = json!([{"byteLength": b.bin.len(), "uri": format!("data:application/octet-stream;base64,{b64}")}]);
    edit(&mut doc);
    serde_json::to_vec(&doc).unwrap()
}

/// Linear blend skinning's closed form for the cylinder with bone 1 turned by θ about z at
/// (1, 0, 0): `(1 − w) p + w (R(θ)(p − j) + j)`.
fn bent(p: Vec3, w: f32, theta: f32) -> Vec3 {
    let j = Vec3::X;
    (1.0 - w) * p + w * (Quat::from_rotation_z(theta) * (p - j) + j)
}

#[test]
fn a_bent_two_bone_cylinder_lies_on_the_analytic_arc() {
    let c = cylinder();
    for store in [Store::F32U16, Store::U8U8, Store::U16U16] {
        let ch = Character::decode_gltf(&skinned_file(store, |_| {}), "cyl.gltf").unwrap();
        // The bind mesh is the file's vertices, untransformed (the skinned node's own
        // transform is ignored).
        // (MikkTSpace split the UV seam's vertices: the copies come after the file's own.)
        assert_eq!(
            ch.bind.positions[..c.mesh.vertex_count()],
            c.mesh.positions[..]
        );
        // Quantised weights (u8) are within 1/510 of the ramp.
        let wtol = match store {
            Store::U8U8 => 0.5 / 255.0,
            _ => 1e-4,
        };
        // The animation turns bone 1 by 90° · t / 2 (slerp about one axis is linear in angle).
        for t in [0.0f32, 0.5, 1.0, 2.0, 3.0] {
            let theta = FRAC_PI_2 * (t / 2.0).min(1.0);
            let posed = ch.posed("bend", t).unwrap();
            for (v, &p) in ch.bind.positions.iter().enumerate() {
                let w = ramp(p.x);
                let want = bent(p, w, theta);
                let err = (posed.positions[v] - want).length();
                // Extent 2.04: 1e-5 of it, plus the quantised weight's reach.
                let tol = 1e-5 * 2.04 + wtol * (p - Vec3::X).length() * 2.0 * (theta / 2.0).sin();
                assert!(
                    err <= tol,
                    "t {t} vertex {v}: {} against {want} ({err})",
                    posed.positions[v]
                );
                if w == 1.0 {
                    // Rigid on bone 1: on the arc about the joint, its distance kept.
                    let r0 = (p - Vec3::X).length();
                    let r1 = (posed.positions[v] - Vec3::X).length();
                    assert!((r0 - r1).abs() < 1e-5, "{r0} {r1}");
                    let n = Quat::from_rotation_z(theta) * ch.bind.normals[v];
                    assert!((posed.normals[v] - n).length() < 1e-5);
                }
            }
        }
        // By index too, and the refusal of a name the file lacks lists what it has.
        assert_eq!(ch.posed("0", 1.0).unwrap(), ch.posed("bend", 1.0).unwrap());
        let e = ch.posed("walk", 1.0).unwrap_err().to_string();
        assert!(e.contains("0 `bend`"), "{e}");
    }
}

#[test]
fn the_static_loader_places_a_skinned_mesh_by_its_joints() {
    let bytes = skinned_file(Store::F32U16, |_| {});
    let rest = Mesh::decode_gltf(&bytes, "cyl.gltf").unwrap();
    // Rest pose: bone 1 unturned, IBMs the inverse of the joints' rest worlds: the bind mesh,
    // not moved by the body node's translation (50, 50, 50).
    let c = cylinder();
    assert!(rest.vertex_count() >= c.mesh.vertex_count());
    for (a, b) in rest.positions.iter().zip(&c.mesh.positions) {
        assert!((*a - *b).length() < 1e-6, "{a} {b}");
    }
}

#[test]
fn identity_joints_give_the_unskinned_mesh_bit_for_bit() {
    // Both inverse bind matrices identity and bone 1 at the origin: every joint matrix is I.
    let bytes = skinned_file(Store::F32U16, |d| {
        d["nodes"][1]["translation"] = json!([0.0, 0.0, 0.0]);
        d["skins"][0]
            .as_object_mut()
            .unwrap()
            .remove("inverseBindMatrices");
    });
    let ch = Character::decode_gltf(&bytes, "cyl.gltf").unwrap();
    let rest = ch.rest();
    assert_eq!(rest.positions, ch.bind.positions);
    assert_eq!(rest.normals, ch.bind.normals);
    assert_eq!(rest.tangents, ch.bind.tangents);
}

/// A hostile case: its name, how it spoils the document, and what the line must name.
type Case = (&'static str, Box<dyn FnOnce(&mut Value)>, &'static str);

#[test]
fn hostile_skins_and_animations_get_one_line_each() {
    let cases: Vec<Case> = vec![
        (
            "joint index out of range",
            Box::new(|d: &mut Value| {
                d["skins"][0]["joints"] = json!([0]);
                d["skins"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("inverseBindMatrices");
            }),
            "JOINTS_0",
        ),
        (
            "NaN weights",
            Box::new(|d: &mut Value| {
                // The weights accessor points at the positions' bytes, then a NaN is written.
                d["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] = json!(99);
            }),
            "WEIGHTS_0",
        ),
        (
            "singular inverse bind matrix",
            Box::new(|d: &mut Value| d["skins"][0]["inverseBindMatrices"] = json!(96)),
            "inverseBindMatrices",
        ),
        (
            "cyclic hierarchy",
            Box::new(|d: &mut Value| {
                d["nodes"][1]["children"] = json!([0]);
                d["scenes"][0]["nodes"] = json!([2]);
            }),
            "cycle",
        ),
        (
            "key times not increasing",
            Box::new(|d: &mut Value| d["animations"][0]["samplers"][0]["input"] = json!(98)),
            "strictly increasing",
        ),
        (
            "output count against input count",
            Box::new(|d: &mut Value| d["animations"][0]["samplers"][0]["output"] = json!(97)),
            "per key",
        ),
        (
            "morph target weights",
            Box::new(|d: &mut Value| {
                d["animations"][0]["channels"][0]["target"]["path"] = json!("weights")
            }),
            "morph targets",
        ),
    ];
    for (what, edit, needle) in cases {
        let bytes = skinned_file(Store::F32U16, |d| {
            append_hostile_accessors(d);
            edit(d)
        });
        let e = match Character::decode_gltf(&bytes, "bad.gltf") {
            Ok(_) => panic!("{what}: loaded"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(needle), "{what}: {e}");
        assert!(!e.contains('\n'), "{what}: one line: {e}");
        assert!(
            Mesh::decode_gltf(&bytes, "bad.gltf").is_err(),
            "{what}: the static loader too"
        );
    }
}

/// Accessors 96–99 for the hostile cases, in a second buffer (a data: URI): 96 two zero
/// (singular) matrices, 97 three rotations (for two keys), 98 key times [0, 0], 99 a NaN
/// weight for every vertex.
fn append_hostile_accessors(d: &mut Value) {
    let mut bytes: Vec<u8> = vec![];
    let mut put = |v: &[f32]| {
        let off = bytes.len();
        bytes.extend(v.iter().flat_map(|f| f.to_le_bytes()));
        off
    };
    let rots = put(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let times = put(&[0.0, 0.0]);
    let n = d["accessors"][0]["count"].as_u64().unwrap() as usize;
    let zeros = put(&[0.0; 32]);
    let nan = put(&[f32::NAN, 0.0, 0.0, 0.0].repeat(n));
    let b64 = base64::engine::general_purpose::STANDARD.encode(&bytes);
    d["buffers"].as_array_mut().unwrap().push(json!({"byteLength": bytes.len(), "uri": format!("data:application/octet-stream;base64,{b64}")}));
    let views = d["bufferViews"].as_array_mut().unwrap();
    let v0 = views.len();
    for (off, len) in [(rots, 48), (times, 8), (zeros, 128), (nan, 16 * n)] {
        views.push(json!({"buffer": 1, "byteOffset": off, "byteLength": len}));
    }
    let acc = d["accessors"].as_array_mut().unwrap();
    while acc.len() < 96 {
        acc.push(
            json!({"bufferView": v0 + 1, "componentType": 5126, "count": 1, "type": "SCALAR"}),
        );
    }
    acc.push(json!({"bufferView": v0 + 2, "componentType": 5126, "count": 2, "type": "MAT4"}));
    acc.push(json!({"bufferView": v0, "componentType": 5126, "count": 3, "type": "VEC4"}));
    acc.push(json!({"bufferView": v0 + 1, "componentType": 5126, "count": 2, "type": "SCALAR"}));
    acc.push(json!({"bufferView": v0 + 3, "componentType": 5126, "count": n, "type": "VEC4"}));
}

/// Thousands of skinned files with corrupted buffer bytes (joints, weights, matrices, key
/// times and values) load and pose, or are refused in one line: never a panic.
#[test]
fn corrupted_skin_and_animation_bytes_never_panic() {
    let text = String::from_utf8(skinned_file(Store::U8U8, |_| {})).unwrap();
    let start = text.find(";base64,").unwrap() + 8;
    let end = start + text[start..].find('"').unwrap();
    let alphabet = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..2000 {
        let mut bytes = text.clone().into_bytes();
        for _ in 0..1 + next() % 8 {
            let at = start + (next() as usize) % (end - start - 4);
            bytes[at] = alphabet[(next() % 64) as usize];
        }
        match Character::decode_gltf(&bytes, "fuzz.gltf") {
            Ok(ch) => {
                loaded += 1;
                let rig = ch.rig.as_ref().unwrap();
                for t in [-1.0, 0.0, 0.7, 2.0, 9.0] {
                    let m = rig.skin(&ch.bind, &rig.joint_matrices(&rig.pose(Some(0), t)));
                    assert_eq!(m.vertex_count(), ch.bind.vertex_count());
                }
            }
            Err(e) => {
                refused += 1;
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
    }
    eprintln!("{loaded} loaded, {refused} refused");
    assert!(
        loaded > 0 && refused > 0,
        "{loaded} loaded, {refused} refused"
    );
}

/// A folder holding the bent cylinder's file `cyl.gltf`.
fn cylinder_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("cyl.gltf"),
        skinned_file(Store::F32U16, |_| {}),
    )
    .unwrap();
    dir
}

/// A small scene (8×8×4 voxels, 2 bands) of `cyl.gltf` read z-up, with `sections` (more TOML
/// tables) and `mesh` lines added to its `[mesh]` table.
fn cylinder_scene(sections: &str, mesh: &str) -> String {
    format!(
        "[volume]\nwidth = 8\nheight = 8\nshells = 4\n[bake]\nbands = 2\ndirections = 32\n\
         [[layers]]\ncount = 40\n{sections}\
         [mesh]\nkind = \"file\"\npath = \"cyl.gltf\"\nup = \"z\"\n{mesh}"
    )
}

/// [`cylinder_dir`] with `cyl.toml`: the cylinder under one camera for every pose (framing
/// would follow each pose's bounds).
fn cylinder_still_camera() -> tempfile::TempDir {
    let dir = cylinder_dir();
    let camera = "[camera]\nposition = [1.0, -4.0, 2.5]\ntarget = [1.0, 0.6, 0.0]\n";
    std::fs::write(
        dir.path().join("cyl.toml"),
        cylinder_scene(camera, "frame_camera = false\n"),
    )
    .unwrap();
    dir
}

/// `furprt ARGS --validate` in `dir` with its own bake cache.
fn furprt_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_furprt"))
        .args(args)
        .arg("--validate")
        .current_dir(dir)
        .env("FURPRT_CACHE", dir.join("cache"))
        .output()
        .unwrap()
}

/// `[mesh] animation` and `time` pose a rigged file in every command's view: each vertex of
/// the view's mesh lies on the closed form of the cylinder bent at that time (the atlas's
/// chart may split and reorder vertices, so each is matched to a bind vertex).
/// `furprt render --animation --time` on the rest scene draws the posed scene's image; a name
/// the file lacks is one line naming what it has.
#[test]
fn a_scene_and_the_render_flags_pose_a_rigged_file() {
    let dir = cylinder_dir();
    let scene = |extra: &str| cylinder_scene("[render]\nwidth = 96\nheight = 72\n", extra);
    std::fs::write(dir.path().join("rest.toml"), scene("")).unwrap();
    std::fs::write(
        dir.path().join("bent.toml"),
        scene("animation = \"bend\"\ntime = 1.0\n"),
    )
    .unwrap();
    let ch = Character::decode_gltf(&skinned_file(Store::F32U16, |_| {}), "cyl.gltf").unwrap();
    let s = furprt::Scene::load(&dir.path().join("bent.toml")).unwrap();
    let v = furprt::render::MeshView::from_scene(&s, Some(dir.path()))
        .unwrap()
        .unwrap();
    let theta = FRAC_PI_2 * 0.5;
    for p in &v.mesh.positions {
        let near = ch
            .bind
            .positions
            .iter()
            .map(|b| (bent(*b, ramp(b.x), theta) - *p).length())
            .fold(f32::MAX, f32::min);
        assert!(near < 1e-5 * 2.04, "{p}: {near} from the closed form");
    }

    let render = |args: &[&str]| {
        let o = furprt_in(dir.path(), &[&["render"], args].concat());
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let image = |p: &str| image::open(dir.path().join(p)).unwrap().to_rgb8();
    for (args, out) in [
        (vec!["bent.toml", "-o", "bent.png"], "bent.png"),
        (
            vec![
                "rest.toml",
                "-o",
                "flags.png",
                "--animation",
                "bend",
                "--time",
                "1",
            ],
            "flags.png",
        ),
        (vec!["rest.toml", "-o", "rest.png"], "rest.png"),
    ] {
        let (ok, err) = render(&args);
        assert!(ok, "{args:?}: {err}");
        assert!(dir.path().join(out).exists());
    }
    assert!(
        image("bent.png") == image("flags.png"),
        "the flags pose differently"
    );
    assert!(
        image("bent.png") != image("rest.png"),
        "the pose changed nothing"
    );
    let (ok, err) = render(&["rest.toml", "-o", "walk.png", "--animation", "walk"]);
    assert!(
        !ok && err.contains("0 `bend`") && err.trim().lines().count() == 1,
        "{err}"
    );
    assert!(
        !dir.path().join("walk.png").exists(),
        "partial output left behind"
    );
}

/// `furprt animate --animation bend --fps 1` poses each frame with the GPU skinning pass: frame
/// k draws what `furprt render --animation bend --time k` draws from the CPU's f64 pose, within
/// the golden tolerance, and the bent frames are not the straight one.
#[test]
fn animate_plays_an_animation_on_the_gpu_as_render_poses_it() {
    use common::golden::{difference, within_tolerance};
    let dir = cylinder_still_camera();
    let run = |args: &[&str]| {
        let o = furprt_in(
            dir.path(),
            &[args, &["--width", "96", "--height", "72"]].concat(),
        );
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(&[
        "animate",
        "cyl.toml",
        "-o",
        "frames",
        "--animation",
        "bend",
        "--frames",
        "3",
        "--fps",
        "1",
    ]);
    let image = |p: &str| image::open(dir.path().join(p)).unwrap().to_rgb8();
    for k in 0..3 {
        let out = format!("t{k}.png");
        run(&[
            "render",
            "cyl.toml",
            "-o",
            &out,
            "--animation",
            "bend",
            "--time",
            &k.to_string(),
        ]);
        let (mean, frac, _) = difference(&image(&format!("frames/frame{k:04}.png")), &image(&out));
        eprintln!("t = {k} s: GPU-skinned frame against the CPU pose: mean {mean}, {frac} over 8");
        assert!(
            within_tolerance(mean, frac),
            "t = {k}: mean {mean}, {frac} over 8"
        );
    }
    let (mean, frac, _) = difference(
        &image("frames/frame0000.png"),
        &image("frames/frame0002.png"),
    );
    assert!(!within_tolerance(mean, frac), "the animation moved nothing");
}

/// `furprt view --animation bend --step 1` plays the animation on the GPU, one second a frame:
/// its third frame is `furprt render --animation bend --time 2` within the golden tolerance;
/// with Space pressed before the third frame it stays at the second's pose (t = 1), which the
/// t = 2 render is not.
#[test]
fn the_viewer_plays_an_animation_and_space_pauses_it() {
    use common::golden::{difference, within_tolerance};
    let dir = cylinder_still_camera();
    let x = common::xvfb::Xvfb::start();
    let run = |args: &[&str], display: Option<&str>| {
        common::furprt_ok(dir.path(), args, display);
    };
    let view = [
        "view",
        "cyl.toml",
        "--animation",
        "bend",
        "--step",
        "1",
        "--frames",
        "3",
    ];
    let mut playing = view.to_vec();
    playing.extend(["--screenshot", "playing.png"]);
    run(&playing, Some(&x.display));
    let mut paused = view.to_vec();
    paused.extend(["--screenshot", "paused.png", "--keys", "2:space"]);
    run(&paused, Some(&x.display));
    for t in ["1", "2"] {
        let out = format!("t{t}.png");
        let args = [
            "render",
            "cyl.toml",
            "-o",
            &out,
            "--animation",
            "bend",
            "--time",
            t,
        ];
        run(&args, None);
    }
    let image = |p: &str| image::open(dir.path().join(p)).unwrap().to_rgb8();
    for (shot, t, same) in [
        ("playing", "2", true),
        ("paused", "1", true),
        ("paused", "2", false),
    ] {
        let (mean, frac, _) =
            difference(&image(&format!("{shot}.png")), &image(&format!("t{t}.png")));
        eprintln!("view {shot} against render --time {t}: mean {mean}, {frac} over 8");
        assert_eq!(
            within_tolerance(mean, frac),
            same,
            "{shot} against t = {t}: mean {mean}, {frac} over 8"
        );
    }
}

/// Fur that moves on a rigged file, skinned on the GPU: `animate --dynamics on
/// --beside-straight` shows on the left exactly the straight fur `--dynamics off` draws, and
/// on the right fur that hangs and swings with the bend, which differs from it.
#[test]
fn animate_beside_straight_shows_the_straight_and_the_moving_fur_of_a_rigged_file() {
    let dir = cylinder_still_camera();
    // Long, soft fur, so that its swing shows at 96 × 72.
    let camera = "[camera]\nposition = [1.0, -4.0, 2.5]\ntarget = [1.0, 0.6, 0.0]\n";
    let soft = format!("{camera}[mesh.dynamics]\nstiffness = 60.0\ndamping = 2.0\n");
    let text = cylinder_scene(&soft, "frame_camera = false\nfur_height = 0.25\n");
    std::fs::write(dir.path().join("soft.toml"), text).unwrap();
    let run = |extra: &[&str], out: &str| {
        let args = [
            &[
                "animate",
                "soft.toml",
                "-o",
                out,
                "--animation",
                "bend",
                "--frames",
                "4",
                "--fps",
                "8",
                "--width",
                "96",
                "--height",
                "72",
            ][..],
            extra,
        ]
        .concat();
        let o = furprt_in(dir.path(), &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["--dynamics", "off"], "off");
    run(&["--dynamics", "on", "--beside-straight"], "both");
    let image = |p: String| image::open(dir.path().join(p)).unwrap().to_rgb8();
    for k in 0..4 {
        let both = image(format!("both/frame{k:04}.png"));
        assert_eq!(both.dimensions(), (192, 72));
        let left = image::imageops::crop_imm(&both, 0, 0, 96, 72).to_image();
        let right = image::imageops::crop_imm(&both, 96, 0, 96, 72).to_image();
        assert!(
            left == image(format!("off/frame{k:04}.png")),
            "frame {k}: the straight half"
        );
        let moved = left
            .pixels()
            .zip(right.pixels())
            .filter(|(a, b)| a != b)
            .count();
        eprintln!("frame {k}: {moved} of {} pixels moved", 96 * 72);
        assert!(moved > 96 * 72 / 100, "frame {k}: {moved}");
    }
    // Without fur that moves there is nothing to put beside it: one line, no output.
    let o = furprt_in(
        dir.path(),
        &["animate", "cyl.toml", "-o", "x.gif", "--beside-straight"],
    );
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--dynamics on"), "{err}");
    assert!(!dir.path().join("x.gif").exists());
}
