//! What a bake needs of the device, checked before anything is allocated, and the one sizing
//! of every buffer ([`BakeSizes`]) that both the memory check and the allocations use.

use ash::vk;

use super::abi::WORKGROUP;
use super::plan::SweepPlan;
use super::MARCHES_PER_SUBMIT;
use crate::bake::desc::BakeDesc;
use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::{shaders, Context};
use crate::scene::BakeMethod;
use crate::sh;
use crate::transfer::TransferLayout;

/// An upper bound on the voxel steps of one ray of `desc` in `vol` (the march loop's count).
pub(super) fn max_steps_per_ray(vol: &DensityVolume, desc: &BakeDesc) -> u64 {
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
pub(super) fn direction_batch(ctx: &Context, vol: &DensityVolume, desc: &BakeDesc) -> Option<u32> {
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
pub(super) fn check_limits(
    ctx: &Context,
    vol: &DensityVolume,
    desc: &BakeDesc,
    layout: &TransferLayout,
) -> Result<()> {
    let lim = ctx.limits();
    let k = sh::num_coeffs(desc.bands);
    let n = desc.directions.len() as u64;
    let voxels = vol.voxels() as u64;
    let layers = layout.layers() as u64;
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

    let format = layout.format();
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
pub(super) fn chunk_voxels(voxels: u64, dirs: u64) -> u64 {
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
    /// freed by [`GpuBake::release_staging`](super::GpuBake::release_staging)).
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
    pub(super) fn new(
        vol: &DensityVolume,
        desc: &BakeDesc,
        layout: &TransferLayout,
        plan: Option<&SweepPlan>,
        dir_batch: u32,
    ) -> BakeSizes {
        let k = sh::num_coeffs(desc.bands) as u64;
        let n = desc.directions.len() as u64;
        let voxels = vol.voxels() as u64;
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
            image: layout.image_bytes(),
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
pub(super) fn check_memory(ctx: &Context, sizes: &BakeSizes) -> Result<()> {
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
