//! Vulkan ↔ furprt mapping, in one place.

use ash::vk;

use crate::scene::Storage;

/// The texture-array format of a transfer storage precision.
pub fn transfer_format(storage: Storage) -> vk::Format {
    match storage {
        Storage::F16 => vk::Format::R16G16B16A16_SFLOAT,
        Storage::F32 => vk::Format::R32G32B32A32_SFLOAT,
    }
}

/// Bytes per RGBA texel of a transfer storage precision.
pub fn transfer_texel_bytes(storage: Storage) -> u64 {
    match storage {
        Storage::F16 => 8,
        Storage::F32 => 16,
    }
}
