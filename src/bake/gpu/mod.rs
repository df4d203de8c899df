//! The PRT bake as compute shaders, into one 2D-array image.
//!
//! # Output layout
//! One `width × height` 2D-array image, RGBA16F or RGBA32F (`bake.storage`), with
//! `L = ceil(K/4)` layers per shell (`K = bands²`): coefficient `i` of shell `s` is in
//! **layer `s·L + i/4`, channel `i mod 4`**. Unused channels of the last layer are 0. The
//! default scene gives 32 × 7 = 224 layers of 64×64. This image is what the renderer samples.
//!
//! # Passes
//! 1. Upload: the directions (xyz + weight) and the density volume are copied from one staging
//!    buffer to device-local buffers.
//! 2. `sh_table.comp`: `ytab[d·K + i] = w_d·Y_i(d)`, the GLSL SH basis evaluated once per
//!    direction.
//! 3. `bake.comp`, one invocation per voxel: march toward every direction (eq. 4), accumulate
//!    `Σ_d T·ytab[d]` in registers, store `L` texels. It reads the density and the table
//!    through `r32f` texel views. Nothing reads and rewrites an
//!    accumulator per direction. The coefficient count K is a specialization constant, so the
//!    register accumulator holds exactly the scene's K values and its loops have constant trip
//!    counts (one pipeline per K, compiled only for the K a scene uses).
//!
//! The sweep (`bake.method = "sweep"`) replaces pass 3 by `bake_sweep.comp`, one dispatch per
//! shell and direction batch, each invocation a quad of 4 texels adjacent in x. Its direction
//! headers, pattern pieces and SH rows are read alike by every invocation, so they sit in
//! uniform buffers: one window per batch (at most 64 KiB, `maxUniformBufferRange`; each batch
//! has its own descriptor set binding its windows), and the batches split where a window is
//! full. The tiled density (`rgba32f`: a piece's 4 values in one or two fetches) and the rings
//! of finished shells (`rgba32f` a quad at a time where W is a multiple of 4, else `r32f`) are
//! read through uniform texel buffers; the rings are written as a storage buffer. On llvmpipe
//! this is about 2.5× faster than reading everything as storage buffers (see the shader's note).
//! Directions whose rays the march cuts short inside the volume (`sweep::Window`) keep optical
//! depths in rings of `J·m + 1` shells and run in batches of their own on a second
//! specialization (`WINDOWS`), built only when such a direction exists.
//!
//! # Splitting long bakes
//! Pass 3 is recorded in chunks: for the march, whole voxels, each at most
//! [`MARCHES_PER_SUBMIT`] ray marches (voxels × directions); for the sweep, one shell of one
//! direction batch. The standalone wrapper submits consecutive chunks together up to
//! [`MARCHES_PER_SUBMIT`] marches ([`GpuBake::chunk_marches`]; a march chunk goes alone) and
//! waits after each submission, so none runs long enough to trip a GPU watchdog (Windows' TDR
//! fires at 2 s): 2²³ marches of a few dozen voxel steps each take milliseconds on a discrete
//! GPU. Progress is reported per submission.
//!
//! # Recording contract (for embedding)
//! [`GpuBake`] records into command buffers it is given and submits nothing:
//! * [`GpuBake::record_upload`] expects nothing of the image (its contents are discarded) and
//!   leaves it in `GENERAL`, last written by nothing, ready for compute writes.
//! * [`GpuBake::record_chunk`] expects the image in `GENERAL` (after `record_upload` or an
//!   earlier chunk, in this or an earlier submission on the same queue) and leaves it in
//!   `GENERAL` with compute-shader writes outstanding.
//! * [`GpuBake::record_finish`] makes those writes visible to `next` (sampling in a fragment
//!   shader, or a copy) and moves the image to that access's layout.
//! * [`GpuBake::release_working`] (optional, once the chunks have finished on the GPU) frees
//!   every buffer and keeps only the image, so an embedder holds no working memory while the
//!   transfer is in use.
//!
//! [`bake_gpu`] is the thin standalone wrapper around these.
//!
//! # Memory
//! The standalone bake keeps its peak near its own data (density, transfer image and the f64
//! [`Transfer`] it returns): the staging copy goes after the upload, the working buffers
//! before the read-back, which copies a few shells at a time ([`READBACK_BYTES`]); the large
//! buffers have memory of their own, so freeing them returns it (`gpu::memory`); and the
//! sweep's direction batches keep their rings under `RING_TARGET_BYTES` (8 MiB) or half the
//! accumulator, whichever is larger (figures: docs/performance.md, "Memory"). That assumes
//! freed memory goes back to the system: after a first bake's large frees glibc raises its
//! mmap threshold and keeps later frees in its heap, so a second bake in one process peaks
//! higher unless the host calls `malloc_trim(0)` after [`GpuBake::release_working`]. The
//! host's allocator policy is the embedder's; furprt does not call `malloc_trim`.

