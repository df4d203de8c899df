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
//! accumulator, whichever is larger. On the default scene `furprt bench` measured 41.5 MiB
//! (march) and 48.0 MiB (sweep) of peak RSS for 32.5 MiB of bake data, against 61 and 98 MiB
//! before; the sweep's shader with paired directions now adds about 4.7 MiB of driver and
//! compiler memory from its pipelines' creation on (56 MiB, README "Memory (P4)"). That
//! assumes freed memory goes back to the system: after a first bake's large frees glibc
//! raises its mmap threshold and keeps later frees in its heap, so a second sweep bake in one
//! process peaked at 67.3 MiB (45.8 MiB with `malloc_trim(0)` after
//! [`GpuBake::release_working`]). The host's allocator policy is the embedder's; furprt does
//! not call `malloc_trim`.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::cpu::{BakeDesc, Transfer};
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::barrier::{self, Access};
use crate::gpu::memory::{Buffer, BufferDesc, Image, ImageDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{conv, shaders, Context};
use crate::scene::{BakeMethod, Skin, Storage};
use crate::sh;

/// Ray marches (voxels × directions) in one submission of the standalone bake.
pub const MARCHES_PER_SUBMIT: u64 = 1 << 23;
/// Invocations per workgroup (`local_size_x` in the shaders).
const WORKGROUP: u32 = 64;

/// `bake.comp`'s push constants (std430 offsets match `#[repr(C)]` here: 68 bytes, no padding).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct BakePush {
    dims: [u32; 3],
    num_dirs: u32,
    size: [f32; 3],
    absorption: f32,
    max_len: f32,
    skin: u32,
    first_voxel: u32,
    voxel_count: u32,
    num_coeffs: i32,
    layers_per_shell: u32,
    first_dir: u32,
    dir_count: u32,
    flags: u32,
}

const FLAG_FIRST_BATCH: u32 = 1;
const FLAG_LAST_BATCH: u32 = 2;

/// `bake_sweep.comp`'s push constants (40 bytes, no padding).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct SweepPush {
    dims: [u32; 3],
    shell: u32,
    up: u32,
    row_base: u32,
    dir_count: u32,
    pad_shells: u32,
    absorption: f32,
    flags: u32,
}

/// Bytes of one packed direction header in `bake_sweep.comp` (two `uvec4`s).
const META_BYTES: u64 = 32;
/// Bytes of one pattern piece (`uvec2`: offset into the tiled shell, length bits).
const PIECE_BYTES: u64 = 8;
/// Texels one sweep invocation owns (`TEXELS` in `bake_sweep.comp`): a quad adjacent in x.
const SWEEP_TEXELS: u64 = 4;

/// Invocations of one sweep dispatch: one per quad of texels, `ceil(W/4)` per row.
fn sweep_invocations(width: usize, height: usize) -> u64 {
    (width as u64).div_ceil(SWEEP_TEXELS) * height as u64
}
/// The most bytes the sweep's rings (finished transmittances or optical depths) may take.
const MAX_PATH_BYTES: u64 = 64 << 20;
/// The rings one batch should take, at least: a batch closes before its rings pass this or
/// half the f32 accumulator, whichever is larger (a single direction may exceed it, up to
/// [`MAX_PATH_BYTES`]). Smaller batches keep the bake's peak memory near its own data, for the
/// price of more dispatches and accumulator round trips. Measured on lavapipe, same bits each:
/// * default scene (accumulator 12.5 MiB, so 8 MiB): 7 batches instead of 2, chunk time
///   0.962 and 0.957 s against 0.959 and 1.001 s (medians of 6 alternating runs, two rounds),
///   peak RSS 48 instead of 63 MiB;
/// * 128²×64 (accumulator 100 MiB, so 50 MiB): 6.86 s against 6.90 s with 64 MiB; a fixed
///   8 MiB there took 9.0–9.7 s, the accumulator's round trips.
const RING_TARGET_BYTES: u64 = 8 << 20;
/// Ring slots one batch may address (the direction header's 16-bit field).
const MAX_RING_SLOTS: u64 = (1 << 16) - 1;
/// The largest uniform-buffer window the sweep binds per batch (its headers, pieces and SH
/// rows each fit one; a smaller `maxUniformBufferRange` makes the windows and batches smaller).
const MAX_UBO_BYTES: u64 = 64 << 10;

/// One run of the sweep over every shell for a subset of the directions.
#[derive(Clone, Copy, Debug)]
struct SweepBatch {
    count: u32,
    /// Shells top down (directions going up) or bottom up (toward a transparent skin).
    up: bool,
    /// Its directions have truncation windows (`sweep::Window`): their rings hold optical
    /// depths, and they run on the pipeline specialized with `WINDOWS`. A batch holds only
    /// directions with windows or only directions without.
    windows: bool,
    /// Ring slots (planes of optical depth) its directions use: one more than the stride, or
    /// than the truncation window's shells, each.
    slots: u32,
    /// Pattern pieces of its directions.
    pieces: u32,
    /// Byte offsets of its uniform-buffer windows: its headers and pieces start sections of
    /// their own (aligned); the SH table's window starts at its first row aligned down, and
    /// the row lies `row_base` floats into it.
    meta_at: u64,
    pieces_at: u64,
    table_at: u64,
    row_base: u32,
}

/// The host-side plan of a sweep bake: what is uploaded and how it is dispatched.
struct SweepPlan {
    /// Direction indices in header order, then the blocked ones: the order the directions are
    /// uploaded in, so SH-table row j belongs to header j.
    order: Vec<usize>,
    meta: Vec<u8>,
    pieces: Vec<u8>,
    batches: Vec<SweepBatch>,
    /// Zero shells the tiled density carries below and above the volume (one: the shader ends
    /// each walk at the exit face, and the zero shell keeps the second `vec4` fetch of a quad
    /// in the outermost shell inside the buffer).
    pad_shells: u32,
    /// Bytes of one uniform-buffer window (a multiple of 16; `UBO_VEC4S` in the shader). The
    /// header and piece buffers, and the SH table, carry one window past their data so every
    /// batch's window lies inside them.
    ubo_bytes: u64,
    /// The width is a multiple of 4, so the rings are read and written a quad at a time
    /// (`RING_QUADS` in the shader): each ring row then carries 4 floats of apron.
    ring_quads: bool,
    /// Floats in one ring plane: `(W + 4)·H` with quads, else `W·H`.
    ring_plane: u64,
}

/// Floats in one row of the sweep's tiled density: the row twice, rounded up to a whole
/// `vec4` (`bake_sweep.comp` computes the same), so every quad of texels starts aligned.
fn tiled_row(width: usize) -> usize {
    (2 * width).next_multiple_of(4)
}

impl SweepPlan {
    /// Bytes of the tiled density: each shell as 2H rows of [`tiled_row`] floats, with the
    /// zero shells.
    fn density_bytes(&self, vol: &DensityVolume) -> u64 {
        (vol.shells as u64 + 2 * self.pad_shells as u64)
            * (tiled_row(vol.width) * 2 * vol.height) as u64
            * 4
    }

    /// Ring slots of the largest batch (at least 1): sizes `paths`.
    fn max_slots(&self) -> u64 {
        self.batches
            .iter()
            .map(|b| b.slots as u64)
            .max()
            .unwrap_or(1)
            .max(1)
    }
}

