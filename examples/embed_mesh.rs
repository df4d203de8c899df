//! The host engine of `examples/embed.rs` drawing fur on a mesh of its own: the host owns the
//! torus's vertex and index buffers (positions, an interleaved normal + tangent stream, UVs,
//! 16-bit indices, each with its own stride), draws its ground plane, and lets furprt record
//! the bake, the light's rotation into every vertex's frame, the lit atlas and the shells into
//! its command buffer and its dynamic rendering (`MeshRenderer`). Between the two frames the
//! host animates the mesh: it rewrites the positions and normals (a ripple along the tube)
//! and turns the model. furprt reads the new vertices in the second frame. The fur moves
//! (`MeshRendererDesc::dynamics`): it hangs under gravity, and the host feeds the ripple's
//! velocities, which it knows, rather than let furprt difference the positions.
//!
//! `cargo run --release --example embed_mesh -- [OUT.png]` writes the second frame (default
//! `embed_mesh.png`) and the first beside it (`OUT-frame0.png`), and exits 0 only if the
//! validation layer reported nothing of warning level or above, furprt left no allocation
//! behind, and the host's allocations were all freed.

#[path = "common/host.rs"]
mod host;

use anyhow::{Context as _, Result};
use ash::vk;
use furprt::bake::gpu::GpuBake;
use furprt::bake::BakeDesc;
use furprt::fur::dynamics::{Spring, Wind};
use furprt::fur::DensityVolume;
use furprt::gpu::barrier::Access;
use furprt::gpu::Deferred;
use furprt::light::Environment;
use furprt::mesh::Mesh;
use furprt::render::mesh::{
    DynamicsFrame, MeshBuffers, MeshChart, MeshDynamicsDesc, MeshFrameDesc, MeshGeometry,
    MeshOrder, MeshRenderer, MeshRendererDesc, SortedDesc, Stream, VertexLayout,
};
use furprt::render::shells::{Mode, FRAMES_IN_FLIGHT};
use furprt::sh::Basis;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use host::{
    destroy_buffer, draw_plane, host_buffer, plane_pipeline, record_frame, Host, HostBuffer, Target,
};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;
/// The normal + tangent stream: `vec3` normal at 0, `vec4` tangent at 12.
const FRAME_STRIDE: u32 = 28;
/// The host's frame time, seconds.
const DT: f32 = 1.0 / 30.0;

fn main() -> Result<()> {
    host::run_example("embed_mesh", "embed_mesh.png", run)
}

/// The host's own copy of a mesh: one buffer per stream, host-visible so it can animate them.
struct HostMesh {
    positions: HostBuffer,
    /// Per vertex the velocity of its last rewrite (mesh space), for furprt's fur dynamics.
    velocities: HostBuffer,
    frames: HostBuffer,
    uvs: HostBuffer,
    indices: HostBuffer,
    vertices: u32,
    index_count: u32,
}

fn bytes_of(floats: impl Iterator<Item = f32>) -> Vec<u8> {
    floats.flat_map(f32::to_le_bytes).collect()
}

fn write(b: &mut HostBuffer, bytes: &[u8]) -> Result<()> {
    let a = b.allocation.as_mut().context("host buffer")?;
    let slice = a.mapped_slice_mut().context("host buffer not mapped")?;
    slice[..bytes.len()].copy_from_slice(bytes);
    Ok(())
}

impl HostMesh {
    fn new(host: &Host, m: &Mesh) -> Result<HostMesh> {
        let buffer = |size: usize, usage, name| {
            host_buffer(
                &host.device,
                &host.allocator,
                size as u64,
                usage,
                MemoryLocation::CpuToGpu,
                name,
            )
        };
        use vk::BufferUsageFlags as U;
        let n = m.vertex_count();
        let mut hm = HostMesh {
            // Read as vertex attributes and by furprt's depth-slab pass (the sorted order).
            positions: buffer(
                n * 12,
                U::VERTEX_BUFFER | U::STORAGE_BUFFER,
                "host positions",
            )?,
            // Read by furprt's dynamics pass (storage).
            velocities: buffer(n * 12, U::STORAGE_BUFFER, "host velocities")?,
            // Read as vertex attributes and by furprt's rotation pass (storage).
            frames: buffer(n * 28, U::VERTEX_BUFFER | U::STORAGE_BUFFER, "host frames")?,
            uvs: buffer(n * 8, U::VERTEX_BUFFER, "host uvs")?,
            indices: buffer(m.indices.len() * 2, U::INDEX_BUFFER, "host indices")?,
            vertices: n as u32,
            index_count: m.indices.len() as u32,
        };
        let idx: Vec<u8> = m
            .indices
            .iter()
            .flat_map(|i| (*i as u16).to_le_bytes())
            .collect();
        write(&mut hm.indices, &idx)?;
        write(
            &mut hm.uvs,
            &bytes_of(m.uvs.iter().flat_map(|t| t.to_array())),
        )?;
        hm.update(m, m)?;
        Ok(hm)
    }

