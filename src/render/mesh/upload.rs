//! A [`Mesh`] in GPU buffers of furprt's own, for the standalone renderer and tests: one
//! interleaved, host-visible vertex buffer (position, normal, tangent, UV, atlas UV: 56 bytes
//! a vertex; the atlas UV is UV0 again where the mesh has no `atlas_uvs`)
//! and a `u32` index buffer. A host engine passes its own buffers
//! instead ([`super::MeshBuffers`]).

use ash::vk;

use super::{MeshBuffers, Stream, VertexLayout};
use crate::error::Result;
use crate::gpu::memory::Buffer;
use crate::gpu::Context;
use crate::mesh::Mesh;
use glam::{Vec3, Vec4};

/// Floats per interleaved vertex: position 3, normal 3, tangent 4, UV 2, atlas UV 2.
const FLOATS: usize = 14;
const STRIDE: u32 = (FLOATS * 4) as u32;

pub struct MeshUpload {
    vertices: Option<Buffer>,
    indices: Option<Buffer>,
    vertex_count: u32,
    index_count: u32,
}

/// The interleaved bytes of `mesh`'s vertices.
fn interleave(mesh: &Mesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(mesh.vertex_count() * FLOATS * 4);
    for i in 0..mesh.vertex_count() {
        let p = mesh.positions[i].to_array();
        let n = mesh.normals[i].to_array();
        let t = mesh.tangents[i].to_array();
        let uv = mesh.uvs[i].to_array();
        let atlas = mesh.atlas_uvs.get(i).unwrap_or(&mesh.uvs[i]).to_array();
        for f in p.iter().chain(&n).chain(&t).chain(&uv).chain(&atlas) {
            out.extend_from_slice(&f.to_le_bytes());
        }
    }
    out
}

impl MeshUpload {
    /// The layout of these buffers, for [`super::MeshRendererDesc::layout`].
    pub const LAYOUT: VertexLayout = VertexLayout {
        position_stride: STRIDE,
        normal_stride: STRIDE,
        tangent_stride: STRIDE,
        uv_stride: STRIDE,
        atlas_uv_stride: STRIDE,
        index_type: vk::IndexType::UINT32,
    };

    /// Uploads a validated mesh.
    pub fn new(ctx: &Context, mesh: &Mesh) -> Result<MeshUpload> {
        mesh.validate("mesh")?;
        let mut u = MeshUpload {
            vertices: None,
            indices: None,
            vertex_count: mesh.vertex_count() as u32,
            index_count: mesh.indices.len() as u32,
        };
        let usage = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        let made = (|| {
            u.vertices =
                Some(ctx.create_upload("furprt mesh vertices", usage, &interleave(mesh))?);
            let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            u.indices = Some(ctx.create_upload(
                "furprt mesh indices",
                vk::BufferUsageFlags::INDEX_BUFFER,
                &idx,
            )?);
            Ok(())
        })();
        match made {
            Ok(()) => Ok(u),
            Err(e) => {
                let _ = u.destroy(ctx);
                Err(e)
            }
        }
    }

    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    /// The streams of these buffers for a frame.
    pub fn buffers(&self) -> Result<MeshBuffers> {
        let (Some(v), Some(i)) = (&self.vertices, &self.indices) else {
            return Err(super::destroyed());
        };
        let at = |offset| Stream {
            buffer: v.raw,
            offset,
        };
        Ok(MeshBuffers {
            position: at(0),
            normal: at(12),
            tangent: at(24),
            uv: at(40),
            atlas_uv: at(48),
            index: Stream {
                buffer: i.raw,
                offset: 0,
            },
            vertex_count: self.vertex_count,
            index_count: self.index_count,
        })
    }

    /// The position, normal and tangent streams, as a [`super::GpuSkin`] writes them.
    pub fn skin_targets(&self) -> Result<super::SkinTargets> {
        let b = self.buffers()?;
        Ok(super::SkinTargets {
            position: b.position,
            position_stride: STRIDE,
            normal: b.normal,
            normal_stride: STRIDE,
            tangent: b.tangent,
            tangent_stride: STRIDE,
        })
    }

    /// The positions, normals and tangents the buffer holds now (it is host-visible; the
    /// GPU's writes must have been made visible to the host).
    pub fn read_frames(&self) -> Result<(Vec<Vec3>, Vec<Vec3>, Vec<Vec4>)> {
        let v = self.vertices.as_ref().ok_or_else(super::destroyed)?;
        let bytes = v.read()?;
        let floats: Vec<f32> = bytes[..(self.vertex_count as usize * FLOATS * 4).min(bytes.len())]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let mut out = (vec![], vec![], vec![]);
        for f in floats.chunks_exact(FLOATS) {
            out.0.push(Vec3::new(f[0], f[1], f[2]));
            out.1.push(Vec3::new(f[3], f[4], f[5]));
            out.2.push(Vec4::new(f[6], f[7], f[8], f[9]));
        }
        Ok(out)
    }

    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        for b in [self.vertices.take(), self.indices.take()]
            .into_iter()
            .flatten()
        {
            r = r.and(ctx.destroy_buffer(b));
        }
        r
    }
}
