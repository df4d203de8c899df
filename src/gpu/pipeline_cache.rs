//! Pipeline caches seeded from saved data: only data this device and driver wrote reaches
//! Vulkan (docs/embedding.md, "Conventions").

use ash::vk;

use crate::error::{Error, Result};

/// Whether `data` starts with a version-one pipeline-cache header of this device and driver
/// (`VkPipelineCacheHeaderVersionOne`: header length 32, version 1, vendor and device IDs,
/// `pipelineCacheUUID`). Vulkan takes initial data only as a previous
/// `vkGetPipelineCacheData` gave it, so a file from another machine, a truncated file or
/// another program's is not passed on.
pub fn cache_header_matches(data: &[u8], p: &vk::PhysicalDeviceProperties) -> bool {
    let word = |i: usize| {
        data.get(4 * i..4 * i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    data.len() >= 32
        && word(0) == Some(32)
        && word(1) == Some(vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32)
        && word(2) == Some(p.vendor_id)
        && word(3) == Some(p.device_id)
        && data[16..32] == p.pipeline_cache_uuid
}

/// A pipeline cache on `device` (of a physical device with `properties`), seeded with `seed`
/// where [`cache_header_matches`], else empty. The caller destroys it.
pub fn create(
    device: &ash::Device,
    properties: &vk::PhysicalDeviceProperties,
    seed: &[u8],
) -> Result<vk::PipelineCache> {
    let seed = if cache_header_matches(seed, properties) {
        seed
    } else {
        &[]
    };
    let info = vk::PipelineCacheCreateInfo::default().initial_data(seed);
    // SAFETY: a valid create info; `seed` is empty or data this device and driver wrote.
    unsafe { device.create_pipeline_cache(&info, None) }.map_err(Error::vk("vkCreatePipelineCache"))
}
