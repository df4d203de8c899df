//! What both shell renderers (the patch's and the mesh's) create alike: the density array
//! they take alpha from, its staging buffer, and one uniform buffer per frame in flight.

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::gpu::memory::{Buffer, BufferDesc, Image, ImageDesc};
use crate::gpu::Context;
use crate::scene::RenderMode;

/// The error of a call on a renderer (`what`) after its `destroy`.
pub(super) fn destroyed(what: &'static str) -> Error {
    Error::Argument {
        field: what,
        value: "destroyed".into(),
        allowed: "a renderer whose resources are alive".into(),
    }
}

/// Uniform slots, one per frame in flight.
pub const FRAMES_IN_FLIGHT: usize = 3;

/// Refuses a frame in `mode` from a renderer that built only the modes marked in `built`
/// (indexed by [`RenderMode::index`]); `field` and `desc` name the frame's and the creation
/// description's fields.
pub(super) fn check_mode(
    (field, desc): (&'static str, &str),
    built: &[bool; 3],
    mode: RenderMode,
) -> Result<()> {
    if built[mode.index()] {
        return Ok(());
    }
    let names: Vec<String> = RenderMode::ALL
        .iter()
        .filter(|m| built[m.index()])
        .map(|m| format!("{m:?}").to_lowercase())
        .collect();
    Err(Error::Argument {
        field,
        value: format!("{mode:?}").to_lowercase(),
        allowed: format!(
            "a mode the renderer was built with ({desc}): {}",
            names.join(", ")
        ),
    })
}

/// Refuses a level of detail (`field`) above the `built` levels (`desc` names the creation
/// field).
pub(super) fn check_lod((field, desc): (&'static str, &str), built: u32, level: u32) -> Result<()> {
    if level > built {
        return Err(Error::Argument {
            field,
            value: level.to_string(),
            allowed: format!("0 ..= {built} (the levels the renderer was built with, {desc})"),
        });
    }
    Ok(())
}

/// Refuses a renderer description's `lod_levels` (`field`) above [`super::lod::MAX_LEVELS`].
pub(super) fn check_lod_levels(field: &'static str, levels: u32) -> Result<()> {
    if levels > super::lod::MAX_LEVELS {
        return Err(Error::Argument {
            field,
            value: levels.to_string(),
            allowed: format!("0 ..= {}", super::lod::MAX_LEVELS),
        });
    }
    Ok(())
}

/// Refuses a frame's highlight on a renderer built without tangents.
pub(super) fn check_specular(field: &'static str, built: bool, asked: bool) -> Result<()> {
    if asked && !built {
        return Err(Error::Argument {
            field,
            value: "a highlight".into(),
            allowed: "None: the renderer was built without tangents (its desc's `tangents`)".into(),
        });
    }
    Ok(())
}

/// Refuses fins (`fields.0`, their fade) in a frame of a renderer built without them (its
/// desc's `fields.1`) or with a fade outside `0 ..= 1`.
pub(super) fn check_fins(
    (field, desc_field): (&'static str, &'static str),
    built: bool,
    fade: Option<f32>,
) -> Result<()> {
    let Some(fade) = fade else {
        return Ok(());
    };
    if !built {
        return Err(Error::Argument {
            field,
            value: format!("Some({fade})"),
            allowed: format!("None: the renderer was built without fins ({desc_field})"),
        });
    }
    if !(fade.is_finite() && (0.0..=1.0).contains(&fade)) {
        return Err(Error::Argument {
            field,
            value: fade.to_string(),
            allowed: "a fade in 0 ..= 1 (of |eye · N|)".into(),
        });
    }
    Ok(())
}

/// Refuses a uniform slot (`field`) outside `0..FRAMES_IN_FLIGHT`.
pub(super) fn check_slot(field: &'static str, slot: usize) -> Result<()> {
    if slot >= FRAMES_IN_FLIGHT {
        return Err(Error::Argument {
            field,
            value: slot.to_string(),
            allowed: format!("0 ..= {}", FRAMES_IN_FLIGHT - 1),
        });
    }
    Ok(())
}

/// Refuses an array of more `layers` than the device's `maxImageArrayLayers`; `field` names
/// what sets the count, `what` the array.
pub(super) fn check_array_layers(
    ctx: &Context,
    field: &str,
    what: &str,
    layers: u32,
) -> Result<()> {
    let max = ctx.limits().max_image_array_layers;
    if layers > max {
        return Err(Error::DeviceLimit {
            field: field.into(),
            what: what.into(),
            needed: layers as u64,
            limit: "maxImageArrayLayers",
            max: max as u64,
        });
    }
    Ok(())
}

/// Layer-major `f32` values of `components` per texel as `f16` bytes, with the whole mip
/// chain when `mips` ([`crate::fur::prefilter::MipChain`], each component filtered alone),
/// else level 0 alone; and the level count.
pub(super) fn level_bytes(
    [w, h, layers]: [usize; 3],
    components: usize,
    texels: impl Fn(usize) -> f64,
    mips: bool,
) -> (u32, Vec<u8>) {
    let n = w * h * layers;
    let f16 = |v: f64| half::f16::from_f64(v).to_le_bytes();
    if !mips {
        let bytes = (0..n * components).flat_map(|i| f16(texels(i))).collect();
        return (1, bytes);
    }
    let chains: Vec<_> = (0..components)
        .map(|c| {
            let data = (0..n).map(|i| texels(i * components + c)).collect();
            crate::fur::prefilter::MipChain::new(w, h, layers, data)
        })
        .collect();
    let mut bytes = vec![];
    for level in 0..chains[0].levels.len() {
        let per: Vec<&[f64]> = chains.iter().map(|c| &c.levels[level].data[..]).collect();
        for i in 0..per[0].len() {
            for c in &per {
                bytes.extend(f16(c[i]));
            }
        }
    }
    (chains[0].levels.len() as u32, bytes)
}

/// The density as `R16F`, one layer per shell, then the combined opacities of levels of
/// detail `1 ..= lod_levels` ([`super::lod`]), with a mip chain when `mips` (plain means),
/// and the staging buffer it is copied from (`record_levels_to_image` at upload, 2-byte
/// texels; free the staging buffer with the renderer).
pub(super) fn density_array(
    ctx: &Context,
    vol: &DensityVolume,
    lod_levels: u32,
    mips: bool,
    name: &str,
) -> Result<(Buffer, Image)> {
    let shells = vol.shells as u32;
    let layers = super::lod::layers(lod_levels, shells);
    let field = "volume.shells and the levels of detail";
    check_array_layers(ctx, field, "density array layers", layers)?;
    let mut data: Vec<f32> = vol.data.clone();
    for level in 1..=lod_levels {
        data.extend(super::lod::group_opacity(vol, level));
    }
    let dims = [vol.width, vol.height, layers as usize];
    let (levels, bytes) = level_bytes(dims, 1, |i| data[i] as f64, mips);
    let size = [vol.width as u32, vol.height as u32, layers];
    staged_array(ctx, name, (size, levels), vk::Format::R16_SFLOAT, &bytes)
}

/// The prefiltered shells' arrays (docs/filtering.md, "The prefiltered shells"), in the
/// density array's layer layout: drawn shell `j` at level of detail `l` (shell `s` at level 0)
/// spans the shells `[a, b)` ([`super::lod::group_range`]), with opacity `α` (its density or
/// its group's combined opacity) and the cumulative transmittance `T_a`, `T_b` below and above
/// it (`T_s = Π_{k ≥ s} (1 − α_k)` of the bilinear look's texel means,
/// `fur::prefilter::bilinear_transmittance`).
pub(super) struct PrefilterArrays {
    /// `RGBA16F` with the whole mip chain, `(A, T_b, ᾱ, Y)`: level 0 the shell alone,
    /// `(α, 1, α, 1 − α)`; levels 1 and above `(T̄_b − T̄_a, T̄_b, ᾱ, 0)`, the light the
    /// footprint's column absorbs there, its transmittance above and its plain mean opacity.
    /// A shell's alpha is `A / T_b` and its light's weight `A + Y`: at level 0 the unfiltered
    /// alpha and weight 1, above the prefiltered ones. And its staging buffer (8-byte texels).
    pub(super) pairs: (Image, Buffer),
    /// `RG16F`, level 0 alone: `(T_a, T_b)` per texel, what levels 1 and above are filtered
    /// from (the relighting and the transfer's premultiplication read it). And its staging.
    pub(super) level0: (Image, Buffer),
}

impl PrefilterArrays {
    pub(super) fn new(
        ctx: &Context,
        vol: &DensityVolume,
        lod_levels: u32,
    ) -> Result<PrefilterArrays> {
        let shells = vol.shells as u32;
        let layers = super::lod::layers(lod_levels, shells);
        let field = "volume.shells and the levels of detail";
        check_array_layers(ctx, field, "transmittance array layers", layers)?;
        let alpha: Vec<f64> = vol.data.iter().map(|a| *a as f64).collect();
        // The magnified look's texel means (4 × 4 points a texel).
        let dims = [vol.width, vol.height, vol.shells];
        let t = crate::fur::prefilter::bilinear_transmittance(&alpha, dims, 4);
        // Per layer, its opacity and the shells it spans.
        let mut opacity: Vec<f64> = alpha;
        let mut spans: Vec<(u32, u32)> = (0..shells).map(|s| (s, s + 1)).collect();
        for level in 1..=lod_levels {
            opacity.extend(
                super::lod::group_opacity(vol, level)
                    .iter()
                    .map(|a| *a as f64),
            );
            spans.extend(
                (0..super::lod::shells_at(level, shells))
                    .map(|j| super::lod::group_range(level, j, shells)),
            );
        }
        let (w, h) = (vol.width, vol.height);
        // The filter is linear and per layer, so the chain of the S + 1 transmittance planes
        // serves every layer's pair (a layer's T_a and T_b are two of its planes); level 0 is
        // the planes themselves.
        let ct = crate::fur::prefilter::MipChain::new(w, h, vol.shells + 1, t);
        let co = crate::fur::prefilter::MipChain::new(w, h, layers as usize, opacity);
        // Level `k`'s (T_a, T_b) per texel of every layer, in the arrays' layer order.
        let spans = &spans;
        let pairs = |k: usize| {
            let (t, texels) = (&ct.levels[k].data, ct.levels[k].width * ct.levels[k].height);
            (0..layers as usize * texels).map(move |i| {
                let (a, b) = spans[i / texels];
                let at = |plane: u32| t[plane as usize * texels + i % texels];
                (at(a), at(b))
            })
        };
        let f16 = |v: f64| half::f16::from_f64(v).to_le_bytes();
        let level0: Vec<u8> = pairs(0)
            .flat_map(|(a, b)| [f16(a), f16(b)])
            .flatten()
            .collect();
        let mut bytes: Vec<u8> = co.levels[0]
            .data
            .iter()
            .flat_map(|o| [f16(*o), f16(1.0), f16(*o), f16(1.0 - o)])
            .flatten()
            .collect();
        for k in 1..ct.levels.len() {
            for ((ta, tb), o) in pairs(k).zip(&co.levels[k].data) {
                let absorbed = (tb - ta).max(0.0);
                bytes.extend([f16(absorbed), f16(tb), f16(*o), f16(0.0)].concat());
            }
        }
        let size = [w as u32, h as u32, layers];
        let levels = ct.levels.len() as u32;
        let rgba = vk::Format::R16G16B16A16_SFLOAT;
        let (staging, image) = staged_array(
            ctx,
            "furprt transmittance pairs",
            (size, levels),
            rgba,
            &bytes,
        )?;
        let rg = vk::Format::R16G16_SFLOAT;
        match staged_array(ctx, "furprt transmittance level 0", (size, 1), rg, &level0) {
            Ok((s0, i0)) => Ok(PrefilterArrays {
                pairs: (image, staging),
                level0: (i0, s0),
            }),
            Err(e) => {
                let _ = ctx.destroy_image(image);
                let _ = ctx.destroy_buffer(staging);
                Err(e)
            }
        }
    }

    /// Records both uploads and the barriers to shader reads (compute and fragment).
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; the arrays outlive it.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        use crate::gpu::barrier::{self, Access};
        use crate::gpu::memory::record_levels_to_image;
        let sampled =
            |i: &Image| barrier::image(i.raw, Access::TransferWrite, Access::ShaderSampled);
        // SAFETY: the caller's contract.
        unsafe {
            record_levels_to_image(d, cmd, &self.pairs.1, &self.pairs.0, 8);
            record_levels_to_image(d, cmd, &self.level0.1, &self.level0.0, 4);
            barrier::record(
                d,
                cmd,
                &[],
                &[sampled(&self.pairs.0), sampled(&self.level0.0)],
            );
        }
    }

    pub(super) fn destroy(self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        for (i, b) in [self.pairs, self.level0] {
            r = r.and(ctx.destroy_image(i)).and(ctx.destroy_buffer(b));
        }
        r
    }
}

/// A sampled `width × height × layers` array of `format` with `levels` mip levels and the
/// staging buffer holding its `bytes` (every level, copied at upload); on failure nothing is
/// left.
pub(super) fn staged_array(
    ctx: &Context,
    name: &str,
    ([width, height, layers], levels): ([u32; 3], u32),
    format: vk::Format,
    bytes: &[u8],
) -> Result<(Buffer, Image)> {
    let staging = ctx.create_upload(
        &format!("{name} staging"),
        vk::BufferUsageFlags::TRANSFER_SRC,
        bytes,
    )?;
    let image = ctx.create_image(&ImageDesc {
        name,
        width,
        height,
        layers,
        levels,
        format,
        usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        aspect: vk::ImageAspectFlags::COLOR,
        samples: vk::SampleCountFlags::TYPE_1,
    });
    match image {
        Ok(i) => Ok((staging, i)),
        Err(e) => {
            let _ = ctx.destroy_buffer(staging);
            Err(e)
        }
    }
}

/// An optional per-voxel array beside the density (the tint, `fur::tint`, as `RG16F`; the hair
/// tangents, `fur::tangent`, as `RGBA16F`), one layer per shell, and its staging buffer;
/// without one, a 1×1×1 array holding the neutral texel (every binding of a set is written:
/// `Quirks`; the shaders then skip it by a specialization constant).
pub(super) struct VoxelArray {
    pub(super) image: Option<Image>,
    staging: Option<Buffer>,
    /// Data was given (the shaders' `TINT` or `SPECULAR` constant).
    pub(super) on: bool,
    /// Bytes of a texel (the upload's layout).
    texel_bytes: u64,
}

impl VoxelArray {
    /// `RG16F` `(value, angle)`; neutral `(1, 0)`.
    /// With `mips`, a mip chain of plain means.
    pub(super) fn tint(
        ctx: &Context,
        tint: Option<&crate::fur::TintVolume>,
        mips: bool,
        name: &str,
    ) -> Result<VoxelArray> {
        let data = tint.map(|t| ([t.width, t.height, t.shells], t.data.as_flattened()));
        Self::new(
            ctx,
            name,
            (vk::Format::R16G16_SFLOAT, 2),
            data,
            &[1.0, 0.0],
            mips,
        )
    }

    /// `RGBA16F` `(t_x, t_y, t_z, 0)`; neutral the normal.
    /// With `mips`, a mip chain of plain means (the highlight normalises the filtered
    /// tangent).
    pub(super) fn tangents(
        ctx: &Context,
        tangents: Option<&crate::fur::TangentVolume>,
        mips: bool,
        name: &str,
    ) -> Result<VoxelArray> {
        let padded: Option<Vec<f32>> = tangents.map(|t| {
            t.data
                .iter()
                .flat_map(|v| [v[0], v[1], v[2], 0.0])
                .collect()
        });
        let data = tangents
            .zip(padded.as_deref())
            .map(|(t, p)| ([t.width, t.height, t.shells], p));
        let neutral = [0.0, 0.0, 1.0, 0.0];
        let format = (vk::Format::R16G16B16A16_SFLOAT, 4);
        Self::new(ctx, name, format, data, &neutral, mips)
    }

    /// `components` f32 per texel of `data` (size, texels), or the one `neutral` texel; with
    /// `mips` (and data) its mip chain.
    fn new(
        ctx: &Context,
        name: &str,
        (format, components): (vk::Format, usize),
        data: Option<([usize; 3], &[f32])>,
        neutral: &[f32],
        mips: bool,
    ) -> Result<VoxelArray> {
        let ([w, h, layers], texels) = data.unwrap_or(([1, 1, 1], neutral));
        debug_assert_eq!(texels.len(), w * h * layers * components);
        check_array_layers(ctx, "volume.shells", "voxel array layers", layers as u32)?;
        let mips = mips && data.is_some();
        let (levels, bytes) = level_bytes([w, h, layers], components, |i| texels[i] as f64, mips);
        let size = [w as u32, h as u32, layers as u32];
        let (staging, image) = staged_array(ctx, name, (size, levels), format, &bytes)?;
        Ok(VoxelArray {
            image: Some(image),
            staging: Some(staging),
            on: data.is_some(),
            texel_bytes: 2 * components as u64,
        })
    }

    pub(super) fn image(&self) -> Option<&Image> {
        self.image.as_ref()
    }

    pub(super) fn view(&self) -> vk::ImageView {
        self.image
            .as_ref()
            .map_or(vk::ImageView::null(), |i| i.view)
    }

    /// Records the copy and the barrier to fragment-shader reads.
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; the array outlives it.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        if let (Some(i), Some(s)) = (&self.image, &self.staging) {
            // SAFETY: the caller's contract.
            unsafe {
                crate::gpu::memory::record_levels_to_image(d, cmd, s, i, self.texel_bytes);
                crate::gpu::barrier::record(
                    d,
                    cmd,
                    &[],
                    &[crate::gpu::barrier::image(
                        i.raw,
                        crate::gpu::barrier::Access::TransferWrite,
                        crate::gpu::barrier::Access::FragmentSampled,
                    )],
                );
            }
        }
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        if let Some(i) = self.image.take() {
            r = r.and(ctx.destroy_image(i));
        }
        if let Some(b) = self.staging.take() {
            r = r.and(ctx.destroy_buffer(b));
        }
        r
    }
}

/// One host-visible buffer of `bytes` and `usage` per frame in flight (a frame's uniforms, its
/// cluster projections), pushed onto `out` as each is made (so the caller frees those made
/// before a failure).
pub(super) fn frame_buffers(
    ctx: &Context,
    (name, bytes): (&str, u64),
    usage: vk::BufferUsageFlags,
    out: &mut Vec<Buffer>,
) -> Result<()> {
    for i in 0..FRAMES_IN_FLIGHT {
        out.push(ctx.create_buffer(&BufferDesc {
            name: &format!("{name} {i}"),
            size: bytes,
            usage,
            location: MemoryLocation::CpuToGpu,
        })?);
    }
    Ok(())
}
