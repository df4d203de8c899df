//! A frame's uniform block (`abi.rs`'s `MeshUniform`, `mesh_io.glsl`'s `MeshFrame`) from its
//! description and what the renderer was built with.

use glam::Mat3;

use super::abi::MeshUniform;
use super::{rgba, MeshFrameDesc, MeshRenderer};
use crate::error::{Error, Result};

impl MeshRenderer {
    /// The uniform block of `frame`; refuses a model matrix that cannot place normals.
    pub(super) fn frame_uniform(&self, frame: &MeshFrameDesc<'_>) -> Result<MeshUniform> {
        let linear = Mat3::from_mat4(frame.model);
        let det = linear.determinant();
        if !(det.is_finite() && det.abs() > 1e-30) {
            return Err(Error::Argument {
                field: "MeshFrameDesc::model",
                value: format!("determinant {det}"),
                allowed: "an invertible, finite transform".into(),
            });
        }
        let normal = linear.inverse().transpose();
        let m = &frame.mesh;
        let l = self.vertex_layout;
        let mut u = MeshUniform {
            model: frame.model.to_cols_array(),
            view_proj: (self.clip * frame.proj * frame.view).to_cols_array(),
            normal_cols: [normal.x_axis, normal.y_axis, normal.z_axis]
                .map(|c| c.extend(0.0).to_array()),
            e: [0.0; 64],
            fur_colour: rgba(frame.fur_colour),
            skin_colour: rgba(frame.skin_colour),
            fur: [
                frame.fur_height,
                self.uv_repeat[0],
                self.uv_repeat[1],
                1.0 / self.shells as f32,
            ],
            frames: [
                (m.normal.offset / 4) as u32,
                l.normal_stride / 4,
                (m.tangent.offset / 4) as u32,
                l.tangent_stride / 4,
            ],
            counts: [
                m.vertex_count,
                self.shells,
                if det < 0.0 { -1i32 as u32 } else { 1 },
                self.bands as u32,
            ],
            eye: frame.view.inverse().w_axis.to_array(),
            streams: [
                (m.position.offset / 4) as u32,
                l.position_stride / 4,
                (m.uv.offset / 4) as u32,
                l.uv_stride / 4,
            ],
            light: [0.0, 0.0, 1.0, 0.0],
            specular: [0.0; 4],
            strand: [0.0; 4],
            atlas_stream: [
                (m.atlas_uv.offset / 4) as u32,
                l.atlas_uv_stride / 4,
                u32::from(self.weld_vertices() > 0),
                0,
            ],
            bend: [0.0; 4],
        };
        if let Some(b) = self.frame_bend(frame) {
            u.bend = [1.0, b.exponent, b.max_bend * frame.fur_height, 0.0];
        }
        for (e, v) in u.e.iter_mut().zip(frame.env) {
            *e = *v as f32;
        }
        if let Some(s) = &frame.specular {
            u.light = crate::render::specular::light_terms(frame.env).1;
            u.specular = [s.colour[0], s.colour[1], s.colour[2], s.exponent];
            u.strand = [s.shift, 0.0, 0.0, 0.0];
        }
        Ok(u)
    }
}
