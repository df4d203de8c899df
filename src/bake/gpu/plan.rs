//! The host-side plan of a sweep bake: its direction headers, pattern pieces and batches,
//! packed as `bake_sweep.comp` reads them, with every limit they touch checked first.

use super::abi::{META_BYTES, PIECE_BYTES, SWEEP_TEXELS, WORKGROUP};
use crate::bake::desc::BakeDesc;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::Context;
use crate::sh;

/// Invocations of one sweep dispatch: one per quad of texels, `ceil(W/4)` per row.
pub(super) fn sweep_invocations(width: usize, height: usize) -> u64 {
    (width as u64).div_ceil(SWEEP_TEXELS) * height as u64
}
/// The most bytes the sweep's rings (finished transmittances or optical depths) may take.
const MAX_PATH_BYTES: u64 = 64 << 20;
/// The rings one batch should take, at least: a batch closes before its rings pass this or
/// half the f32 accumulator, whichever is larger (a single direction may exceed it, up to
/// [`MAX_PATH_BYTES`]). Smaller batches keep the bake's peak memory near its own data, for the
/// price of more dispatches and accumulator round trips; the batching changes no bit of the
/// transfer (docs/performance.md, "Memory").
const RING_TARGET_BYTES: u64 = 8 << 20;
/// Ring slots one batch may address (the direction header's 16-bit field).
const MAX_RING_SLOTS: u64 = (1 << 16) - 1;
/// The largest uniform-buffer window the sweep binds per batch (its headers, pieces and SH
/// rows each fit one; a smaller `maxUniformBufferRange` makes the windows and batches smaller).
const MAX_UBO_BYTES: u64 = 64 << 10;

/// One run of the sweep over every shell for a subset of the directions.
#[derive(Clone, Copy, Debug)]
pub(super) struct SweepBatch {
    pub(super) count: u32,
    /// Shells top down (directions going up) or bottom up (toward a transparent skin).
    pub(super) up: bool,
    /// Its directions have truncation windows (`sweep::Window`): their rings hold optical
    /// depths, and they run on the pipeline specialized with `WINDOWS`. A batch holds only
    /// directions with windows or only directions without.
    pub(super) windows: bool,
    /// Ring slots (planes of optical depth) its directions use: one more than the stride, or
    /// than the truncation window's shells, each.
    pub(super) slots: u32,
    /// Pattern pieces of its directions.
    pub(super) pieces: u32,
    /// Byte offsets of its uniform-buffer windows: its headers and pieces start sections of
    /// their own (aligned); the SH table's window starts at its first row aligned down, and
    /// the row lies `row_base` floats into it.
    pub(super) meta_at: u64,
    pub(super) pieces_at: u64,
    pub(super) table_at: u64,
    pub(super) row_base: u32,
}

/// The host-side plan of a sweep bake: what is uploaded and how it is dispatched.
pub(super) struct SweepPlan {
    /// Direction indices in header order, then the blocked ones: the order the directions are
    /// uploaded in, so SH-table row j belongs to header j.
    pub(super) order: Vec<usize>,
    pub(super) meta: Vec<u8>,
    pub(super) pieces: Vec<u8>,
    pub(super) batches: Vec<SweepBatch>,
    /// Zero shells the tiled density carries below and above the volume (one: the shader ends
    /// each walk at the exit face, and the zero shell keeps the second `vec4` fetch of a quad
    /// in the outermost shell inside the buffer).
    pub(super) pad_shells: u32,
    /// Bytes of one uniform-buffer window (a multiple of 16; `UBO_VEC4S` in the shader). The
    /// header and piece buffers, and the SH table, carry one window past their data so every
    /// batch's window lies inside them.
    pub(super) ubo_bytes: u64,
    /// The width is a multiple of 4, so the rings are read and written a quad at a time
    /// (`RING_QUADS` in the shader): each ring row then carries 4 floats of apron.
    pub(super) ring_quads: bool,
    /// Floats in one ring plane: `(W + 4)·H` with quads, else `W·H`.
    pub(super) ring_plane: u64,
}

/// Floats in one row of the sweep's tiled density: the row twice, rounded up to a whole
/// `vec4` (`bake_sweep.comp` computes the same), so every quad of texels starts aligned.
pub(super) fn tiled_row(width: usize) -> usize {
    (2 * width).next_multiple_of(4)
}

impl SweepPlan {
    /// Bytes of the tiled density: each shell as 2H rows of [`tiled_row`] floats, with the
    /// zero shells.
    pub(super) fn density_bytes(&self, vol: &DensityVolume) -> u64 {
        (vol.shells as u64 + 2 * self.pad_shells as u64)
            * (tiled_row(vol.width) * 2 * vol.height) as u64
            * 4
    }

    /// Ring slots of the largest batch (at least 1): sizes `paths`.
    pub(super) fn max_slots(&self) -> u64 {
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
pub(super) fn plan_sweep(ctx: &Context, vol: &DensityVolume, desc: &BakeDesc) -> Result<SweepPlan> {
    use crate::bake::check::check_patterns;
    use crate::bake::sweep::{Lattice, Pattern};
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