/// Builds the sweep's patterns and batches, checking every limit they touch first.
/// Directions blocked by an opaque skin get no pattern and no work. On a driver that caps loop
/// iterations, a batch stays under the cap (its pattern pieces plus K terms per direction).
fn plan_sweep(ctx: &Context, vol: &DensityVolume, desc: &BakeDesc) -> Result<SweepPlan> {
    use super::sweep::{check_patterns, Lattice, Pattern};
    check_patterns(vol, desc)?;
    let lattice = Lattice::of(vol, desc.walk());
    let (w, h) = (vol.width as i64, vol.height as i64);
    let plane = (vol.width * vol.height) as u64;
    let k = sh::num_coeffs(desc.bands) as u64;
    let range = ctx.limits().max_storage_buffer_range as u64;
    let path_budget = MAX_PATH_BYTES.min(range);
    // The rings are read through a texel buffer (rgba32f with quads, r32f without): every slot
    // must be addressable there too.
    let texel_max = ctx.limits().max_texel_buffer_elements as u64;
    let ring_quads = vol.width % 4 == 0;
    let (ring_plane, floats_per_texel) = if ring_quads {
        ((vol.width as u64 + 4) * vol.height as u64, 4)
    } else {
        (plane, 1)
    };
    let slot_budget = (path_budget / (ring_plane * 4))
        .min(MAX_RING_SLOTS)
        .min(texel_max.saturating_mul(floats_per_texel) / ring_plane);
    // Half the f32 accumulator, which several batches need anyway (at least RING_TARGET_BYTES).
    let ring_target = RING_TARGET_BYTES.max(plane * vol.shells as u64 * k * 2);
    let ubo_bytes = (ctx.limits().max_uniform_buffer_range as u64).min(MAX_UBO_BYTES) / 16 * 16;
    let align = ctx.limits().min_uniform_buffer_offset_alignment.max(16);
    let cap = ctx.max_loop_iterations();
    // Loop iterations of one invocation: set-up and the accumulator's clear, load and store,
    // then per direction the pattern pieces, the K terms and the per-texel loops around them.
    // The loops over an invocation's TEXELS texels inside the piece and K loops have a constant
    // trip count and are unrolled by the compiler, so they count once (measured on llvmpipe:
    // the default scene then fits one batch, and `tests/gpu.rs` compares every coefficient with
    // the CPU, which a loop stopped by the cap would fail).
    let t = SWEEP_TEXELS;
    let fixed = t * (2 * k + 4 * 4 + 4) + 64;
    let mut sides: [Vec<(usize, Pattern)>; 2] = [vec![], vec![]];
    for (i, d) in desc.directions.iter().enumerate() {
        if let Some(p) = Pattern::new(&lattice, &desc.march, *d) {
            sides[usize::from(!p.up)].push((i, p));
        }
    }
    // The shader ends each walk at the exit face, so one zero shell each side is enough: it
    // keeps a quad's second vec4 fetch in the outermost shells inside the buffer.
    let mut plan = SweepPlan {
        meta: vec![],
        order: vec![],
        pieces: vec![],
        batches: vec![],
        pad_shells: 1,
        ubo_bytes,
        ring_quads,
        ring_plane,
    };
    // A batch's windows: its header and piece sections start aligned; its SH rows start
    // wherever the previous batch's ended.
    let open = |plan: &mut SweepPlan, first_meta: u32, up: bool, windows: bool| {
        let pad_to =
            |v: &mut Vec<u8>| v.resize((v.len() as u64).next_multiple_of(align) as usize, 0);
        pad_to(&mut plan.meta);
        pad_to(&mut plan.pieces);
        let row = first_meta as u64 * k * 4;
        SweepBatch {
            count: 0,
            up,
            windows,
            slots: 0,
            pieces: 0,
            meta_at: plan.meta.len() as u64,
            pieces_at: plan.pieces.len() as u64,
            table_at: row / align * align,
            row_base: ((row % align) / 4) as u32,
        }
    };
    if w > 4096 || h > 4096 {
        return Err(Error::DeviceLimit {
            field: "volume.width × height".into(),
            what: "sweep tile size".into(),
            needed: w.max(h) as u64,
            limit: "the sweep's direction header fields (12-bit offsets)",
            max: 4096,
        });
    }
    let mut n_meta = 0u32;
    let row = tiled_row(vol.width) as i64;
    let shell_floats = row * 2 * h;
    for (side, up) in sides.iter_mut().zip([true, false]) {
        // Directions without windows first, then those with (stable: the same order each
        // time), so each kind fills batches of its own.
        side.sort_by_key(|(_, p)| p.window.is_some());
        // Opened without windows: a side that has only windowed directions swaps this empty
        // batch for one with them at its first direction (an empty batch is never kept).
        let mut batch = open(&mut plan, n_meta, up, false);
        let mut iterations = fixed;
        for (i, p) in side.iter() {
            let tail = p.window.as_ref().map_or(&[][..], |win| &win.tail[..]);
            let n_pieces = (p.pieces.len() + tail.len()) as u64;
            let cost = n_pieces + k + 4 * t + 4;
            // A direction that reads no shell (a steep one's walk to the top) keeps one plane.
            let ring = if p.recurse {
                p.window.as_ref().map_or(p.stride, |win| win.shells) as u64 + 1
            } else {
                1
            };
            // What makes a walk long: a steep direction walks the whole fur.
            let walk_field = if p.spans_fur(vol.shells) {
                "volume.shells (a steep direction walks to the top; bake.sweep_steep)"
            } else {
                "bake.max_ray_length / volume.texel_size, volume.shell_spacing"
            };
            if let Some(cap) = cap {
                if fixed + cost > cap {
                    return Err(Error::DeviceLimit {
                        field: walk_field.into(),
                        what: "loop iterations for one direction's pattern".into(),
                        needed: fixed + cost,
                        limit: "the driver's loop-iteration cap (llvmpipe)",
                        max: cap,
                    });
                }
            }
            if ring > slot_budget {
                return Err(Error::DeviceLimit {
                    field: "volume.width × height".into(),
                    what: "sweep optical-depth ring bytes for one direction".into(),
                    needed: ring * ring_plane * 4,
                    limit: "maxStorageBufferRange, maxTexelBufferElements or furprt's 64 MiB path budget",
                    max: path_budget,
                });
            }
            if p.pieces.len().max(tail.len()) >= 1 << 16 {
                return Err(Error::DeviceLimit {
                    field: walk_field.into(),
                    what: "sweep pattern pieces per direction".into(),
                    needed: p.pieces.len().max(tail.len()) as u64,
                    limit: "the sweep's direction header fields (16-bit count)",
                    max: (1 << 16) - 1,
                });
            }
            // One direction's pieces and SH row must fit a window of their own.
            let row_room = ubo_bytes.saturating_sub(align - 4) / 4;
            if n_pieces * PIECE_BYTES > ubo_bytes || k > row_room {
                return Err(Error::DeviceLimit {
                    field: format!("{walk_field}, bake.bands"),
                    what: "sweep pattern pieces per direction".into(),
                    needed: n_pieces,
                    limit: "maxUniformBufferRange (one window of pieces per batch)",
                    max: ubo_bytes / PIECE_BYTES,
                });
            }
            let full = batch.windows != p.window.is_some()
                || batch.slots as u64 + ring > slot_budget
                || (batch.count > 0 && (batch.slots as u64 + ring) * ring_plane * 4 > ring_target)
                || cap.is_some_and(|c| iterations + cost > c)
                || (batch.count as u64 + 1) * META_BYTES > ubo_bytes
                || (batch.pieces as u64 + n_pieces) * PIECE_BYTES > ubo_bytes
                || batch.row_base as u64 * 4 + (batch.count as u64 + 1) * k * 4 > ubo_bytes;
            if full {
                if batch.count > 0 {
                    plan.batches.push(batch);
                }
                batch = open(&mut plan, n_meta, up, p.window.is_some());
                iterations = fixed;
            }
            iterations += cost;
            let wrap = |v: f64, n: i64| (v.floor() as i64).rem_euclid(n) as u32;
            let unorm = |v: f64| ((v - v.floor()) * 65535.0).round().clamp(0.0, 65535.0) as u32;
            let (win_shells, win_offset) = p
                .window
                .as_ref()
                .map_or((0, [0.0; 2]), |win| (win.shells as u32, win.offset));
            let fields: [u32; 8] = [
                batch.pieces,
                p.pieces.len() as u32 | (batch.slots << 16),
                wrap(p.offset[0], w)
                    | (wrap(p.offset[1], h) << 12)
                    | ((if p.recurse { p.stride as u32 } else { 0 }) << 24)
                    | (u32::from(p.recurse) << 31),
                unorm(p.offset[0]) | (unorm(p.offset[1]) << 16),
                tail.len() as u32 | (win_shells << 16),
                wrap(win_offset[0], w) | (wrap(win_offset[1], h) << 12),
                unorm(win_offset[0]) | (unorm(win_offset[1]) << 16),
                0,
            ];
            batch.count += 1;
            batch.slots += ring as u32;
            plan.order.push(*i);
            plan.meta
                .extend(fields.iter().flat_map(|f| f.to_le_bytes()));
            let sign = if up { 1 } else { -1 };
            for q in p.pieces.iter().chain(tail) {
                // Signed: a shell step toward the skin is a negative offset (u32 wraps back).
                let offset = sign * q.ds as i64 * shell_floats
                    + q.dy.rem_euclid(h) * row
                    + q.dx.rem_euclid(w);
                let piece = [offset as i32 as u32, (q.len as f32).to_bits()];
                plan.pieces
                    .extend(piece.iter().flat_map(|f| f.to_le_bytes()));
            }
            batch.pieces += n_pieces as u32;
            n_meta += 1;
        }
        if batch.count > 0 {
            plan.batches.push(batch);
        }
    }
    let mut listed = vec![false; desc.directions.len()];
    for i in &plan.order {
        listed[*i] = true;
    }
    plan.order
        .extend((0..desc.directions.len()).filter(|i| !listed[*i]));
    if plan.batches.is_empty() {
        // Every direction is blocked: one empty batch still writes the (zero) transfer.
        let empty = open(&mut plan, 0, true, false);
        plan.batches.push(empty);
    }
    // One window past the data, so the last batch's window lies inside the buffer.
    plan.meta.resize(plan.meta.len() + ubo_bytes as usize, 0);
    plan.pieces
        .resize(plan.pieces.len() + ubo_bytes as usize, 0);
    let groups = sweep_invocations(vol.width, vol.height).div_ceil(WORKGROUP as u64);
    let groups_max = ctx.limits().max_compute_work_group_count[0] as u64;
    if groups > groups_max {
        return Err(Error::DeviceLimit {
            field: "volume.width × height".into(),
            what: "workgroups per sweep dispatch".into(),
            needed: groups,
            limit: "maxComputeWorkGroupCount[0]",
            max: groups_max,
        });
    }
    // The tiled density is read through a texel buffer.
    let density_texels = plan.density_bytes(vol) / 16;
    if density_texels > texel_max {
        return Err(Error::DeviceLimit {
            field: "volume.width × height × shells (and bake.sweep_budget)".into(),
            what: "sweep tiled density texels".into(),
            needed: density_texels,
            limit: "maxTexelBufferElements",
            max: texel_max,
        });
    }
    if plan.batches.len() > 1 && plane * vol.shells as u64 * k * 4 > range {
        return Err(Error::DeviceLimit {
            field: "volume size × bake.bands²".into(),
            what: "accumulator bytes".into(),
            needed: plane * vol.shells as u64 * k * 4,
            limit: "maxStorageBufferRange",
            max: range,
        });
    }
    Ok(plan)
}

