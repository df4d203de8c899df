//! The procedural meshes against independent answers: the torus' area against its closed form
//! `4π²Rr`, its normals against its triangles' own normals, its tangents and handedness
//! against finite differences of its positions along u and v, the sign of its Gaussian
//! curvature by angle defect, its seams, and the plane; hostile inputs are refused.

use furprt::mesh::Mesh;
use glam::{DVec3, Vec3};

const TAU: f64 = std::f64::consts::TAU;

#[test]
fn the_torus_area_converges_to_its_closed_form() {
    let (big, small) = (2.0f32, 0.5f32);
    let exact = TAU * TAU * big as f64 * small as f64; // 4π²Rr = (2π)²·R·r
    let mut last = f64::INFINITY;
    for (s, r) in [(16, 8), (64, 32), (256, 128)] {
        let m = Mesh::torus(big, small, s, r).unwrap();
        m.validate("torus").unwrap();
        let err = (m.area() - exact).abs() / exact;
        assert!(err < last, "{s}×{r}: {err} not below {last}");
        last = err;
    }
    assert!(last < 1e-3, "256×128: relative area error {last}");
}

#[test]
fn torus_frames_agree_with_its_geometry() {
    let (s, r) = (48u32, 24u32);
    let m = Mesh::torus(2.0, 0.5, s, r).unwrap();
    let stride = (s + 1) as usize;
    let p = |i: usize, j: usize| m.positions[j * stride + i].as_dvec3();
    // The triangles' own normals (winding order) agree with the vertex normals.
    for t in m.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| m.positions[t[k] as usize].as_dvec3());
        let face = (b - a).cross(c - a).normalize();
        for k in t {
            let n = m.normals[*k as usize].as_dvec3();
            assert!(face.dot(n) > 0.95, "face {face} against vertex normal {n}");
        }
    }
    for j in 1..r as usize {
        for i in 1..s as usize {
            let k = j * stride + i;
            let (n, t4) = (m.normals[k].as_dvec3(), m.tangents[k]);
            let t = t4.truncate().as_dvec3();
            // ∂P/∂u and ∂P/∂v by central differences of the positions.
            let du = (p(i + 1, j) - p(i - 1, j)).normalize();
            let dv = (p(i, j + 1) - p(i, j - 1)).normalize();
            assert!(t.dot(du) > 0.999, "tangent {t} against ∂P/∂u {du}");
            assert!(n.dot(t).abs() < 1e-6);
            let bitangent = t4.w as f64 * n.cross(t);
            assert!(
                bitangent.dot(dv) > 0.999,
                "bitangent {bitangent} against ∂P/∂v {dv}"
            );
        }
    }
}

/// `2π` minus the angles at vertex `k` of its triangles: the discrete Gaussian curvature.
fn angle_defect(m: &Mesh, k: u32) -> f64 {
    let mut sum = 0.0;
    for t in m.indices.chunks_exact(3) {
        if let Some(at) = t.iter().position(|v| *v == k) {
            let p = |q: usize| m.positions[t[q] as usize].as_dvec3();
            let (a, b, c) = (p(at), p((at + 1) % 3), p((at + 2) % 3));
            sum += (b - a).angle_between(c - a);
        }
    }
    TAU - sum
}

#[test]
fn the_torus_is_curved_positively_outside_and_negatively_inside() {
    let (s, r) = (32u32, 16u32);
    let m = Mesh::torus(2.0, 0.5, s, r).unwrap();
    let stride = s + 1;
    // Rows strictly inside the grid (the seams' duplicated vertices have half fans), column 8:
    // v = 1/16 lies near the outer equator, v = ½ on the inner one, v = ¼ on top of the tube,
    // where the curvature changes sign.
    let (row_out, row_top, row_in) = (1, r / 4, r / 2);
    let k_out = angle_defect(&m, stride * row_out + 8);
    let k_top = angle_defect(&m, stride * row_top + 8);
    let k_in = angle_defect(&m, stride * row_in + 8);
    assert!(k_out > 0.0, "outer: {k_out}");
    assert!(k_in < 0.0, "inner: {k_in}");
    assert!(
        k_top.abs() < k_out.abs() / 10.0,
        "top {k_top} against outer {k_out}"
    );
}