    /// Rewrites positions, frames and velocities (the host's animation from `was` to `m`).
    fn update(&mut self, was: &Mesh, m: &Mesh) -> Result<()> {
        write(
            &mut self.positions,
            &bytes_of(m.positions.iter().flat_map(|p| p.to_array())),
        )?;
        let v = m
            .positions
            .iter()
            .zip(&was.positions)
            .map(|(p, q)| (*p - *q) / DT);
        write(
            &mut self.velocities,
            &bytes_of(v.flat_map(|v| v.to_array())),
        )?;
        let frames = m
            .normals
            .iter()
            .zip(&m.tangents)
            .flat_map(|(n, t)| n.to_array().into_iter().chain(t.to_array()));
        write(&mut self.frames, &bytes_of(frames))
    }

    fn buffers(&self) -> MeshBuffers {
        let s = |b: &HostBuffer, offset| Stream {
            buffer: b.buffer,
            offset,
        };
        MeshBuffers {
            position: s(&self.positions, 0),
            normal: s(&self.frames, 0),
            tangent: s(&self.frames, 12),
            uv: s(&self.uvs, 0),
            // The torus's UV0 is unique: the lit atlas reads the same stream.
            atlas_uv: s(&self.uvs, 0),
            index: s(&self.indices, 0),
            vertex_count: self.vertices,
            index_count: self.index_count,
        }
    }

    fn destroy(self, host: &Host) -> Result<()> {
        for b in [
            self.positions,
            self.velocities,
            self.frames,
            self.uvs,
            self.indices,
        ] {
            destroy_buffer(host, b)?;
        }
        Ok(())
    }
}

/// The torus with a ripple of `amount` along the tube: positions moved along the normal by
/// `amount · sin(8πu)`, normals re-derived by finite differences of the moved surface.
fn rippled(base: &Mesh, amount: f32) -> Mesh {
    let mut m = base.clone();
    let tau = std::f32::consts::TAU;
    for i in 0..m.vertex_count() {
        let u = m.uvs[i].x;
        m.positions[i] += m.normals[i] * amount * (4.0 * tau * u).sin();
    }
    // The ripple tilts the normal along u: dP/du gains N · amount · 4τ cos(4τu).
    for i in 0..m.vertex_count() {
        let u = m.uvs[i].x;
        let t = m.tangents[i].truncate();
        let n = m.normals[i];
        // |∂P/∂u| of the torus is 2π·(distance from the z axis).
        let speed = tau * m.positions[i].truncate().length().max(1e-3);
        let slope = amount * 4.0 * tau * (4.0 * tau * u).cos() / speed;
        m.normals[i] = (n - t * slope).normalize();
        let t2 = (t - m.normals[i] * m.normals[i].dot(t)).normalize();
        m.tangents[i] = t2.extend(m.tangents[i].w);
    }
    m
}