mod abi;
mod limits;
mod march;
mod ownership;
mod plan;
mod readback;
mod sh_table;
mod sweep;

use ash::vk;
use gpu_allocator::MemoryLocation;

use self::abi::{pack_directions, BakePush, ShPush, WORKGROUP};
use self::limits::{check_limits, check_memory, chunk_voxels, direction_batch};
use self::march::MarchPass;
use self::plan::{plan_sweep, tiled_row, SweepPlan};
use self::sweep::SweepPass;
use super::desc::BakeDesc;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::{Buffer, BufferDesc, Image, ImageDesc};
use crate::gpu::pipeline::ComputePipeline;
use crate::gpu::{Context, Destroy};
use crate::scene::{BakeMethod, Skin, Storage};
use crate::sh;
use crate::transfer::{Transfer, TransferLayout};

pub use self::limits::BakeSizes;
pub use self::readback::READBACK_BYTES;
pub use self::sh_table::eval_sh_table;

/// Ray marches (voxels × directions) in one submission of the standalone bake.
pub const MARCHES_PER_SUBMIT: u64 = 1 << 23;

/// The error for a bake used after [`GpuBake::destroy`] (or its staging after release).
fn destroyed() -> Error {
    Error::Argument {
        field: "GpuBake",
        value: "destroyed".into(),
        allowed: "a bake whose resources are alive".into(),
    }
}

/// GPU resources of one bake. Create with [`GpuBake::new`], record, then
/// [`GpuBake::destroy`] once the GPU is done with it.
pub struct GpuBake {
    sh_pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sh_set: vk::DescriptorSet,
    /// The upload (freed by [`GpuBake::release_staging`]).
    staging: Option<Buffer>,
    /// What both methods read and write while baking (freed by
    /// [`GpuBake::release_working`]): the directions, the density (the march's plain copy or
    /// the sweep's tiled one) with its texel view, the SH table, and the partial sums between
    /// direction batches.
    dirs: Option<Buffer>,
    density: Option<Buffer>,
    density_view: vk::BufferView,
    ytab: Option<Buffer>,
    accumulator: Option<Buffer>,
    /// The transfer texture array (the bake→render contract, `crate::transfer`).
    image: Option<Image>,
    /// What only the method in use creates.
    pass: Pass,
    push: BakePush,
    bands: usize,
    voxels: u64,
    /// What every buffer and the image take (checked against the heap before allocation).
    sizes: BakeSizes,
    /// The transfer image's layout (its size, K and precision).
    layout: TransferLayout,
}

/// The method's own pass.
enum Pass {
    March(MarchPass),
    Sweep(Box<SweepPass>),
}

/// What a pass's chunks write: the accumulator between direction batches, and the image.
#[derive(Clone, Copy)]
struct Targets<'a> {
    accumulator: &'a Buffer,
    image: &'a Image,
}

/// What a pass's descriptor sets bind besides its own resources.
struct Inputs<'a> {
    dirs: &'a Buffer,
    ytab: &'a Buffer,
    density_view: vk::BufferView,
    accumulator: &'a Buffer,
    image: &'a Image,
}

impl Inputs<'_> {
    /// The transfer image as a storage image in `GENERAL`.
    fn image_info(&self) -> [vk::DescriptorImageInfo; 1] {
        [vk::DescriptorImageInfo::default()
            .image_view(self.image.view)
            .image_layout(vk::ImageLayout::GENERAL)]
    }
}

