//! The window's swapchain: format, present mode, images, views, and one "rendered" semaphore
//! per image (a present waits on the one of its image, so a semaphore is reused only after
//! its image is acquired again).

use anyhow::{anyhow, bail, Result};
use ash::vk;

use super::host::ViewHost;

/// `--present`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Present {
    Fifo,
    Mailbox,
    Immediate,
}

impl Present {
    pub fn mode(self) -> vk::PresentModeKHR {
        match self {
            Present::Fifo => vk::PresentModeKHR::FIFO,
            Present::Mailbox => vk::PresentModeKHR::MAILBOX,
            Present::Immediate => vk::PresentModeKHR::IMMEDIATE,
        }
    }
}

/// The mode to use for `wanted` among `available`: `wanted`, else FIFO (which every surface
/// has) with a message saying so.
pub fn choose_present_mode(
    wanted: vk::PresentModeKHR,
    available: &[vk::PresentModeKHR],
) -> (vk::PresentModeKHR, Option<String>) {
    if available.contains(&wanted) {
        (wanted, None)
    } else {
        let msg = format!(
            "the surface has no {wanted:?} present mode (it has {available:?}); using FIFO"
        );
        (vk::PresentModeKHR::FIFO, Some(msg))
    }
}

/// The surface format: an 8-bit `_SRGB` one if there is one (the hardware encodes), else an
/// 8-bit `_UNORM` one (the tone-map shader encodes); the flag says which.
fn choose_format(formats: &[vk::SurfaceFormatKHR]) -> Result<(vk::SurfaceFormatKHR, bool)> {
    use vk::Format as F;
    let pick = |f: F| {
        formats
            .iter()
            .find(|s| s.format == f && s.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
            .copied()
    };
    for (f, srgb) in [
        (F::B8G8R8A8_SRGB, true),
        (F::R8G8B8A8_SRGB, true),
        (F::B8G8R8A8_UNORM, false),
        (F::R8G8B8A8_UNORM, false),
    ] {
        if let Some(s) = pick(f) {
            return Ok((s, srgb));
        }
    }
    bail!("the window's surface offers no 8-bit RGBA or BGRA format (it offers {formats:?})")
}

pub struct Swapchain {
    pub raw: vk::SwapchainKHR,
    pub format: vk::Format,
    /// The format is `_SRGB` (else the tone map encodes).
    pub srgb: bool,
    pub extent: vk::Extent2D,
    pub present_mode: vk::PresentModeKHR,
    pub images: Vec<vk::Image>,
    pub views: Vec<vk::ImageView>,
    /// Signalled by the frame that renders image `i`, waited on by its present.
    pub rendered: Vec<vk::Semaphore>,
}

impl Swapchain {
    /// A swapchain of `size` (the window's inner size, used where the surface leaves the
    /// extent to the application) replacing `old` (null for the first); also a message when
    /// the present mode fell back. `Ok(None)`: the window has no area (minimised).
    pub fn new(
        host: &ViewHost,
        size: [u32; 2],
        wanted: vk::PresentModeKHR,
        old: vk::SwapchainKHR,
    ) -> Result<Option<(Swapchain, Option<String>)>> {
        let (sf, s) = (host.surface_fn(), host.surface());
        // SAFETY: plain queries on the viewer's device and surface.
        let caps = unsafe { sf.get_physical_device_surface_capabilities(host.pd, s) }
            .map_err(|e| anyhow!("vkGetPhysicalDeviceSurfaceCapabilitiesKHR: {e}"))?;
        let formats = unsafe { sf.get_physical_device_surface_formats(host.pd, s) }
            .map_err(|e| anyhow!("vkGetPhysicalDeviceSurfaceFormatsKHR: {e}"))?;
        let modes = unsafe { sf.get_physical_device_surface_present_modes(host.pd, s) }
            .map_err(|e| anyhow!("vkGetPhysicalDeviceSurfacePresentModesKHR: {e}"))?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: size[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: size[1].clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
        if !caps.supported_usage_flags.contains(usage) {
            bail!(
                "the window's surface cannot be rendered to and copied from (usage {:?}); the \
                 viewer needs both",
                caps.supported_usage_flags
            );
        }
        let (format, srgb) = choose_format(&formats)?;
        let (present_mode, message) = choose_present_mode(wanted, &modes);
        let mut count = (caps.min_image_count + 1).max(3);
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(s)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(old);
        let sw = &host.swapchain_fn;
        // SAFETY: a valid create info on the viewer's surface; `old` is retired by it.
        let raw = unsafe { sw.create_swapchain(&info, None) }
            .map_err(|e| anyhow!("vkCreateSwapchainKHR: {e}"))?;
        let mut out = Swapchain {
            raw,
            format: format.format,
            srgb,
            extent,
            present_mode,
            images: vec![],
            views: vec![],
            rendered: vec![],
        };
        match out.create_views(host) {
            Ok(()) => Ok(Some((out, message))),
            Err(e) => {
                out.destroy(host);
                Err(e)
            }
        }
    }

    fn create_views(&mut self, host: &ViewHost) -> Result<()> {
        let d = &host.device;
        // SAFETY: the swapchain is alive; each view and semaphore is destroyed in `destroy`.
        self.images = unsafe { host.swapchain_fn.get_swapchain_images(self.raw) }
            .map_err(|e| anyhow!("vkGetSwapchainImagesKHR: {e}"))?;
        for &image in &self.images {
            let info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(self.format)
                .subresource_range(
                    vk::ImageSubresourceRange::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .level_count(1)
                        .layer_count(1),
                );
            self.views.push(
                unsafe { d.create_image_view(&info, None) }
                    .map_err(|e| anyhow!("vkCreateImageView: {e}"))?,
            );
            self.rendered.push(
                unsafe { d.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
                    .map_err(|e| anyhow!("vkCreateSemaphore: {e}"))?,
            );
        }
        Ok(())
    }

    /// Destroys the views, semaphores and the swapchain (the device must be idle).
    pub fn destroy(&mut self, host: &ViewHost) {
        let d = &host.device;
        // SAFETY: made here; the device is idle (the caller's contract).
        unsafe {
            for v in self.views.drain(..) {
                d.destroy_image_view(v, None);
            }
            for s in self.rendered.drain(..) {
                d.destroy_semaphore(s, None);
            }
            if self.raw != vk::SwapchainKHR::null() {
                host.swapchain_fn.destroy_swapchain(self.raw, None);
            }
        }
        self.raw = vk::SwapchainKHR::null();
        self.images.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_present_mode_falls_back_to_fifo_with_a_message() {
        use vk::PresentModeKHR as P;
        assert_eq!(
            choose_present_mode(P::MAILBOX, &[P::FIFO, P::MAILBOX]),
            (P::MAILBOX, None)
        );
        let (m, msg) = choose_present_mode(P::MAILBOX, &[P::FIFO]);
        assert_eq!(m, P::FIFO);
        assert!(msg.is_some_and(|s| s.contains("MAILBOX") && s.contains("FIFO")));
    }
}