/// `sh_table.comp`'s push constants.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct ShPush {
    num_dirs: u32,
    bands: i32,
}

/// The bytes of a `#[repr(C)]` push-constant struct.
fn push_bytes<T: Copy>(v: &T) -> &[u8] {
    // SAFETY: only called with the padding-free `#[repr(C)]` structs of 4-byte fields above.
    unsafe { std::slice::from_raw_parts(v as *const T as *const u8, std::mem::size_of::<T>()) }
}

/// Directions and weights as the shaders read them: `vec4(x, y, z, w)`, little-endian f32.
fn pack_directions(dirs: impl Iterator<Item = (glam::DVec3, f64)>) -> Vec<u8> {
    dirs.flat_map(|(d, w)| [d.x as f32, d.y as f32, d.z as f32, w as f32])
        .flat_map(f32::to_le_bytes)
        .collect()
}

/// Texture-array layers per shell for `k` coefficients.
pub fn layers_per_shell(k: usize) -> usize {
    k.div_ceil(4)
}

/// Where coefficient `i` of shell `s` lives: `(layer, channel)`.
pub fn texel_location(s: usize, i: usize, k: usize) -> (usize, usize) {
    (s * layers_per_shell(k) + i / 4, i % 4)
}

/// The most bytes [`GpuBake::read_back`] copies per submission (whole shells; at least one).
pub const READBACK_BYTES: u64 = 1 << 20;

/// Unpacks whole shells of the texture array's layout (`raw`: their layers, tightly packed)
/// into `out`, the same shells in [`Transfer`]'s layout (`plane` texels of `k` values each).
fn unpack_shells(raw: &[u8], plane: usize, k: usize, f16: bool, out: &mut [f64]) {
    let channel = |layer: usize, p: usize, c: usize| -> f64 {
        let idx = (layer * plane + p) * 4 + c;
        if f16 {
            half::f16::from_le_bytes([raw[idx * 2], raw[idx * 2 + 1]]).to_f64()
        } else {
            let b = [
                raw[idx * 4],
                raw[idx * 4 + 1],
                raw[idx * 4 + 2],
                raw[idx * 4 + 3],
            ];
            f32::from_le_bytes(b) as f64
        }
    };
    for (s, shell) in out.chunks_exact_mut(plane * k).enumerate() {
        for (p, texel) in shell.chunks_exact_mut(k).enumerate() {
            for (i, v) in texel.iter_mut().enumerate() {
                let (layer, c) = texel_location(s, i, k);
                *v = channel(layer, p, c);
            }
        }
    }
}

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
    bake_pipeline: Option<ComputePipeline>,
    /// The sweep's pipeline for batches with truncation windows (`WINDOWS`), built only when
    /// a batch has them.
    window_pipeline: Option<ComputePipeline>,
    pool: vk::DescriptorPool,
    sh_set: vk::DescriptorSet,
    /// The march's one set, or one per sweep batch (each binds its batch's uniform windows).
    bake_sets: Vec<vk::DescriptorSet>,
    staging: Option<Buffer>,
    dirs: Option<Buffer>,
    ytab: Option<Buffer>,
    density: Option<Buffer>,
    accumulator: Option<Buffer>,
    /// Sweep only: per-direction pattern headers, pattern pieces, and the rings of finished
    /// transmittances (or optical depths), with the texel views the sweep reads the density and the rings through.
    meta: Option<Buffer>,
    pieces: Option<Buffer>,
    paths: Option<Buffer>,
    density_view: vk::BufferView,
    paths_view: vk::BufferView,
    /// March only: the SH table, read through a texel view.
    ytab_view: vk::BufferView,
    image: Option<Image>,
    method: BakeMethod,
    batches: Vec<SweepBatch>,
    /// Zero shells below and above the sweep's tiled density (see `SweepPlan`).
    pad_shells: u32,
    push: BakePush,
    /// Directions per dispatch (all of them unless the driver caps loop iterations).
    dir_batch: u32,
    bands: usize,
    voxels: u64,
    chunk_voxels: u64,
    /// What every buffer and the image take (checked against the heap before allocation).
    sizes: BakeSizes,
}

/// An upper bound on the voxel steps of one ray of `desc` in `vol` (the march loop's count).
fn max_steps_per_ray(vol: &DensityVolume, desc: &BakeDesc) -> u64 {
    let (tx, tz) = (vol.texel_size, vol.shell_spacing);
    let height = vol.shells as f64 * tz;
    desc.directions
        .iter()
        .map(|d| {
            let len = if d.z == 0.0 {
                desc.march.max_ray_length
            } else {
                desc.march.max_ray_length.min(height / d.z.abs())
            };
            let steps = len * (d.x.abs() / tx + d.y.abs() / tx + d.z.abs() / tz);
            steps.min(u32::MAX as f64) as u64 + 3
        })
        .max()
        .unwrap_or(3)
}