impl GpuBake {
    /// Checks the device limits, creates every resource and fills the staging buffer.
    /// Nothing is recorded or submitted.
    pub fn new(
        ctx: &Context,
        vol: &DensityVolume,
        desc: &BakeDesc,
        storage: Storage,
    ) -> Result<GpuBake> {
        let layout = TransferLayout::new([vol.width, vol.height, vol.shells], desc.bands, storage);
        check_limits(ctx, vol, desc, &layout)?;
        let plan = match desc.method {
            BakeMethod::Sweep => Some(plan_sweep(ctx, vol, desc)?),
            BakeMethod::March => None,
        };
        let dir_batch = direction_batch(ctx, vol, desc).unwrap_or(1);
        let sizes = BakeSizes::new(vol, desc, &layout, plan.as_ref(), dir_batch);
        check_memory(ctx, &sizes)?;
        let k = sh::num_coeffs(desc.bands);
        let lps = layout.layers_per_shell();
        let voxels = vol.voxels() as u64;
        let n = desc.directions.len();
        let pass = match &plan {
            Some(plan) => Pass::Sweep(Box::new(SweepPass::of(plan))),
            None => Pass::March(MarchPass {
                pipeline: None,
                set: vk::DescriptorSet::null(),
                ytab_view: vk::BufferView::null(),
                dir_batch,
                chunk_voxels: chunk_voxels(voxels, n as u64),
            }),
        };
        let mut g = GpuBake {
            sh_pipeline: None,
            pool: vk::DescriptorPool::null(),
            sh_set: vk::DescriptorSet::null(),
            staging: None,
            dirs: None,
            density: None,
            density_view: vk::BufferView::null(),
            ytab: None,
            accumulator: None,
            image: None,
            pass,
            sizes,
            layout,
            push: BakePush {
                dims: [vol.width as u32, vol.height as u32, vol.shells as u32],
                num_dirs: n as u32,
                size: [
                    vol.texel_size as f32,
                    vol.texel_size as f32,
                    vol.shell_spacing as f32,
                ],
                absorption: desc.march.absorption as f32,
                max_len: desc.march.max_ray_length as f32,
                skin: match desc.march.skin {
                    Skin::Opaque => 0,
                    Skin::Transparent => 1,
                },
                first_voxel: 0,
                voxel_count: 0,
                num_coeffs: k as i32,
                layers_per_shell: lps as u32,
                first_dir: 0,
                dir_count: 0,
                flags: 0,
            },
            bands: desc.bands,
            voxels,
        };
        match g.create(ctx, vol, desc, storage, plan) {
            Ok(()) => Ok(g),
            Err(e) => {
                let _ = g.destroy(ctx);
                Err(e)
            }
        }
    }

    /// The method this bake runs.
    pub fn method(&self) -> BakeMethod {
        match self.pass {
            Pass::March(_) => BakeMethod::March,
            Pass::Sweep(_) => BakeMethod::Sweep,
        }
    }

