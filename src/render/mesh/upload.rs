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
