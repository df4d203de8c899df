//! Maps over a mesh's UV chart: fur length, density and colour.
//!
//! * **Length** `L` (red channel, 0..1) scales the fur height at each vertex, and the fur is
//!   compressed, not cut: each shell's optical depth scales with it, `α → 1 − (1 − α)^L`
//!   (Beer–Lambert over the shorter path), so `L = 0` is bare skin and `L = 1` the fur as baked.
//! * **Density** `D` (red channel, 0..1) scales alpha.
//! * **Colour** (RGB, sRGB-encoded as image files are) multiplies the fur's albedo.
//!
//! * **The fur mask** (one factor per vertex, [`super::MeshRendererDesc::fur_mask`]) scales
//!   alpha as the density map does; the vertex shaders read it (`shaders/include/mask.glsl`)
//!   only when the MASK specialization constant is on.
//!
//! A missing map is a 1×1 white texture: every factor is then exactly 1 and the image is the
//! image without maps, bit for bit (the shaders skip the power at `L = 1`). The light stays the
//! baked volume's: maps change what is drawn, not the transfer.

use std::borrow::Cow;

use ash::vk;

use crate::error::Result;
use crate::gpu::barrier::Access;
use crate::gpu::memory::{Buffer, Image};
use crate::gpu::Context;

/// The maps a renderer is built with; `None`: none (a 1×1 white texture).
#[derive(Clone, Copy, Debug, Default)]
pub struct SurfaceMaps<'a> {
    pub length: Option<&'a image::GrayImage>,
    pub density: Option<&'a image::GrayImage>,
    pub colour: Option<&'a image::RgbImage>,
}

/// The three maps on the GPU and their staging buffers, and the fur mask.
pub(super) struct MapImages {
    images: Vec<Image>,
    staging: Vec<Buffer>,
    /// The per-vertex fur mask (`[1.0]` without one, so the binding is written).
    pub(super) mask: Option<Buffer>,
}

impl MapImages {
    /// With `mips`, each map larger than a texel gets its whole mip chain, blitted at upload
    /// (plain means; the colour map's in linear light, as sRGB blits filter).
    pub(super) fn new(
        ctx: &Context,
        maps: &SurfaceMaps<'_>,
        fur_mask: Option<&[f32]>,
        mips: bool,
    ) -> Result<MapImages> {
        let mut out = MapImages {
            images: vec![],
            staging: vec![],
            mask: None,
        };
        fn grey(m: Option<&image::GrayImage>) -> (u32, u32, Cow<'_, [u8]>) {
            match m {
                Some(i) => (i.width(), i.height(), Cow::Borrowed(i.as_raw().as_slice())),
                None => (1, 1, Cow::Owned(vec![255])),
            }
        }
        let colour = match maps.colour {
            Some(i) => {
                let rgba = image::DynamicImage::ImageRgb8(i.clone()).to_rgba8();
                (rgba.width(), rgba.height(), Cow::Owned(rgba.into_raw()))
            }
            None => (1, 1, Cow::Owned(vec![255; 4])),
        };
        let made = (|| -> Result<()> {
            for (name, format, (w, h, texels)) in [
                (
                    "furprt mesh length map",
                    vk::Format::R8_UNORM,
                    grey(maps.length),
                ),
                (
                    "furprt mesh density map",
                    vk::Format::R8_UNORM,
                    grey(maps.density),
                ),
                ("furprt mesh colour map", vk::Format::R8G8B8A8_SRGB, colour),
            ] {
                let levels = if mips && w * h > 1 {
                    ctx.check_mip_format("MeshRendererDesc::maps (a filtered map)", format)?;
                    crate::gpu::memory::full_levels(w, h)
                } else {
                    1
                };
                let staging = ctx.create_upload(
                    &format!("{name} staging"),
                    vk::BufferUsageFlags::TRANSFER_SRC,
                    &texels,
                )?;
                out.staging.push(staging);
                out.images
                    .push(ctx.create_image(&crate::gpu::memory::ImageDesc {
                        name,
                        width: w,
                        height: h,
                        layers: 1,
                        levels,
                        format,
                        usage: vk::ImageUsageFlags::SAMPLED
                            | vk::ImageUsageFlags::TRANSFER_DST
                            | vk::ImageUsageFlags::TRANSFER_SRC,
                        aspect: vk::ImageAspectFlags::COLOR,
                        samples: vk::SampleCountFlags::TYPE_1,
                    })?);
            }
            out.mask = Some(ctx.create_upload(
                "furprt mesh fur mask",
                vk::BufferUsageFlags::STORAGE_BUFFER,
                bytemuck::cast_slice(fur_mask.unwrap_or(&[1.0])),
            )?);
            Ok(())
        })();
        match made {
            Ok(()) => Ok(out),
            Err(e) => {
                let _ = out.destroy(ctx);
                Err(e)
            }
        }
    }

    /// The views: length, density, colour.
    pub(super) fn views(&self) -> Vec<vk::ImageView> {
        self.images.iter().map(|i| i.view).collect()
    }

    /// Records the copies from staging (level 0), the mip chains and the barriers to shader
    /// reads.
    ///
    /// # Safety
    /// * `cmd` is recording, outside a rendering; the images and buffers outlive it.
    pub(super) unsafe fn record_upload(&self, d: &ash::Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract.
        unsafe {
            for (s, i) in self.staging.iter().zip(&self.images) {
                crate::gpu::memory::record_buffer_to_image(d, cmd, s, i);
                let written = (Access::TransferWrite, Access::Nothing);
                crate::gpu::memory::record_mip_chain(d, cmd, i, written, Access::AnyShaderSampled);
            }
        }
    }

    pub(super) fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let mut r = Ok(());
        for i in self.images.drain(..) {
            r = r.and(ctx.destroy_image(i));
        }
        for b in self.staging.drain(..).chain(self.mask.take()) {
            r = r.and(ctx.destroy_buffer(b));
        }
        r
    }
}