    /// The staging bytes: the directions and weights (in the sweep's header order), the
    /// density (plain, or the sweep's tiled copy with its zero shells), then the sweep's
    /// headers and pieces.
    fn staging_bytes(
        &self,
        vol: &DensityVolume,
        desc: &BakeDesc,
        plan: Option<&SweepPlan>,
    ) -> Vec<u8> {
        let w = sh::directions::weight(desc.directions.len());
        // The sweep's headers name no direction: its SH-table rows follow the header order.
        let mut bytes = match plan {
            Some(plan) => pack_directions(plan.order.iter().map(|i| (desc.directions[*i], w))),
            None => pack_directions(desc.directions.iter().map(|d| (*d, w))),
        };
        bytes.reserve(self.sizes.staging as usize);
        match plan {
            None => {
                for v in &vol.data {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
            Some(plan) => {
                let w = vol.width;
                let row_pad = tiled_row(w) - 2 * w;
                let pad = vec![0u8; plan.pad_shells as usize * 8 * tiled_row(w) * vol.height];
                bytes.extend_from_slice(&pad);
                for shell in vol.data.chunks_exact(w * vol.height) {
                    for _ in 0..2 {
                        for row in shell.chunks_exact(w) {
                            for v in row.iter().chain(row) {
                                bytes.extend_from_slice(&v.to_le_bytes());
                            }
                            bytes.extend(std::iter::repeat_n(0u8, 4 * row_pad));
                        }
                    }
                }
                bytes.extend_from_slice(&pad);
                bytes.extend_from_slice(&plan.meta);
                bytes.extend_from_slice(&plan.pieces);
            }
        }
        bytes
    }

    fn create(
        &mut self,
        ctx: &Context,
        vol: &DensityVolume,
        desc: &BakeDesc,
        storage: Storage,
        plan: Option<SweepPlan>,
    ) -> Result<()> {
        let k = sh::num_coeffs(desc.bands);
        let sz = self.sizes;
        let sweep = matches!(self.pass, Pass::Sweep(_));
        // The plan and the staging bytes live until the end, as every allocation below is made
        // beside them (the order and lifetimes shape glibc's heap and so the peak resident
        // memory; docs/performance.md, "Memory").
        let bytes = self.staging_bytes(vol, desc, plan.as_ref());
        // Created in this order: the sweep's buffers, the upload, the shared buffers and their
        // views, the accumulator, the image, then the pipelines.
        if let Pass::Sweep(s) = &mut self.pass {
            s.create_buffers(ctx, &sz)?;
        }
        self.staging = Some(ctx.create_upload(
            "furprt bake staging",
            vk::BufferUsageFlags::TRANSFER_SRC,
            &bytes,
        )?);
        let storage_dst = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        self.dirs = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake directions",
            size: sz.directions,
            usage: storage_dst,
            location: MemoryLocation::GpuOnly,
        })?);
        let density = ctx.create_buffer(&BufferDesc {
            name: "furprt bake density",
            size: sz.density,
            usage: vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuOnly,
        })?;
        let density = self.density.insert(density);
        let ytab = ctx.create_buffer(&BufferDesc {
            name: "furprt bake SH table",
            size: sz.sh_table,
            usage: if sweep {
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_BUFFER
            } else {
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
            },
            location: MemoryLocation::GpuOnly,
        })?;
        let ytab = self.ytab.insert(ytab);
        // The sweep reads a quad's density values as one rgba32f texel, the march one float.
        self.density_view = if sweep {
            ctx.create_texel_view(
                density,
                vk::Format::R32G32B32A32_SFLOAT,
                "furprt sweep density view",
            )?
        } else {
            ctx.create_texel_view(density, vk::Format::R32_SFLOAT, "furprt march density view")?
        };
        match &mut self.pass {
            Pass::March(m) => m.create_view(ctx, ytab)?,
            Pass::Sweep(s) => s.create_view(ctx)?,
        }
        // Only a batched bake keeps partial sums between dispatches; otherwise a stub keeps the
        // descriptor valid.
        self.accumulator = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake accumulator",
            size: sz.accumulator,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuOnly,
        })?);
        let layout = self.layout;
        self.image = Some(ctx.create_image(&ImageDesc {
            name: "furprt transfer array",
            width: vol.width as u32,
            height: vol.height as u32,
            layers: layout.layers() as u32,
            levels: 1,
            format: layout.format(),
            usage: vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
            samples: vk::SampleCountFlags::TYPE_1,
        })?);

        use vk::DescriptorType as T;
        let shp = sh_table::pipeline(ctx, "furprt sh_table")?;
        let shp = self.sh_pipeline.insert(shp);
        match &mut self.pass {
            Pass::March(m) => m.create_pipeline(ctx, k, storage)?,
            Pass::Sweep(s) => s.create_pipelines(ctx, k, storage)?,
        }

        // The march's one set, or one per sweep batch; each set of either binds at most four
        // storage buffers, one storage image, three uniform buffers and two texel buffers.
        let (n_sets, pass_layout) = match &self.pass {
            Pass::March(m) => (m.set_count(), m.pipeline.as_ref().map(|p| p.set_layout)),
            Pass::Sweep(s) => (s.set_count(), s.pipeline.as_ref().map(|p| p.set_layout)),
        };
        let pass_layout = pass_layout.ok_or_else(destroyed)?;
        self.pool = ctx.create_descriptor_pool(
            "furprt bake descriptors",
            1 + n_sets,
            &[
                (T::STORAGE_BUFFER, 2 + 4 * n_sets),
                (T::STORAGE_IMAGE, n_sets),
                (T::UNIFORM_BUFFER, 3 * n_sets),
                (T::UNIFORM_TEXEL_BUFFER, 2 * n_sets),
            ],
        )?;
        let mut set_layouts = vec![shp.set_layout];
        set_layouts.extend((0..n_sets).map(|_| pass_layout));
        let sets = ctx.allocate_descriptor_sets(self.pool, &set_layouts)?;
        self.sh_set = sets[0];
        ctx.name(self.sh_set, "furprt sh_table set");

        let (Some(dirs), Some(ytab), Some(image), Some(acc)) =
            (&self.dirs, &self.ytab, &self.image, &self.accumulator)
        else {
            return Err(destroyed());
        };
        // The SH pass writes the table's rows only (the sweep's buffer has a window of room
        // past them).
        let table_bytes = desc.directions.len() as u64 * k as u64 * 4;
        let i_dirs = [vk::DescriptorBufferInfo::default()
            .buffer(dirs.raw)
            .range(vk::WHOLE_SIZE)];
        let i_table = [vk::DescriptorBufferInfo::default()
            .buffer(ytab.raw)
            .range(table_bytes)];
        let writes = [
            write(self.sh_set, 0, T::STORAGE_BUFFER).buffer_info(&i_dirs),
            write(self.sh_set, 1, T::STORAGE_BUFFER).buffer_info(&i_table),
        ];
        // SAFETY: every handle written is alive and owned by this bake.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        let inputs = Inputs {
            dirs,
            ytab,
            density_view: self.density_view,
            accumulator: acc,
            image,
        };
        match &mut self.pass {
            Pass::March(m) => m.write_sets(ctx, &sets[1..], &inputs),
            Pass::Sweep(s) => s.write_sets(ctx, &sets[1..], &inputs),
        }
    }

    /// Frees the staging buffer once the upload recorded by [`GpuBake::record_upload`] has
    /// finished on the GPU (the standalone bake calls it after the upload's submission, so the
    /// staging copy does not stay resident through the bake). Later `record_upload` calls fail.
    pub fn release_staging(&mut self, ctx: &Context) -> Result<()> {
        match self.staging.take() {
            Some(b) => ctx.destroy_buffer(b),
            None => Ok(()),
        }
    }

    /// Frees every buffer the bake works with (the staging copy, the directions, the density,
    /// the SH table, the accumulator and the sweep's patterns and rings), keeping only the
    /// transfer image and the pipelines. Call it once the last chunk's submission has finished
    /// on the GPU; the standalone bake does so before it reads the image back, so the working
    /// set and the read-back copy are never resident together. Afterwards only
    /// [`GpuBake::record_finish`], [`GpuBake::read_back`], [`GpuBake::image`] and
    /// [`GpuBake::destroy`] work; the `record_upload` and `record_chunk` calls fail.
    pub fn release_working(&mut self, ctx: &Context) -> Result<()> {
        // Views before their buffers; the first error is kept, every buffer still destroyed.
        ctx.destroy_texel_view(std::mem::replace(
            &mut self.density_view,
            vk::BufferView::null(),
        ));
        let mut first_err = match &mut self.pass {
            Pass::March(m) => {
                m.release_working(ctx);
                Ok(())
            }
            Pass::Sweep(s) => s.release_working(ctx),
        };
        for b in [
            self.staging.take(),
            self.dirs.take(),
            self.density.take(),
            self.ytab.take(),
            self.accumulator.take(),
        ]
        .into_iter()
        .flatten()
        {
            first_err = first_err.and(ctx.destroy_buffer(b));
        }
        first_err
    }

    /// The bytes of every buffer and of the image this bake allocated (the figures its memory
    /// check used).
    pub fn sizes(&self) -> BakeSizes {
        self.sizes
    }

    /// The transfer texture array (see the module note for its layout).
    pub fn image(&self) -> Option<&Image> {
        self.image.as_ref()
    }

    /// Number of chunks [`GpuBake::record_chunk`] accepts: groups of whole voxels for the
    /// march, one (direction batch, shell) step for the sweep.
    pub fn num_chunks(&self) -> u64 {
        match &self.pass {
            Pass::March(m) => m.num_chunks(self.voxels),
            Pass::Sweep(s) => s.num_chunks(self.push.dims[2]),
        }
    }

    /// Ray marches (voxels × directions) chunk `i` covers: its voxels × every direction for the
    /// march, one shell × its batch's directions for the sweep (whose walks are shorter than
    /// the march's rays, so this overstates its work). The standalone bake groups chunks into
    /// submissions of at most [`MARCHES_PER_SUBMIT`] by it.
    pub fn chunk_marches(&self, i: u64) -> u64 {
        match &self.pass {
            Pass::March(m) => m.chunk(i, self.voxels).1 * self.push.num_dirs as u64,
            Pass::Sweep(s) => s.chunk_marches(i, self.push.dims),
        }
    }

    /// Voxels done once chunks `0..=i` have run (for the sweep, the share of its work done,
    /// in voxels).
    pub fn voxels_after_chunk(&self, i: u64) -> u64 {
        match &self.pass {
            Pass::March(m) => m.voxels_after_chunk(i, self.voxels),
            Pass::Sweep(_) => {
                (i + 1).min(self.num_chunks()) * self.voxels / self.num_chunks().max(1)
            }
        }
    }

    /// Records the upload and the SH-table pass (see the recording contract).
    ///
    /// # Safety
    /// * `cmd` must be a command buffer of `ctx.device` in the recording state, on a queue of
    ///   `ctx.queue_family`.
    /// * The staging buffer must not be in use by an earlier, unfinished submission that
    ///   writes it (nothing in furprt does).
    pub unsafe fn record_upload(&self, ctx: &Context, cmd: vk::CommandBuffer) -> Result<()> {
        let (Some(shp), Some(dirs), Some(density), Some(ytab), Some(image), Some(staging)) = (
            &self.sh_pipeline,
            &self.dirs,
            &self.density,
            &self.ytab,
            &self.image,
            &self.staging,
        ) else {
            return Err(destroyed());
        };
        let d = &ctx.device;
        let dir_bytes = dirs.size;
        unsafe {
            d.cmd_copy_buffer(
                cmd,
                staging.raw,
                dirs.raw,
                &[vk::BufferCopy::default().size(dir_bytes)],
            );
            d.cmd_copy_buffer(
                cmd,
                staging.raw,
                density.raw,
                &[vk::BufferCopy::default()
                    .src_offset(dir_bytes)
                    .size(density.size)],
            );
            // Both methods read the density through a texel view. The sweep reads its headers,
            // pieces and SH table as uniform buffers; the march reads its SH table through a
            // texel view and its directions as a storage buffer.
            let mut uploaded = vec![
                barrier::buffer(dirs.raw, Access::TransferWrite, Access::ComputeRead),
                barrier::buffer(density.raw, Access::TransferWrite, Access::ComputeTexelRead),
            ];
            let table_read = match &self.pass {
                Pass::March(_) => Access::ComputeTexelRead,
                Pass::Sweep(s) => {
                    uploaded.extend(s.record_upload(
                        ctx,
                        cmd,
                        staging,
                        dir_bytes + density.size,
                    )?);
                    Access::ComputeUniformRead
                }
            };
            barrier::record(
                d,
                cmd,
                &uploaded,
                &[barrier::image(
                    image.raw,
                    Access::Nothing,
                    Access::ComputeWrite,
                )],
            );
            let push = ShPush {
                num_dirs: self.push.num_dirs,
                bands: self.bands as i32,
            };
            shp.record_dispatch(
                d,
                cmd,
                self.sh_set,
                bytemuck::bytes_of(&push),
                [self.push.num_dirs.div_ceil(WORKGROUP), 1, 1],
            );
            barrier::record(
                d,
                cmd,
                &[barrier::buffer(ytab.raw, Access::ComputeWrite, table_read)],
                &[],
            );
        }
        Ok(())
    }

    /// Records chunk `i` of the voxel pass (see the recording contract).
    ///
    /// # Safety
    /// * As for [`GpuBake::record_upload`]; `record_upload` must have been recorded earlier on
    ///   the same queue (in this or an earlier submission).
    pub unsafe fn record_chunk(&self, ctx: &Context, cmd: vk::CommandBuffer, i: u64) -> Result<()> {
        let (Some(image), Some(acc), Some(_), Some(_)) =
            (&self.image, &self.accumulator, &self.dirs, &self.density)
        else {
            return Err(destroyed());
        };
        if i >= self.num_chunks() {
            return Err(Error::Argument {
                field: "chunk",
                value: i.to_string(),
                allowed: format!("0 ..< {}", self.num_chunks()),
            });
        }
        let targets = Targets {
            accumulator: acc,
            image,
        };
        // SAFETY (both): forwarded from the caller; `i` is in range.
        match &self.pass {
            Pass::March(m) => unsafe {
                m.record_chunk(ctx, cmd, i, &self.push, self.voxels, targets)
            },
            Pass::Sweep(s) => unsafe { s.record_step(ctx, cmd, i, &self.push, targets) },
        }
    }

    /// Makes the bake's writes visible to `next` and moves the image to its layout.
    ///
    /// # Safety
    /// * As for [`GpuBake::record_chunk`], after the last chunk.
    pub unsafe fn record_finish(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        next: Access,
    ) -> Result<()> {
        let image = self.image.as_ref().ok_or_else(destroyed)?;
        unsafe {
            barrier::record(
                &ctx.device,
                cmd,
                &[],
                &[barrier::image(image.raw, Access::ComputeWrite, next)],
            )
        };
        Ok(())
    }

    /// Records the whole bake into one command buffer, leaving the image ready for `next`.
    ///
    /// # Safety
    /// * As for [`GpuBake::record_upload`].
    pub unsafe fn record_bake(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        next: Access,
    ) -> Result<()> {
        unsafe {
            self.record_upload(ctx, cmd)?;
            for i in 0..self.num_chunks() {
                self.record_chunk(ctx, cmd, i)?;
            }
            self.record_finish(ctx, cmd, next)
        }
    }

    /// Destroys every resource this bake created (once the GPU is done with them).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        // The first error is kept; everything is still destroyed.
        let mut first_err = self.release_working(ctx);
        if let Some(i) = self.image.take() {
            first_err = first_err.and(ctx.destroy_image(i));
        }
        match &mut self.pass {
            Pass::March(m) => m.destroy(ctx),
            Pass::Sweep(s) => first_err = first_err.and(s.destroy(ctx)),
        }
        if let Some(p) = self.sh_pipeline.take() {
            ctx.destroy_compute_pipeline(p);
        }
        ctx.destroy_descriptor_pool(std::mem::replace(
            &mut self.pool,
            vk::DescriptorPool::null(),
        ));
        first_err
    }
}

