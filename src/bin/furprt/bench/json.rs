//! `furprt bench --json`'s sections, formatted from `furprt::bench`'s measurements.

use furprt::bench;
use furprt::render::Mode;
use furprt::scene::Filter;
use serde_json::{json, Map, Value};

/// The ratio the mesh bench's checks are stated in.
pub(super) fn ratio(a: f64, b: f64) -> f64 {
    a / b
}

/// `render.mesh` of `furprt bench --json`: per band count the frame of each mode, the floor,
/// the rotation pass alone and with the lit atlas, and the ratios of docs/meshes.md.
pub(super) fn mesh_json(m: &bench::MeshBench, mesh: &str) -> serde_json::Value {
    let at = |b: usize| m.frame_ms.iter().find(|(n, _)| *n == b).map(|(_, t)| *t);
    let (own_bands, own) = m.frame_ms[0];
    let per_bands: serde_json::Map<String, serde_json::Value> = m
        .frame_ms
        .iter()
        .map(|(b, [f, t, l])| {
            (
                b.to_string(),
                serde_json::json!({"fragment": f, "texture": t, "floor": l}),
            )
        })
        .collect();
    let eight_over_two = |i: usize| at(8).zip(at(2)).map(|(e, t)| ratio(e[i], t[i]));
    serde_json::json!({
        "mesh": mesh,
        "vertices": m.vertices,
        "triangles": m.triangles,
        "atlas": m.atlas,
        "bands": own_bands,
        "frame_ms": {"fragment": own[0], "texture": own[1], "floor": own[2]},
        "frame_ms_by_bands": per_bands,
        "rotation_ms": m.rotation_ms,
        "rotation_and_atlas_ms": m.rotation_and_atlas_ms,
        "edges": m.edges,
        "fins_frame_ms": {
            "fragment": m.fins_frame_ms[0],
            "texture": m.fins_frame_ms[1],
            "floor": m.fins_frame_ms[2],
        },
        "ratios": {
            "fins_share_of_texture_frame": ratio(m.fins_frame_ms[1] - own[1], m.fins_frame_ms[1]),
            "fins_share_of_fragment_frame": ratio(m.fins_frame_ms[0] - own[0], m.fins_frame_ms[0]),
            "texture_over_floor": ratio(own[1], own[2]),
            "fragment_over_floor": ratio(own[0], own[2]),
            "texture_8_over_2_bands": eight_over_two(1),
            "fragment_8_over_2_bands": eight_over_two(0),
            "rotation_share_of_texture_frame": ratio(m.rotation_ms, own[1]),
            "rotation_share_of_fragment_frame": ratio(m.rotation_ms, own[0]),
        },
    })
}

/// `render.character`: a skinned character's texture-mode frame and its passes, and the
/// skinning pass's share of the frame (docs/characters.md's target: at most 0.05).
pub(super) fn character_json(c: &bench::CharacterBench) -> serde_json::Value {
    serde_json::json!({
        "vertices": c.vertices,
        "joints": c.joints,
        "mode": "texture",
        "skin_ms": c.skin_ms,
        "rotation_ms": c.rotation_ms,
        "rotation_and_atlas_ms": c.rotation_and_atlas_ms,
        "frame_ms": c.frame_ms,
        "unskinned_frame_ms": c.unskinned_frame_ms,
        "ratios": {
            "skin_share_of_texture_frame": ratio(c.skin_ms, c.frame_ms),
            "posed_over_still": ratio(c.frame_ms, c.unskinned_frame_ms),
        },
    })
}

pub(super) fn order_json(o: &bench::OrderBench) -> serde_json::Value {
    let keyed = |v: &[f64; 3]| {
        let mut m = Map::new();
        for (order, x) in furprt::scene::Order::ALL.iter().zip(v) {
            m.insert(order.name().into(), (*x).into());
        }
        Value::Object(m)
    };
    serde_json::json!({
        "mode": "texture",
        "skinned": o.skinned,
        "clusters": o.clusters,
        "slices": o.slices,
        "frame_ms": keyed(&o.frame_ms),
        "prepare_ms": keyed(&o.prepare_ms),
        "ratios": {
            "sorted_over_shell": ratio(o.frame_ms[1], o.frame_ms[0]),
            "exact_over_shell": ratio(o.frame_ms[2], o.frame_ms[0]),
        },
    })
}

pub(super) fn dynamics_json(d: &bench::DynamicsBench) -> serde_json::Value {
    serde_json::json!({
        "mode": "texture",
        "skinned": d.skinned,
        "vertices": d.vertices,
        "pass_ms": d.pass_ms,
        "frame_ms": { "off": d.frame_ms[0], "on": d.frame_ms[1] },
        "ratios": {
            "pass_share_of_texture_frame": ratio(d.pass_ms, d.frame_ms[0]),
            "on_over_off": ratio(d.frame_ms[1], d.frame_ms[0]),
        },
    })
}

/// A lowercase name of an enum value (`Mode`, `Filter`), as the JSON keys are.
fn name(d: &dyn std::fmt::Debug) -> String {
    format!("{d:?}").to_lowercase()
}

/// `row`'s values keyed by mode ([`Mode::ALL`]).
fn per_mode(row: &[f64; 3]) -> Map<String, Value> {
    Mode::ALL
        .iter()
        .zip(row)
        .map(|(m, ms)| (name(m), json!(ms)))
        .collect()
}

/// `v`'s values keyed by filter ([`Filter::ALL`]).
fn per_filter(v: [Value; 3]) -> Map<String, Value> {
    Filter::ALL
        .iter()
        .zip(v)
        .map(|(f, x)| (name(f), x))
        .collect()
}

/// Per filter and mode, frame ms (`frame_ms`), and per mode the prefiltered frame over the
/// unfiltered one.
fn frames_and_over(ms: &[[f64; 3]; 3]) -> (Map<String, Value>, Map<String, Value>) {
    let over = [0, 1, 2].map(|m| ms[2][m] / ms[0][m]);
    (
        per_filter(ms.map(|r| Value::Object(per_mode(&r)))),
        per_mode(&over),
    )
}

/// `render.filter`: per view (`scene`, `far`) `frame_ms` per filter and mode, the prefiltered
/// frame over the unfiltered one per mode, and the lit array's mip rebuild per filter.
pub(super) fn filter_json(views: &[bench::FilterView]) -> Value {
    let mut out = Map::new();
    for v in views {
        let (frame_ms, over) = frames_and_over(&v.ms);
        out.insert(
            v.name.into(),
            json!({
                "frame_ms": frame_ms,
                "prefiltered_over_none": over,
                "lit_mip_ms": per_filter(v.lit_mip_ms.map(|x| json!(x))),
            }),
        );
    }
    Value::Object(out)
}

/// `render.mesh.filter`: per view the frame of each filter and mode, prefiltered over none,
/// the texture-mode frame's pre-rendering work per filter, the lit atlas's levels, and the
/// prefiltered renderer's level-zero bound and choice.
pub(super) fn mesh_filter_json(views: &[bench::MeshFilterView]) -> Value {
    let mut out = Map::new();
    for v in views {
        let (frame_ms, over) = frames_and_over(&v.ms);
        out.insert(
            v.name.into(),
            json!({
                "frame_ms": frame_ms,
                "prefiltered_over_none": over,
                "texture_prepare_ms": per_filter(v.prepare_ms.map(|x| json!(x))),
                "atlas_levels": per_filter(v.atlas_levels.map(|x| json!(x))),
                "texels_per_pixel_bound": v.texels_per_pixel,
                "level_zero": v.level_zero,
            }),
        );
    }
    Value::Object(out)
}