/// Directions per dispatch so that, where the driver caps loop iterations per invocation,
/// one invocation stays under the cap: the march loop and the K-term loop for each direction,
/// plus the accumulator load, clear and store loops. `None` when even one direction is over.
fn direction_batch(ctx: &Context, vol: &DensityVolume, desc: &BakeDesc) -> Option<u32> {
    let n = desc.directions.len() as u64;
    let Some(cap) = ctx.max_loop_iterations() else {
        return Some(n as u32);
    };
    let k = sh::num_coeffs(desc.bands) as u64;
    let fixed = 64 + 2 * k + 16 + 64; // clear, load, store, and a margin
    let per_dir = 1 + max_steps_per_ray(vol, desc) + k;
    let d = cap.saturating_sub(fixed) / per_dir;
    (d >= 1).then_some(d.min(n) as u32)
}

/// Checks every device limit the bake touches, all before any allocation.
fn check_limits(
    ctx: &Context,
    vol: &DensityVolume,
    desc: &BakeDesc,
    storage: Storage,
) -> Result<()> {
    let lim = ctx.limits();
    let k = sh::num_coeffs(desc.bands);
    let n = desc.directions.len() as u64;
    let voxels = vol.voxels() as u64;
    let layers = (vol.shells * layers_per_shell(k)) as u64;
    let over =
        |field: &str, what: &str, needed: u64, limit: &'static str, max: u64| -> Result<()> {
            if needed > max {
                return Err(Error::DeviceLimit {
                    field: field.into(),
                    what: what.into(),
                    needed,
                    limit,
                    max,
                });
            }
            Ok(())
        };
    if desc.bands == 0 || desc.bands > shaders::MAX_BANDS {
        return Err(Error::SceneField {
            origin: "GPU bake".into(),
            field: "bake.bands".into(),
            value: desc.bands.to_string(),
            allowed: format!("1 ..= {} (the shaders' SH_MAX_BANDS)", shaders::MAX_BANDS),
        });
    }
    if voxels == 0 || n == 0 {
        return Err(Error::Argument {
            field: "volume / directions",
            value: format!("{voxels} voxels, {n} directions"),
            allowed: "at least one of each".into(),
        });
    }
    over(
        "volume.width",
        "image width",
        vol.width as u64,
        "maxImageDimension2D",
        lim.max_image_dimension2_d as u64,
    )?;
    over(
        "volume.height",
        "image height",
        vol.height as u64,
        "maxImageDimension2D",
        lim.max_image_dimension2_d as u64,
    )?;
    over(
        "volume.shells × ceil(bake.bands² / 4)",
        "texture-array layers",
        layers,
        "maxImageArrayLayers",
        lim.max_image_array_layers as u64,
    )?;
    // The density is read only through texel views (the march's r32f one, checked below; the
    // sweep's tiled rgba32f one, checked in `plan_sweep`), never bound as a storage buffer, so
    // maxStorageBufferRange does not bound it.
    let range = lim.max_storage_buffer_range as u64;
    over(
        "bake.directions",
        "direction buffer bytes",
        n * 16,
        "maxStorageBufferRange",
        range,
    )?;
    over(
        "bake.directions × bake.bands²",
        "SH table bytes",
        n * k as u64 * 4,
        "maxStorageBufferRange",
        range,
    )?;
    over(
        "volume.width × height × shells",
        "voxel index",
        voxels,
        "u32 voxel indices",
        u32::MAX as u64,
    )?;
    let groups_max = lim.max_compute_work_group_count[0] as u64;
    over(
        "bake.directions",
        "SH-table workgroups",
        n.div_ceil(WORKGROUP as u64),
        "maxComputeWorkGroupCount[0]",
        groups_max,
    )?;
    if desc.method == BakeMethod::March {
        // The march reads the density and the SH table through r32f texel views.
        let texels = lim.max_texel_buffer_elements as u64;
        over(
            "volume.width × height × shells",
            "density texels",
            voxels,
            "maxTexelBufferElements",
            texels,
        )?;
        over(
            "bake.directions × bake.bands²",
            "SH table texels",
            n * k as u64,
            "maxTexelBufferElements",
            texels,
        )?;
        let chunk = chunk_voxels(voxels, n);
        over(
            "volume size",
            "workgroups per bake chunk",
            chunk.div_ceil(WORKGROUP as u64),
            "maxComputeWorkGroupCount[0]",
            groups_max,
        )?;
        let Some(batch) = direction_batch(ctx, vol, desc) else {
            return Err(Error::DeviceLimit {
                field: "bake.max_ray_length / volume.texel_size, volume.shell_spacing".into(),
                what: "loop iterations for one direction's march".into(),
                needed: 1 + max_steps_per_ray(vol, desc) + k as u64,
                limit: "the driver's loop-iteration cap (llvmpipe)",
                max: ctx.max_loop_iterations().unwrap_or(u64::MAX),
            });
        };
        if (batch as u64) < n {
            over(
                "volume size × bake.bands²",
                "accumulator bytes",
                voxels * k as u64 * 4,
                "maxStorageBufferRange",
                range,
            )?;
        }
    }

    let format = conv::transfer_format(storage);
    // SAFETY: as above.
    let fp = unsafe {
        ctx.instance
            .get_physical_device_format_properties(ctx.physical_device, format)
    };
    let need = vk::FormatFeatureFlags::STORAGE_IMAGE | vk::FormatFeatureFlags::TRANSFER_SRC;
    if !fp.optimal_tiling_features.contains(need) {
        return Err(Error::Unsupported {
            device: ctx.device_name.clone(),
            missing: vec![format!(
                "{format:?} storage images with optimal tiling (bake.storage)"
            )],
        });
    }
    Ok(())
}

/// Voxels per chunk: as many as fit [`MARCHES_PER_SUBMIT`], in whole workgroups, at least one.
fn chunk_voxels(voxels: u64, dirs: u64) -> u64 {
    let per = (MARCHES_PER_SUBMIT / dirs.max(1)).max(1);
    let per = per.div_ceil(WORKGROUP as u64) * WORKGROUP as u64;
    per.min(voxels.div_ceil(WORKGROUP as u64) * WORKGROUP as u64)
}

/// The bytes of every buffer and of the image one bake allocates. One sizing serves both the
/// memory check before allocation (`check_memory`) and the allocations themselves
/// (`GpuBake::create`), so the check cannot miss a buffer that `create` makes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BakeSizes {
    /// The upload: directions, density, and the sweep's headers and patterns (host-visible;
    /// freed by [`GpuBake::release_staging`]).
    pub staging: u64,
    pub directions: u64,
    /// `W·H·S` floats for the march; the sweep's 2W × 2H tiled copy is 4× that, with its
    /// zero shells.
    pub density: u64,
    pub sh_table: u64,
    /// Partial sums between direction batches (`W·H·S·K` floats), or a 4-byte stub when the
    /// bake runs in one batch.
    pub accumulator: u64,
    /// Sweep only: direction headers, pattern pieces and the rings of finished transmittances
    /// (or optical depths).
    pub sweep_meta: u64,
    pub sweep_pieces: u64,
    pub sweep_paths: u64,
    /// The transfer texture array.
    pub image: u64,
}

impl BakeSizes {
    fn new(
        vol: &DensityVolume,
        desc: &BakeDesc,
        storage: Storage,
        plan: Option<&SweepPlan>,
        dir_batch: u32,
    ) -> BakeSizes {
        let k = sh::num_coeffs(desc.bands) as u64;
        let n = desc.directions.len() as u64;
        let voxels = vol.voxels() as u64;
        let layers = (vol.shells * layers_per_shell(k as usize)) as u64;
        let density = match plan {
            None => voxels * 4,
            Some(p) => p.density_bytes(vol),
        };
        let (meta, pieces, paths, batched) = match plan {
            Some(p) => (
                p.meta.len() as u64,
                p.pieces.len() as u64,
                // Whole vec4s: the shader writes the rings as a vec4 array.
                (p.max_slots() * p.ring_plane * 4).next_multiple_of(16),
                p.batches.len() > 1,
            ),
            None => (0, 0, 0, (dir_batch as u64) < n),
        };
        BakeSizes {
            staging: n * 16 + density + meta + pieces,
            directions: n * 16,
            density,
            // The sweep reads the table in uniform windows: one window of room past it.
            sh_table: n * k * 4 + plan.map_or(0, |p| p.ubo_bytes),
            accumulator: if batched { voxels * k * 4 } else { 4 },
            sweep_meta: meta,
            sweep_pieces: pieces,
            sweep_paths: paths,
            image: vol.width as u64
                * vol.height as u64
                * layers
                * conv::transfer_texel_bytes(storage),
        }
    }