/// The standalone GPU bake: uploads, runs the chunks one submission each (calling `progress`
/// with the voxels done after each), reads the texture array back and frees everything.
pub fn bake_gpu(
    ctx: &Context,
    vol: &DensityVolume,
    desc: &BakeDesc,
    storage: Storage,
    progress: &dyn Fn(u64),
) -> Result<Transfer> {
    let mut bake = GpuBake::new(ctx, vol, desc, storage)?;
    let result = (|| {
        // SAFETY (all three): command buffers come fresh from `submit_and_wait` on ctx's queue.
        ctx.submit_and_wait("furprt bake upload", |cmd| unsafe {
            bake.record_upload(ctx, cmd)
        })?;
        bake.release_staging(ctx)?;
        // Chunks go in submissions of up to MARCHES_PER_SUBMIT marches (at least one chunk):
        // the sweep's chunks are single dispatches, and a wait after each cost lavapipe about
        // 2.5 % of the sweep's chunk time on the default scene (0.983 against 0.958 s, medians
        // of 6 alternating runs).
        let n = bake.num_chunks();
        let mut first = 0;
        while first < n {
            let mut end = first + 1;
            let mut marches = bake.chunk_marches(first);
            while end < n && marches + bake.chunk_marches(end) <= MARCHES_PER_SUBMIT {
                marches += bake.chunk_marches(end);
                end += 1;
            }
            ctx.submit_and_wait("furprt bake chunks", |cmd| {
                (first..end).try_for_each(|i| unsafe { bake.record_chunk(ctx, cmd, i) })
            })?;
            progress(bake.voxels_after_chunk(end - 1));
            first = end;
        }
        ctx.submit_and_wait("furprt bake finish", |cmd| unsafe {
            bake.record_finish(ctx, cmd, Access::TransferRead)
        })?;
        // The working set goes before the read-back copy and the f64 transfer arrive.
        bake.release_working(ctx)?;
        bake.read_back(ctx)
    })();
    let destroyed = bake.destroy(ctx);
    let t = result?;
    destroyed?;
    Ok(t)
}

impl Destroy for GpuBake {
    fn destroy(&mut self, ctx: &Context) -> Result<()> {
        GpuBake::destroy(self, ctx)
    }
}
