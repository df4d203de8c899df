//! The rig half of the glTF reader: the node hierarchy, skins (joints and inverse bind
//! matrices), each vertex's influences (`JOINTS_0`, `WEIGHTS_0`) and animations, read with the
//! same accessor checks as the geometry ([`super::check_accessor`]); `super::skin` and
//! `super::anim` (the crate's `mesh::skin` and `mesh::anim`) validate and use them.

use glam::{Mat4, Quat, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::util::ReadOutputs;
use gltf::mesh::Semantic;

use super::{check_accessor, read_all, Ctx};
use crate::error::Result;
use crate::mesh::anim::{Animation, Channel, Interpolation, Property, Trs};
use crate::mesh::skin::{Joint, Skeleton, MAX_JOINTS};
use crate::mesh::MAX_VERTICES;

/// Every node's parent and rest transform; a node with two parents or a cycle is refused.
pub(super) fn skeleton(cx: &Ctx<'_>, doc: &gltf::Document) -> Result<Skeleton> {
    let n = doc.nodes().count();
    let mut parents = vec![None; n];
    let mut rest = Vec::with_capacity(n);
    for node in doc.nodes() {
        for child in node.children() {
            if parents[child.index()].is_some() {
                return Err(cx.err(
                    "-",
                    &format!("nodes[{}].children", node.index()),
                    format!("node {} already has a parent", child.index()),
                ));
            }
            parents[child.index()] = Some(node.index());
        }
        let (t, r, s) = node.transform().decomposed();
        let trs = Trs {
            translation: Vec3::from(t),
            rotation: Quat::from_array(r),
            scale: Vec3::from(s),
        };
        if !(trs.translation.is_finite() && trs.rotation.is_finite() && trs.scale.is_finite()) {
            return Err(cx.err(
                "-",
                &format!("nodes[{}] transform", node.index()),
                "NaN or Inf",
            ));
        }
        rest.push(Trs {
            rotation: trs.rotation.normalize(),
            ..trs
        });
    }
    Skeleton::new(parents, rest).map_err(|e| cx.err("-", "nodes", e.to_string()))
}

/// A skin's joints and inverse bind matrices (identity where the file gives none).
pub(super) fn read_skin(
    cx: &Ctx<'_>,
    skin: &gltf::Skin<'_>,
    buffers: &[Vec<u8>],
) -> Result<Vec<Joint>> {
    let field = format!("skins[{}]", skin.index());
    let nodes: Vec<usize> = skin.joints().map(|j| j.index()).collect();
    if nodes.is_empty() || nodes.len() > MAX_JOINTS {
        return Err(cx.err(
            "-",
            &format!("{field}.joints"),
            format!("{} joints; allowed 1 ..= {MAX_JOINTS}", nodes.len()),
        ));
    }
    let matrices = match skin.inverse_bind_matrices() {
        Some(a) => {
            let f = format!("{field}.inverseBindMatrices");
            let n = check_accessor(
                cx,
                "-",
                &f,
                &a,
                Dimensions::Mat4,
                &[DataType::F32],
                MAX_JOINTS as u64,
            )?;
            if n != nodes.len() {
                return Err(cx.err("-", &f, format!("{n} matrices for {} joints", nodes.len())));
            }
            let reader = skin.reader(|b| buffers.get(b.index()).map(|v| &v[..]));
            read_all(cx, "-", &f, n, reader.read_inverse_bind_matrices())?
                .iter()
                .map(Mat4::from_cols_array_2d)
                .collect()
        }
        None => vec![Mat4::IDENTITY; nodes.len()],
    };
    Ok(nodes
        .into_iter()
        .zip(matrices)
        .map(|(node, inverse_bind)| Joint { node, inverse_bind })
        .collect())
}

/// Per vertex: four palette indices and their weights.
pub(super) type Influences = (Vec<[u16; 4]>, Vec<[f32; 4]>);

/// A skinned primitive's `JOINTS_0` (u8 or u16, offset to the palette) and `WEIGHTS_0` (f32 or
/// normalised u8/u16), `n` of each.
#[allow(clippy::too_many_arguments)]
pub(super) fn read_influences(
    cx: &Ctx<'_>,
    mesh: &str,
    prim: &gltf::Primitive<'_>,
    buffers: &[Vec<u8>],
    n: usize,
    first: usize,
    palette: usize,
) -> Result<Influences> {
    let at = |f: &str| format!("primitives[{}].{f}", prim.index());
    let reader = prim.reader(|b| buffers.get(b.index()).map(|v| &v[..]));
    let ja = prim
        .get(&Semantic::Joints(0))
        .ok_or_else(|| cx.err(mesh, &at("JOINTS_0"), "missing on a skinned mesh"))?;
    check_accessor(
        cx,
        mesh,
        &at("JOINTS_0"),
        &ja,
        Dimensions::Vec4,
        &[DataType::U8, DataType::U16],
        n as u64,
    )?;
    let js = read_all(
        cx,
        mesh,
        &at("JOINTS_0"),
        n,
        reader.read_joints(0).map(|j| j.into_u16()),
    )?;
    let wa = prim
        .get(&Semantic::Weights(0))
        .ok_or_else(|| cx.err(mesh, &at("WEIGHTS_0"), "missing on a skinned mesh"))?;
    check_accessor(
        cx,
        mesh,
        &at("WEIGHTS_0"),
        &wa,
        Dimensions::Vec4,
        &[DataType::F32, DataType::U8, DataType::U16],
        n as u64,
    )?;
    let ws = read_all(
        cx,
        mesh,
        &at("WEIGHTS_0"),
        n,
        reader.read_weights(0).map(|w| w.into_f32()),
    )?;
    let skin_joints = palette - first;
    let mut joints = Vec::with_capacity(n);
    for (v, j) in js.iter().enumerate() {
        // A joint with weight 0 may carry any index; it is pointed at the skin's first joint.
        let mut out = [first as u16; 4];
        for k in 0..4 {
            if usize::from(j[k]) >= skin_joints {
                if ws[v][k] == 0.0 {
                    continue;
                }
                return Err(cx.err(
                    mesh,
                    &at(&format!("JOINTS_0[{v}]")),
                    format!("joint {} of a skin with {skin_joints} joints", j[k]),
                ));
            }
            out[k] = (first + usize::from(j[k])) as u16;
        }
        joints.push(out);
    }
    Ok((joints, ws))
}

/// Every animation's translation, rotation and scale channels; morph-target weights are
/// refused.
pub(super) fn read_animations(
    cx: &Ctx<'_>,
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
) -> Result<Vec<Animation>> {
    let mut out = vec![];
    for anim in doc.animations() {
        let mut channels = vec![];
        for ch in anim.channels() {
            let field = format!("animations[{}].channels[{}]", anim.index(), ch.index());
            let sampler = ch.sampler();
            let reader = ch.reader(|b| buffers.get(b.index()).map(|v| &v[..]));
            let input = sampler.input();
            let f = format!("{field}.sampler.input");
            let n = check_accessor(
                cx,
                "-",
                &f,
                &input,
                Dimensions::Scalar,
                &[DataType::F32],
                MAX_VERTICES,
            )?;
            let times = read_all(cx, "-", &f, n, reader.read_inputs())?;
            let output = sampler.output();
            let f = format!("{field}.sampler.output");
            let m = output.count();
            let (property, values): (Property, Vec<Vec4>) = match ch.target().property() {
                gltf::animation::Property::Translation | gltf::animation::Property::Scale => {
                    check_accessor(
                        cx,
                        "-",
                        &f,
                        &output,
                        Dimensions::Vec3,
                        &[DataType::F32],
                        3 * MAX_VERTICES,
                    )?;
                    let property = if ch.target().property() == gltf::animation::Property::Scale {
                        Property::Scale
                    } else {
                        Property::Translation
                    };
                    let v = match reader.read_outputs() {
                        Some(ReadOutputs::Translations(it)) | Some(ReadOutputs::Scales(it)) => {
                            Some(it.map(|v| Vec3::from(v).extend(0.0)))
                        }
                        _ => None,
                    };
                    (property, read_all(cx, "-", &f, m, v)?)
                }
                gltf::animation::Property::Rotation => {
                    let types = [
                        DataType::F32,
                        DataType::I8,
                        DataType::U8,
                        DataType::I16,
                        DataType::U16,
                    ];
                    check_accessor(
                        cx,
                        "-",
                        &f,
                        &output,
                        Dimensions::Vec4,
                        &types,
                        3 * MAX_VERTICES,
                    )?;
                    let v = match reader.read_outputs() {
                        Some(ReadOutputs::Rotations(r)) => Some(r.into_f32().map(Vec4::from)),
                        _ => None,
                    };
                    (Property::Rotation, read_all(cx, "-", &f, m, v)?)
                }
                gltf::animation::Property::MorphTargetWeights => {
                    return Err(cx.err(
                        "-",
                        &format!("{field}.target.path"),
                        "weights: morph targets are not supported",
                    ));
                }
            };
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let node = ch.target().node().index();
            channels.push(
                Channel::new(&field, node, property, interpolation, times, values)
                    .map_err(|e| cx.err("-", &field, e.to_string()))?,
            );
        }
        out.push(Animation {
            name: anim
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("#{}", anim.index())),
            channels,
        });
    }
    Ok(out)
}