    /// Everything together (the staging buffer included: it is alive while the rest are).
    pub fn total(&self) -> u64 {
        [
            self.staging,
            self.directions,
            self.density,
            self.sh_table,
            self.accumulator,
            self.sweep_meta,
            self.sweep_pieces,
            self.sweep_paths,
            self.image,
        ]
        .iter()
        .fold(0u64, |a, b| a.saturating_add(*b))
    }
}

/// Checks that a bake's buffers and image fit the largest device-local heap, before any of
/// them is allocated.
fn check_memory(ctx: &Context, sizes: &BakeSizes) -> Result<()> {
    // SAFETY: the physical device belongs to this context's instance.
    let mem = unsafe {
        ctx.instance
            .get_physical_device_memory_properties(ctx.physical_device)
    };
    let heap = mem
        .memory_heaps_as_slice()
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    if sizes.total() > heap {
        return Err(Error::DeviceLimit {
            field: "volume size × bake.bands² × bake.storage (and bake.method)".into(),
            what: "bake memory bytes".into(),
            needed: sizes.total(),
            limit: "largest device-local heap",
            max: heap,
        });
    }
    Ok(())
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
        check_limits(ctx, vol, desc, storage)?;
        let plan = match desc.method {
            BakeMethod::Sweep => Some(plan_sweep(ctx, vol, desc)?),
            BakeMethod::March => None,
        };
        let dir_batch = direction_batch(ctx, vol, desc).unwrap_or(1);
        let sizes = BakeSizes::new(vol, desc, storage, plan.as_ref(), dir_batch);
        check_memory(ctx, &sizes)?;
        let k = sh::num_coeffs(desc.bands);
        let lps = layers_per_shell(k);
        let voxels = vol.voxels() as u64;
        let n = desc.directions.len();
        let mut g = GpuBake {
            sh_pipeline: None,
            bake_pipeline: None,
            window_pipeline: None,
            pool: vk::DescriptorPool::null(),
            sh_set: vk::DescriptorSet::null(),
            bake_sets: vec![],
            staging: None,
            dirs: None,
            ytab: None,
            density: None,
            accumulator: None,
            meta: None,
            pieces: None,
            paths: None,
            density_view: vk::BufferView::null(),
            paths_view: vk::BufferView::null(),
            ytab_view: vk::BufferView::null(),
            image: None,
            method: desc.method,
            batches: vec![],
            pad_shells: 0,
            dir_batch,
            sizes,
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
            chunk_voxels: chunk_voxels(voxels, n as u64),
        };
        match g.create(ctx, vol, desc, storage, plan) {
            Ok(()) => Ok(g),
            Err(e) => {
                let _ = g.destroy(ctx);
                Err(e)
            }
        }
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
        let storage_dst = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let uniform_dst = vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let sweep = plan.is_some();
        let ubo_bytes = plan.as_ref().map_or(0, |p| p.ubo_bytes);
        let ring_quads = plan.as_ref().is_some_and(|p| p.ring_quads);

        let w = sh::directions::weight(desc.directions.len());
        // The sweep's headers name no direction: its SH-table rows follow the header order.
        let mut bytes = match &plan {
            Some(plan) => pack_directions(plan.order.iter().map(|i| (desc.directions[*i], w))),
            None => pack_directions(desc.directions.iter().map(|d| (*d, w))),
        };
        bytes.reserve(sz.staging as usize);
        match &plan {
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
            }
        }
        if let Some(plan) = &plan {
            bytes.extend_from_slice(&plan.meta);
            bytes.extend_from_slice(&plan.pieces);
            self.batches = plan.batches.clone();
            self.pad_shells = plan.pad_shells;
            self.meta = Some(ctx.create_buffer(&BufferDesc {
                name: "furprt sweep directions",
                size: sz.sweep_meta,
                usage: uniform_dst,
                location: MemoryLocation::GpuOnly,
            })?);
            self.pieces = Some(ctx.create_buffer(&BufferDesc {
                name: "furprt sweep patterns",
                size: sz.sweep_pieces,
                usage: uniform_dst,
                location: MemoryLocation::GpuOnly,
            })?);
            self.paths = Some(ctx.create_buffer(&BufferDesc {
                name: "furprt sweep transmittance rings",
                size: sz.sweep_paths,
                usage: vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
                location: MemoryLocation::GpuOnly,
            })?);
        }
        self.staging = Some(ctx.create_upload(
            "furprt bake staging",
            vk::BufferUsageFlags::TRANSFER_SRC,
            &bytes,
        )?);
        self.dirs = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake directions",
            size: sz.directions,
            usage: storage_dst,
            location: MemoryLocation::GpuOnly,
        })?);
        self.density = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake density",
            size: sz.density,
            usage: vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuOnly,
        })?);
        self.ytab = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake SH table",
            size: sz.sh_table,
            usage: if sweep {
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_BUFFER
            } else {
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
            },
            location: MemoryLocation::GpuOnly,
        })?);
        if let (true, Some(density), Some(paths)) = (sweep, &self.density, &self.paths) {
            self.density_view = ctx.create_texel_view(
                density,
                vk::Format::R32G32B32A32_SFLOAT,
                "furprt sweep density view",
            )?;
            let ring_format = if ring_quads {
                vk::Format::R32G32B32A32_SFLOAT
            } else {
                vk::Format::R32_SFLOAT
            };
            self.paths_view =
                ctx.create_texel_view(paths, ring_format, "furprt sweep rings view")?;
        } else if let (Some(density), Some(ytab)) = (&self.density, &self.ytab) {
            self.density_view = ctx.create_texel_view(
                density,
                vk::Format::R32_SFLOAT,
                "furprt march density view",
            )?;
            self.ytab_view =
                ctx.create_texel_view(ytab, vk::Format::R32_SFLOAT, "furprt march SH table view")?;
        }
        // Only a batched bake keeps partial sums between dispatches; otherwise a stub keeps the
        // descriptor valid.
        self.accumulator = Some(ctx.create_buffer(&BufferDesc {
            name: "furprt bake accumulator",
            size: sz.accumulator,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuOnly,
        })?);
        let layers = (vol.shells * layers_per_shell(k)) as u32;
        self.image = Some(ctx.create_image(&ImageDesc {
            name: "furprt transfer array",
            width: vol.width as u32,
            height: vol.height as u32,
            layers,
            format: conv::transfer_format(storage),
            usage: vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
        })?);

        use vk::DescriptorType as T;
        self.sh_pipeline = Some(ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt sh_table",
            spirv: shaders::SH_TABLE,
            bindings: &[T::STORAGE_BUFFER, T::STORAGE_BUFFER],
            push_constant_bytes: std::mem::size_of::<ShPush>() as u32,
            specialization: &[],
        })?);
        const MARCH_BINDINGS: &[vk::DescriptorType] = &[
            T::STORAGE_BUFFER,
            T::UNIFORM_TEXEL_BUFFER,
            T::UNIFORM_TEXEL_BUFFER,
            T::STORAGE_IMAGE,
            T::STORAGE_BUFFER,
        ];
        const SWEEP_BINDINGS: &[vk::DescriptorType] = &[
            T::UNIFORM_BUFFER,
            T::UNIFORM_BUFFER,
            T::UNIFORM_BUFFER,
            T::UNIFORM_TEXEL_BUFFER,
            T::STORAGE_BUFFER,
            T::STORAGE_IMAGE,
            T::STORAGE_BUFFER,
            T::UNIFORM_TEXEL_BUFFER,
        ];
        // Only the method in use is compiled.
        let spec = [k as u32];
        let sweep_spec = [k as u32, (ubo_bytes / 16) as u32, u32::from(ring_quads), 0];
        let sweep_desc = |name, spec| ComputePipelineDesc {
            name,
            spirv: match storage {
                Storage::F16 => shaders::SWEEP_RGBA16F,
                Storage::F32 => shaders::SWEEP_RGBA32F,
            },
            bindings: SWEEP_BINDINGS,
            push_constant_bytes: std::mem::size_of::<SweepPush>() as u32,
            specialization: spec,
        };
        let main_desc = match self.method {
            BakeMethod::March => ComputePipelineDesc {
                name: "furprt bake (march)",
                spirv: match storage {
                    Storage::F16 => shaders::BAKE_RGBA16F,
                    Storage::F32 => shaders::BAKE_RGBA32F,
                },
                bindings: MARCH_BINDINGS,
                push_constant_bytes: std::mem::size_of::<BakePush>() as u32,
                specialization: &spec,
            },
            BakeMethod::Sweep => sweep_desc("furprt bake (sweep)", &sweep_spec),
        };
        let mut window_spec = sweep_spec;
        window_spec[3] = 1;
        if sweep && self.batches.iter().any(|b| b.windows) {
            // The two sweep pipelines compile on two threads: a driver that compiles at
            // creation (llvmpipe: about 1.2 s of LLVM each with a cold shader cache) then takes
            // the time of one. Pipeline creation is free-threaded (no pipeline cache here).
            let window_desc = sweep_desc("furprt bake (sweep, windows)", &window_spec);
            let (main, window) = std::thread::scope(|scope| {
                let window = scope.spawn(|| ctx.create_compute_pipeline(&window_desc));
                let main = ctx.create_compute_pipeline(&main_desc);
                // A panic on the other thread is passed on as it was, not made here.
                let window = window
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                (main, window)
            });
            // Each one created is kept, so `destroy` frees it whatever the other did.
            let main = main.map(|p| self.bake_pipeline = Some(p));
            let window = window.map(|p| self.window_pipeline = Some(p));
            main?;
            window?;
        } else {
            self.bake_pipeline = Some(ctx.create_compute_pipeline(&main_desc)?);
        }

        // The march's one set, or one per sweep batch; each set of either binds at most four
        // storage buffers, one storage image, three uniform buffers and two texel buffers.
        let n_sets = if sweep { self.batches.len() as u32 } else { 1 };
        let sizes = [
            (T::STORAGE_BUFFER, 2 + 4 * n_sets),
            (T::STORAGE_IMAGE, n_sets),
            (T::UNIFORM_BUFFER, 3 * n_sets),
            (T::UNIFORM_TEXEL_BUFFER, 2 * n_sets),
        ]
        .map(|(ty, n)| vk::DescriptorPoolSize::default().ty(ty).descriptor_count(n));
        let d = &ctx.device;
        // SAFETY: valid create info for this device; destroyed in `destroy`.
        self.pool = unsafe {
            d.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1 + n_sets)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .map_err(Error::vk("vkCreateDescriptorPool"))?;
        ctx.name(self.pool, "furprt bake descriptors");
        let (Some(shp), Some(bp)) = (&self.sh_pipeline, &self.bake_pipeline) else {
            return Ok(());
        };
        let mut set_layouts = vec![shp.set_layout];
        set_layouts.extend((0..n_sets).map(|_| bp.set_layout));
        let sets = unsafe {
            d.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.pool)
                    .set_layouts(&set_layouts),
            )
        }
        .map_err(Error::vk("vkAllocateDescriptorSets"))?;
        self.sh_set = sets[0];
        self.bake_sets = sets[1..].to_vec();
        ctx.name(self.sh_set, "furprt sh_table set");
        for set in &self.bake_sets {
            ctx.name(*set, "furprt bake set");
        }

        let (Some(dirs), Some(ytab), Some(_), Some(image), Some(acc)) = (
            &self.dirs,
            &self.ytab,
            &self.density,
            &self.image,
            &self.accumulator,
        ) else {
            return Ok(());
        };
        let info = |b: &Buffer, offset: u64, range: u64| {
            [vk::DescriptorBufferInfo::default()
                .buffer(b.raw)
                .offset(offset)
                .range(range)]
        };
        let whole = |b: &Buffer| info(b, 0, vk::WHOLE_SIZE);
        // The SH pass writes the table's rows only (the sweep's buffer has a window of room
        // past them).
        let table_bytes = desc.directions.len() as u64 * k as u64 * 4;
        let (i_dirs, i_table, i_acc) = (whole(dirs), info(ytab, 0, table_bytes), whole(acc));
        let (march_view, march_table) = ([self.density_view], [self.ytab_view]);
        let i_image = [vk::DescriptorImageInfo::default()
            .image_view(image.view)
            .image_layout(vk::ImageLayout::GENERAL)];
        let write = |set: vk::DescriptorSet, binding: u32, ty: vk::DescriptorType| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(binding)
                .descriptor_type(ty)
        };
        let mut writes = vec![
            write(self.sh_set, 0, T::STORAGE_BUFFER).buffer_info(&i_dirs),
            write(self.sh_set, 1, T::STORAGE_BUFFER).buffer_info(&i_table),
        ];
        match (self.method, &self.meta, &self.pieces, &self.paths) {
            (BakeMethod::Sweep, Some(meta), Some(pieces), Some(paths)) => {
                let i_paths = whole(paths);
                // Each batch's three uniform windows.
                let windows: Vec<[[vk::DescriptorBufferInfo; 1]; 3]> = self
                    .batches
                    .iter()
                    .map(|b| {
                        [
                            info(meta, b.meta_at, ubo_bytes),
                            info(pieces, b.pieces_at, ubo_bytes),
                            info(ytab, b.table_at, ubo_bytes),
                        ]
                    })
                    .collect();
                let views = [[self.density_view], [self.paths_view]];
                for (set, w) in self.bake_sets.iter().zip(&windows) {
                    let set = *set;
                    writes.extend([
                        write(set, 0, T::UNIFORM_BUFFER).buffer_info(&w[0]),
                        write(set, 1, T::UNIFORM_BUFFER).buffer_info(&w[1]),
                        write(set, 2, T::UNIFORM_BUFFER).buffer_info(&w[2]),
                        write(set, 3, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&views[0]),
                        write(set, 4, T::STORAGE_BUFFER).buffer_info(&i_paths),
                        write(set, 5, T::STORAGE_IMAGE).image_info(&i_image),
                        write(set, 6, T::STORAGE_BUFFER).buffer_info(&i_acc),
                        write(set, 7, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&views[1]),
                    ]);
                }
                // SAFETY: every handle written is alive and owned by this bake.
                unsafe { d.update_descriptor_sets(&writes, &[]) };
                return Ok(());
            }
            (BakeMethod::Sweep, ..) => return Ok(()),
            (BakeMethod::March, ..) => {
                let Some(set) = self.bake_sets.first().copied() else {
                    return Ok(());
                };
                writes.extend([
                    write(set, 0, T::STORAGE_BUFFER).buffer_info(&i_dirs),
                    write(set, 1, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&march_table),
                    write(set, 2, T::UNIFORM_TEXEL_BUFFER).texel_buffer_view(&march_view),
                    write(set, 3, T::STORAGE_IMAGE).image_info(&i_image),
                    write(set, 4, T::STORAGE_BUFFER).buffer_info(&i_acc),
                ]);
            }
        }
        // SAFETY: every handle written is alive and owned by this bake.
        unsafe { d.update_descriptor_sets(&writes, &[]) };
        Ok(())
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
        let mut first_err = Ok(());
        // Views before their buffers.
        for v in [
            &mut self.density_view,
            &mut self.paths_view,
            &mut self.ytab_view,
        ] {
            ctx.destroy_texel_view(std::mem::replace(v, vk::BufferView::null()));
        }
        for b in [
            self.staging.take(),
            self.dirs.take(),
            self.density.take(),
            self.ytab.take(),
            self.accumulator.take(),
            self.meta.take(),
            self.pieces.take(),
            self.paths.take(),
        ]
        .into_iter()
        .flatten()
        {
            // The first error is kept; every buffer is still destroyed.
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
        match self.method {
            BakeMethod::March => self.voxels.div_ceil(self.chunk_voxels),
            BakeMethod::Sweep => self.batches.len() as u64 * self.push.dims[2] as u64,
        }
    }

    /// Ray marches (voxels × directions) chunk `i` covers: its voxels × every direction for the
    /// march, one shell × its batch's directions for the sweep (whose walks are shorter than
    /// the march's rays, so this overstates its work). The standalone bake groups chunks into
    /// submissions of at most [`MARCHES_PER_SUBMIT`] by it.
    pub fn chunk_marches(&self, i: u64) -> u64 {
        let plane = self.push.dims[0] as u64 * self.push.dims[1] as u64;
        match self.method {
            BakeMethod::March => self.march_chunk(i).1 * self.push.num_dirs as u64,
            BakeMethod::Sweep => {
                let b = (i / self.push.dims[2].max(1) as u64) as usize;
                self.batches.get(b).map_or(0, |b| plane * b.count as u64)
            }
        }
    }

    /// The march's chunk `i`: its first voxel and its voxel count (0 past the last chunk).
    fn march_chunk(&self, i: u64) -> (u64, u64) {
        let first = i.saturating_mul(self.chunk_voxels).min(self.voxels);
        (first, self.chunk_voxels.min(self.voxels - first))
    }

    /// Voxels done once chunks `0..=i` have run (for the sweep, the share of its work done,
    /// in voxels).
    pub fn voxels_after_chunk(&self, i: u64) -> u64 {
        match self.method {
            BakeMethod::March => ((i + 1) * self.chunk_voxels).min(self.voxels),
            BakeMethod::Sweep => {
                (i + 1).min(self.num_chunks()) * self.voxels / self.num_chunks().max(1)
            }
        }
    }

    fn parts(
        &self,
    ) -> Result<(
        &ComputePipeline,
        &ComputePipeline,
        &Buffer,
        &Buffer,
        &Buffer,
        &Image,
    )> {
        match (
            &self.sh_pipeline,
            &self.bake_pipeline,
            &self.dirs,
            &self.density,
            &self.ytab,
            &self.image,
        ) {
            (Some(a), Some(b), Some(d), Some(e), Some(f), Some(g)) => Ok((a, b, d, e, f, g)),
            _ => Err(destroyed()),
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
        let (shp, _, dirs, density, ytab, image) = self.parts()?;
        let staging = self.staging.as_ref().ok_or_else(destroyed)?;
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
            let table_read = match self.method {
                BakeMethod::Sweep => Access::ComputeUniformRead,
                BakeMethod::March => Access::ComputeTexelRead,
            };
            let mut uploaded = vec![
                barrier::buffer(dirs.raw, Access::TransferWrite, Access::ComputeRead),
                barrier::buffer(density.raw, Access::TransferWrite, Access::ComputeTexelRead),
            ];
            if let (Some(meta), Some(pieces)) = (&self.meta, &self.pieces) {
                let at = dir_bytes + density.size;
                d.cmd_copy_buffer(
                    cmd,
                    staging.raw,
                    meta.raw,
                    &[vk::BufferCopy::default().src_offset(at).size(meta.size)],
                );
                d.cmd_copy_buffer(
                    cmd,
                    staging.raw,
                    pieces.raw,
                    &[vk::BufferCopy::default()
                        .src_offset(at + meta.size)
                        .size(pieces.size)],
                );
                uploaded.push(barrier::buffer(
                    meta.raw,
                    Access::TransferWrite,
                    Access::ComputeUniformRead,
                ));
                uploaded.push(barrier::buffer(
                    pieces.raw,
                    Access::TransferWrite,
                    Access::ComputeUniformRead,
                ));
            }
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
                push_bytes(&push),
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
        let (_, bp, _, _, _, image) = self.parts()?;
        let acc = self.accumulator.as_ref().ok_or_else(destroyed)?;
        if i >= self.num_chunks() {
            return Err(Error::Argument {
                field: "chunk",
                value: i.to_string(),
                allowed: format!("0 ..< {}", self.num_chunks()),
            });
        }
        if self.method == BakeMethod::Sweep {
            // SAFETY: forwarded from the caller.
            return unsafe { self.record_sweep_step(ctx, cmd, i, bp, acc, image) };
        }
        let (first, count) = self.march_chunk(i);
        let d = &ctx.device;
        let n = self.push.num_dirs;
        let set = *self.bake_sets.first().ok_or_else(destroyed)?;
        unsafe {
            // Chunks write disjoint texels, but the image is one resource to the GPU: order
            // the writes (write → write) so no two dispatches race on it.
            barrier::record(
                d,
                cmd,
                &[],
                &[barrier::image(
                    image.raw,
                    Access::ComputeWrite,
                    Access::ComputeWrite,
                )],
            );
        }
        let mut first_dir = 0u32;
        while first_dir < n {
            let dir_count = self.dir_batch.min(n - first_dir);
            let mut flags = 0;
            if first_dir == 0 {
                flags |= FLAG_FIRST_BATCH;
            }
            if first_dir + dir_count == n {
                flags |= FLAG_LAST_BATCH;
            }
            let push = BakePush {
                first_voxel: first as u32,
                voxel_count: count as u32,
                first_dir,
                dir_count,
                flags,
                ..self.push
            };
            unsafe {
                if flags != FLAG_FIRST_BATCH | FLAG_LAST_BATCH {
                    // Partial sums carry from batch to batch through the accumulator.
                    barrier::record(
                        d,
                        cmd,
                        &[barrier::buffer(
                            acc.raw,
                            Access::ComputeReadWrite,
                            Access::ComputeReadWrite,
                        )],
                        &[],
                    );
                }
                bp.record_dispatch(
                    d,
                    cmd,
                    set,
                    push_bytes(&push),
                    [(count as u32).div_ceil(WORKGROUP), 1, 1],
                );
            }
            first_dir += dir_count;
        }
        Ok(())
    }

    /// One sweep dispatch: batch `i / shells`, step `i % shells` of its shell order.
    ///
    /// # Safety
    /// * As for [`GpuBake::record_chunk`], with `i` in range and the parts of this bake.
    unsafe fn record_sweep_step(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        i: u64,
        bp: &ComputePipeline,
        acc: &Buffer,
        image: &Image,
    ) -> Result<()> {
        let paths = self.paths.as_ref().ok_or_else(destroyed)?;
        let shells = self.push.dims[2];
        let (b, step) = ((i / shells as u64) as usize, (i % shells as u64) as u32);
        let batch = self.batches[b];
        let set = *self.bake_sets.get(b).ok_or_else(destroyed)?;
        let shell = if batch.up { shells - 1 - step } else { step };
        let mut flags = 0;
        if b == 0 {
            flags |= FLAG_FIRST_BATCH;
        }
        if b + 1 == self.batches.len() {
            flags |= FLAG_LAST_BATCH;
        }
        let push = SweepPush {
            dims: self.push.dims,
            shell,
            up: u32::from(batch.up),
            row_base: batch.row_base,
            dir_count: batch.count,
            pad_shells: self.pad_shells,
            absorption: self.push.absorption,
            flags,
        };
        let (plane_w, plane_h) = (self.push.dims[0] as usize, self.push.dims[1] as usize);
        let d = &ctx.device;
        unsafe {
            // Each step reads ring slots earlier steps wrote and overwrites one an earlier step
            // read; batches revisit the accumulator; the image is written shell by shell.
            let mut buffers = vec![barrier::buffer(
                paths.raw,
                Access::ComputeTexelReadStorageWrite,
                Access::ComputeTexelReadStorageWrite,
            )];
            if self.batches.len() > 1 {
                buffers.push(barrier::buffer(
                    acc.raw,
                    Access::ComputeReadWrite,
                    Access::ComputeReadWrite,
                ));
            }
            barrier::record(
                d,
                cmd,
                &buffers,
                &[barrier::image(
                    image.raw,
                    Access::ComputeWrite,
                    Access::ComputeWrite,
                )],
            );
            let invocations = sweep_invocations(plane_w, plane_h) as u32;
            let bp = if batch.windows {
                self.window_pipeline.as_ref().ok_or_else(destroyed)?
            } else {
                bp
            };
            bp.record_dispatch(
                d,
                cmd,
                set,
                push_bytes(&push),
                [invocations.div_ceil(WORKGROUP), 1, 1],
            );
        }
        Ok(())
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

    /// Copies the texture array back into a [`Transfer`], a group of whole shells at a time
    /// through one host-visible buffer of at most [`READBACK_BYTES`] (one shell's layers if
    /// those are larger), each group its own submission. The image must be in
    /// `TRANSFER_SRC_OPTIMAL` after `record_finish(…, Access::TransferRead)`.
    pub fn read_back(&self, ctx: &Context) -> Result<Transfer> {
        let image = self.image.as_ref().ok_or_else(destroyed)?;
        let (w, h) = (image.width as usize, image.height as usize);
        let k = sh::num_coeffs(self.bands);
        let lps = layers_per_shell(k);
        let shells = image.layers as usize / lps;
        let f16 = image.format == conv::transfer_format(Storage::F16);
        let texel = if f16 { 8 } else { 16 };
        let shell_bytes = (w * h * lps * texel) as u64;
        let group = (READBACK_BYTES / shell_bytes.max(1)).clamp(1, shells.max(1) as u64) as usize;
        let readback = ctx.create_buffer(&BufferDesc {
            name: "furprt bake readback",
            size: group as u64 * shell_bytes,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?;
        let mut t = Transfer {
            width: w,
            height: h,
            shells,
            bands: self.bands,
            data: vec![0.0f64; w * h * shells * k],
        };
        let mut copy_group = |first: usize| -> Result<()> {
            let count = group.min(shells - first);
            ctx.submit_and_wait("furprt bake readback", |cmd| {
                let mut region = image.whole_copy();
                region.image_subresource.base_array_layer = (first * lps) as u32;
                region.image_subresource.layer_count = (count * lps) as u32;
                // SAFETY: both objects are alive; the image is in TRANSFER_SRC_OPTIMAL by
                // contract, and the region's layers fit the buffer (`group` shells at most).
                unsafe {
                    crate::gpu::memory::record_image_to_host(
                        &ctx.device,
                        cmd,
                        image,
                        region,
                        &readback,
                    )
                };
                Ok(())
            })?;
            let plane = w * h;
            let out = &mut t.data[first * plane * k..(first + count) * plane * k];
            unpack_shells(readback.read()?, plane, k, f16, out);
            Ok(())
        };
        let copied = (0..shells).step_by(group).try_for_each(&mut copy_group);
        let freed = ctx.destroy_buffer(readback);
        copied?;
        freed?;
        Ok(t)
    }

    /// Destroys every resource this bake created (once the GPU is done with them).
    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        // The first error is kept; everything is still destroyed.
        let mut first_err = self.release_working(ctx);
        if let Some(i) = self.image.take() {
            first_err = first_err.and(ctx.destroy_image(i));
        }
        for p in [
            self.sh_pipeline.take(),
            self.bake_pipeline.take(),
            self.window_pipeline.take(),
        ]
        .into_iter()
        .flatten()
        {
            ctx.destroy_compute_pipeline(p);
        }
        if self.pool != vk::DescriptorPool::null() {
            // SAFETY: created by this bake; destroying the pool frees its sets.
            unsafe { ctx.device.destroy_descriptor_pool(self.pool, None) };
            self.pool = vk::DescriptorPool::null();
        }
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

/// Runs `sh_table.comp` alone: `w·Y_i(d)` for each `(d, w)`, as the GPU computes it (row `j`
/// holds direction `j`'s `bands²` values). This is how the tests hold the GLSL basis against
/// the Rust one.
pub fn eval_sh_table(ctx: &Context, dirs: &[(glam::DVec3, f64)], bands: usize) -> Result<Vec<f32>> {
    if bands == 0 || bands > shaders::MAX_BANDS || dirs.is_empty() {
        return Err(Error::Argument {
            field: "bands / directions",
            value: format!("{bands} bands, {} directions", dirs.len()),
            allowed: format!(
                "1 ..= {} bands and at least one direction",
                shaders::MAX_BANDS
            ),
        });
    }
    let k = sh::num_coeffs(bands);
    let input = ctx.create_upload(
        "furprt sh test directions",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &pack_directions(dirs.iter().copied()),
    )?;
    let mut created: Vec<Buffer> = vec![];
    let result = (|| {
        let output = ctx.create_buffer(&BufferDesc {
            name: "furprt sh test table",
            size: (dirs.len() * k * 4) as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuToCpu,
        })?;
        created.push(output);
        let output = &created[0];
        use vk::DescriptorType as T;
        let p = ctx.create_compute_pipeline(&ComputePipelineDesc {
            name: "furprt sh_table (test)",
            spirv: shaders::SH_TABLE,
            bindings: &[T::STORAGE_BUFFER, T::STORAGE_BUFFER],
            push_constant_bytes: std::mem::size_of::<ShPush>() as u32,
            specialization: &[],
        })?;
        let d = &ctx.device;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(T::STORAGE_BUFFER)
            .descriptor_count(2)];
        // SAFETY: valid create infos; everything is destroyed before returning.
        let pool = match unsafe {
            d.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1)
                    .pool_sizes(&sizes),
                None,
            )
        } {
            Ok(pool) => pool,
            Err(e) => {
                ctx.destroy_compute_pipeline(p);
                return Err(Error::vk("vkCreateDescriptorPool")(e));
            }
        };
        ctx.name(pool, "furprt sh test descriptors");
        let run = (|| {
            let layouts = [p.set_layout];
            let set = unsafe {
                d.allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(pool)
                        .set_layouts(&layouts),
                )
            }
            .map_err(Error::vk("vkAllocateDescriptorSets"))?[0];
            ctx.name(set, "furprt sh test set");
            let bi = |b: &Buffer| {
                [vk::DescriptorBufferInfo::default()
                    .buffer(b.raw)
                    .range(vk::WHOLE_SIZE)]
            };
            let (i0, i1) = (bi(&input), bi(output));
            let writes = [
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(0)
                    .descriptor_type(T::STORAGE_BUFFER)
                    .buffer_info(&i0),
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(1)
                    .descriptor_type(T::STORAGE_BUFFER)
                    .buffer_info(&i1),
            ];
            unsafe { d.update_descriptor_sets(&writes, &[]) };
            ctx.submit_and_wait("furprt sh test", |cmd| {
                let push = ShPush {
                    num_dirs: dirs.len() as u32,
                    bands: bands as i32,
                };
                // SAFETY: fresh command buffer; all bound objects are alive until the wait ends.
                unsafe {
                    p.record_dispatch(
                        d,
                        cmd,
                        set,
                        push_bytes(&push),
                        [(dirs.len() as u32).div_ceil(WORKGROUP), 1, 1],
                    );
                    barrier::record(
                        d,
                        cmd,
                        &[barrier::buffer(
                            output.raw,
                            Access::ComputeWrite,
                            Access::HostRead,
                        )],
                        &[],
                    );
                }
                Ok(())
            })?;
            let raw = output.read()?;
            Ok(raw
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        })();
        unsafe { d.destroy_descriptor_pool(pool, None) };
        ctx.destroy_compute_pipeline(p);
        run
    })();
    let mut freed = ctx.destroy_buffer(input);
    for b in created {
        freed = freed.and(ctx.destroy_buffer(b));
    }
    let v = result?;
    freed?;
    Ok(v)
}