#[test]
fn the_seams_close_and_uvs_span_the_unit_square() {
    let (s, r) = (20u32, 10u32);
    let m = Mesh::torus(3.0, 1.0, s, r).unwrap();
    let stride = (s + 1) as usize;
    for j in 0..=r as usize {
        let (a, b) = (j * stride, j * stride + s as usize);
        assert!((m.positions[a] - m.positions[b]).length() < 1e-5);
        assert_eq!((m.uvs[a].x, m.uvs[b].x), (0.0, 1.0));
    }
    for i in 0..=s as usize {
        let (a, b) = (i, r as usize * stride + i);
        assert!((m.positions[a] - m.positions[b]).length() < 1e-5);
        assert_eq!((m.uvs[a].y, m.uvs[b].y), (0.0, 1.0));
    }
}

#[test]
fn the_plane_is_the_patch_square() {
    let m = Mesh::plane(1.5, 4).unwrap();
    m.validate("plane").unwrap();
    assert!((m.area() - 9.0).abs() < 1e-9);
    assert_eq!((m.vertex_count(), m.triangle_count()), (25, 32));
    assert!(m.normals.iter().all(|n| *n == Vec3::Z));
    let corner = m.positions[24].as_dvec3();
    assert_eq!(corner, DVec3::new(1.5, 1.5, 0.0));
}

#[test]
fn the_patch_plane_puts_the_tile_origin_at_world_zero() {
    for repeat in [1.0f32, 2.0, 3.0, 2.5] {
        let m = Mesh::patch_plane(1.5, 6, repeat).unwrap();
        m.validate("plane").unwrap();
        let tile = 3.0 / repeat;
        for (p, uv) in m.positions.iter().zip(&m.uvs) {
            let want = p.truncate() / tile;
            let got = *uv * repeat;
            // The same tile coordinate up to a whole number of tiles.
            let off = got - want;
            assert!(
                (off - off.round()).abs().max_element() < 1e-5,
                "{repeat}: {got} vs {want}"
            );
        }
        if repeat == 2.0 {
            assert_eq!(m, Mesh::plane(1.5, 6).unwrap());
        } else {
            let a = &m.atlas_uvs;
            assert!(a
                .iter()
                .all(|t| t.cmpge(glam::Vec2::ZERO).all() && t.cmple(glam::Vec2::ONE).all()));
            assert_eq!(a, &Mesh::plane(1.5, 6).unwrap().uvs);
        }
    }
    assert!(Mesh::patch_plane(1.5, 6, 0.0)
        .unwrap_err()
        .to_string()
        .contains("repeat"));
}

#[test]
fn hostile_sizes_and_broken_meshes_are_refused_with_their_field() {
    let msg = |e: furprt::Error| e.to_string();
    assert!(msg(Mesh::torus(1.0, 2.0, 8, 8).unwrap_err()).contains("torus radii"));
    assert!(msg(Mesh::torus(f32::NAN, 0.5, 8, 8).unwrap_err()).contains("torus radii"));
    assert!(msg(Mesh::torus(2.0, 0.5, 2, 8).unwrap_err()).contains("torus segments"));
    assert!(msg(Mesh::torus(2.0, 0.5, 8, 100_000).unwrap_err()).contains("torus rings"));
    assert!(msg(Mesh::plane(0.0, 4).unwrap_err()).contains("half_extent"));
    let mut m = Mesh::plane(1.0, 2).unwrap();
    m.indices.push(99);
    let e = msg(m.validate("broken").unwrap_err());
    assert!(e.contains("broken") && e.contains("indices"), "{e}");
    let mut m = Mesh::plane(1.0, 2).unwrap();
    m.indices.extend([0, 1, 99]);
    let e = msg(m.validate("broken").unwrap_err());
    assert!(e.contains("indices[") && e.contains("99"), "{e}");
    let mut m = Mesh::plane(1.0, 2).unwrap();
    m.positions[3].x = f32::NAN;
    assert!(msg(m.validate("nan").unwrap_err()).contains("NaN"));
    let mut m = Mesh::plane(1.0, 2).unwrap();
    m.normals.pop();
    assert!(msg(m.validate("short").unwrap_err()).contains("normals"));
}
