//! Meshes the tests build by hand, as real assets come: UV space reused.

use furprt::mesh::Mesh;
use glam::Vec2;

/// The torus with its UVs mirrored about u = ½ (each half maps onto the whole of u, as a
/// symmetric character's halves share one texture), welded within each half: tangents along
/// ∂P/∂u' (flipped on the mirrored half, handedness −1 there).
pub fn mirrored_torus(segments: u32, rings: u32) -> Mesh {
    let t = Mesh::torus(1.0, 0.4, segments, rings).unwrap();
    let (stride, half) = (segments + 1, segments / 2);
    let mut m = Mesh::default();
    for h in 0..2 {
        let base = m.positions.len() as u32;
        let cols = half + 1;
        for j in 0..=rings {
            for i in h * half..=(h + 1) * half {
                let k = (j * stride + i) as usize;
                let u = t.uvs[k].x;
                let (u2, sign) = if h == 0 {
                    (1.0 - 2.0 * u, -1.0)
                } else {
                    (2.0 * u - 1.0, 1.0)
                };
                m.positions.push(t.positions[k]);
                m.normals.push(t.normals[k]);
                m.tangents
                    .push((t.tangents[k].truncate() * sign).extend(sign));
                m.uvs.push(Vec2::new(u2, t.uvs[k].y));
            }
        }
        for j in 0..rings {
            for i in 0..half {
                let a = base + j * cols + i;
                let (b, c, d) = (a + 1, a + cols, a + cols + 1);
                m.indices.extend([a, b, d, a, d, c]);
            }
        }
    }
    m
}

/// A flat-shaded cube of half-size `half` centred at the origin, as a modeller exports it with
/// hard edges: four vertices per face with the face's normal (24 in all), each face's UVs the
/// whole square (shared UV space), tangents along u.
pub fn flat_cube(half: f32) -> Mesh {
    use glam::{Vec3, Vec4};
    let mut m = Mesh::default();
    // Each face: its normal and the axes u and v run along (n = u × v, counter-clockwise).
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (-Vec3::X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (-Vec3::Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (-Vec3::Z, Vec3::Y, Vec3::X),
    ];
    for (n, u, v) in faces {
        let b = m.positions.len() as u32;
        for (a, c) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            let p = half * (n + (2.0 * a - 1.0) * u + (2.0 * c - 1.0) * v);
            m.positions.push(p);
            m.normals.push(n);
            m.tangents.push(Vec4::new(u.x, u.y, u.z, 1.0));
            m.uvs.push(Vec2::new(a, c));
        }
        m.indices.extend([b, b + 1, b + 3, b, b + 3, b + 2]);
    }
    m
}