fn run(host: &Host, out: &str, conventions: host::Conventions) -> Result<()> {
    let device = &host.device;
    let target = Target::new(host, WIDTH, HEIGHT, conventions)?;
    let plane = plane_pipeline(device, conventions)?;
    // SAFETY: `ctx` is dropped below, before the host finishes.
    let ctx = unsafe { host.adopt() }?;
    let scene = host::small_fur_scene();
    let vol = DensityVolume::from_scene(&scene);
    let desc = BakeDesc::from_scene(&scene)?;
    let mut bake = GpuBake::new(&ctx, &vol, &desc, scene.bake.storage)?;
    let image = bake.image().context("bake image")?;
    let torus = Mesh::torus(1.0, 0.4, 96, 48)?;
    let mut mesh = HostMesh::new(host, &torus)?;
    let mut renderer = MeshRenderer::new(
        &ctx,
        &MeshRendererDesc {
            volume: &vol,
            transfer_view: image.view,
            transfer_format: image.format,
            bands: desc.bands,
            target: conventions.target(),
            // The host draws the lit atlas only (one fetch per fragment).
            modes: &[Mode::Texture],
            // Every shell in every frame: no levels of detail to build; no fins.
            lod_levels: 0,
            fins: None,
            // The torus has no hard edges: each vertex moves along its own normal.
            smooth_extrusion: None,
            fur_mask: None,
            maps: Default::default(),
            tint: None,
            tangents: None,
            filter: furprt::scene::Filter::None,
            // With mips, `MeshFootprint::new(positions, uvs, indices, repeat, tile)` lets
            // magnified frames draw unfiltered (docs/filtering.md); no mips here.
            footprint: None,
            // Depth slabs each frame from the host's current vertices (docs/meshes.md); the
            // clusters are grown once from the rest mesh's triangles.
            order: MeshOrder::Sorted(SortedDesc {
                geometry: MeshGeometry {
                    positions: &torus.positions,
                    normals: &torus.normals,
                    indices: &torus.indices,
                },
                max_triangles: furprt::mesh::clusters::DEFAULT_MAX_TRIANGLES,
                slices: furprt::render::mesh::DEFAULT_SLICES,
            }),
            layout: VertexLayout {
                position_stride: 12,
                normal_stride: FRAME_STRIDE,
                tangent_stride: FRAME_STRIDE,
                uv_stride: 8,
                atlas_uv_stride: 8,
                index_type: vk::IndexType::UINT16,
            },
            max_vertices: mesh.vertices,
            uv_repeat: [16.0, 6.0],
            chart: Some(MeshChart {
                uvs: &torus.uvs,
                atlas_uvs: &torus.uvs,
                indices: &torus.indices,
            }),
            // Fur that moves: soft enough to hang under gravity (docs/dynamics.md).
            dynamics: Some(MeshDynamicsDesc {
                spring: Spring::new(300.0, 6.0)?,
                exponent: 2.0,
                max_bend: 1.0,
                teleport: 1.0,
            }),
        },
    )?;
    let env = Environment::from_desc(&scene.environment, None)?;
    let e = env.project(&Basis::new(desc.bands), &desc.directions);
    let mut deferred = Deferred::new();
    let camera = furprt::render::camera::Camera {
        position: Vec3::new(0.0, -3.4, 2.6),
        target: Vec3::new(0.0, 0.0, 0.3),
        fov_deg: 45.0,
    };
    let stem = out.strip_suffix(".png").unwrap_or(out);
    for frame_index in 0..2u64 {
        if frame_index == 1 {
            // The fence of frame 0 was waited on: the host may rewrite its vertices.
            mesh.update(&torus, &rippled(&torus, 0.06))?;
        }
        // The host places the torus on its plane and turns it 40° between the frames.
        let model = Mat4::from_translation(Vec3::new(0.0, 0.0, 0.45))
            * Mat4::from_rotation_z(0.7 * frame_index as f32);
        let frame = MeshFrameDesc {
            model,
            view: camera.view(),
            proj: conventions.proj(camera.proj(WIDTH as f32 / HEIGHT as f32)),
            viewport: None,
            mesh: mesh.buffers(),
            fur_height: 0.1,
            env: &e,
            // The host's exposure: furprt writes linear radiance (light / 4π × albedo).
            fur_colour: scene
                .render
                .fur_colour
                .map(|c| (c * scene.render.exposure) as f32),
            skin_colour: scene.render.skin_colour.map(|c| c as f32),
            mode: Mode::Texture,
            lod: 0,
            fins: None,
            specular: None,
            frame_slot: frame_index as usize % FRAMES_IN_FLIGHT,
            dynamics: Some(DynamicsFrame {
                dt: DT,
                dt_prev: DT,
                time: DT * frame_index as f32,
                gravity: Vec3::new(0.0, 0.0, -9.81),
                wind: Wind::CALM,
                velocities: Some((
                    Stream {
                        buffer: mesh.velocities.buffer,
                        offset: 0,
                    },
                    12,
                )),
            }),
        };
        target.submit(host, &mut |cmd| {
            // SAFETY: `cmd` is the host's, recording, on the adopted queue's family; the
            // host's vertex buffers are written before the submission (host-coherent).
            unsafe {
                if frame_index == 0 {
                    bake.record_bake(&ctx, cmd, Access::ShaderSampled)?;
                    renderer.record_upload(&ctx, cmd)?;
                }
                let extent = vk::Extent2D {
                    width: WIDTH,
                    height: HEIGHT,
                };
                renderer.record_prepare(&ctx, cmd, &frame, extent)?;
                record_frame(device, cmd, &target, |cmd| {
                    let view_proj = frame.proj * frame.view;
                    draw_plane(device, cmd, plane, view_proj, [WIDTH, HEIGHT], 4.0);
                    renderer
                        .record_draw(&ctx, cmd, extent, &frame)
                        .map_err(anyhow::Error::from)
                })?;
            }
            Ok(())
        })?;
        deferred.collect(&ctx, frame_index)?;
        if frame_index == 0 {
            bake.release_working(&ctx)?;
            target.save(&format!("{stem}-frame0.png"))?;
        }
    }
    target.save(out)?;
    deferred.retire(1, bake);
    deferred.retire(1, renderer);
    deferred.collect(&ctx, 1)?;
    host::release(ctx)?;
    host::destroy_plane(device, plane)?;
    mesh.destroy(host)?;
    target.destroy(host)
}
