//! Driver behaviours furprt works around, gathered in one place (after wgpu-hal's
//! `Workarounds`). Each field states what it changes, why, and how it was found. A
//! [`Context`](super::Context) detects its quirks once, from the driver ID, and every
//! workaround reads them from there.

use ash::vk;

/// The workarounds one device needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quirks {
    /// Loop iterations one shader invocation may run in total, where the driver caps them.
    ///
    /// llvmpipe (lavapipe) ends every loop of a shader once 65535 iterations have run in all
    /// of them together (`LP_MAX_TGSI_LOOP_ITERATIONS`), and silently carries on with wrong
    /// results. Found when GPU bakes of long rays differed from the CPU's; the bakes split
    /// their directions into batches that stay under the cap (`bake::gpu`), and a scene whose
    /// single ray would exceed it is refused. Other drivers: no cap.
    pub max_loop_iterations: Option<u64>,
    /// Write every binding of a descriptor set, even one that no pipeline in use reads
    /// (binding it to another valid image of the same type).
    ///
    /// lavapipe (Mesa 22.3) crashes in a draw with a set that has an unwritten binding,
    /// although the spec allows bindings a pipeline does not statically use to stay unwritten.
    /// Found when a shell renderer built without texture mode crashed drawing. Writing them is
    /// valid everywhere, so it is on for every driver.
    pub write_every_binding: bool,
    /// Give every image a `VkDeviceMemory` of its own instead of a sub-allocation.
    ///
    /// Sub-allocated, a 16-bit texture array placed where a freed 32-bit one had been read
    /// back stale texels on lavapipe (Mesa 22.3.6); found by the GPU tests that bake both
    /// storages in one process. Dedicated memory is also what drivers prefer for large
    /// images, so it is on for every driver.
    pub dedicated_images: bool,
    /// Sample without anisotropic filtering although the device offers it.
    ///
    /// llvmpipe's anisotropic filter (Mesa 22.3.6) changes magnified and isotropic samples,
    /// which it should leave bilinear or trilinear: top-down frames of the patch at 0.5
    /// texels per pixel moved from 0.92 % to 4.42 % mean abs. difference against their
    /// supersampled reference, and the prefiltered ones at 2 texels per pixel from 0.81 % to
    /// 9.34 % (`tests/filtering.rs`, docs/filtering.md). Found when the mip filters were
    /// first measured. Other drivers: anisotropic where `samplerAnisotropy` is enabled.
    pub no_anisotropy: bool,
}

impl Quirks {
    /// The quirks of a driver.
    pub fn of(driver: vk::DriverId) -> Quirks {
        let llvmpipe = driver == vk::DriverId::MESA_LLVMPIPE;
        Quirks {
            max_loop_iterations: llvmpipe.then_some(65535),
            write_every_binding: true,
            dedicated_images: true,
            no_anisotropy: llvmpipe,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_llvmpipe_caps_loops() {
        assert_eq!(
            Quirks::of(vk::DriverId::MESA_LLVMPIPE).max_loop_iterations,
            Some(65535)
        );
        assert_eq!(
            Quirks::of(vk::DriverId::NVIDIA_PROPRIETARY).max_loop_iterations,
            None
        );
    }
}
