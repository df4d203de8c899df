//! Explicit Vulkan (ash + gpu-allocator), headless.
//!
//! * [`context`]: instance, device, queue, allocator, validation canary, one-shot submits.
//! * [`device`]: what furprt needs of a device, the checks, and the device list.
//! * [`memory`]: named buffers and images, each destroyed by its creator.
//! * [`messenger`]: the validation layer's messages and the canary they fill.
//! * [`descriptors`]: descriptor pools sized from their sets, set allocation and writes.
//! * [`downsample`]: mip chains rebuilt by a compute pass, level by level.
//! * [`barrier`]: (previous access → next access) barriers behind one helper.
//! * [`pipeline`]: compute pipelines from embedded SPIR-V.
//! * [`pipeline_cache`]: pipeline caches seeded only with data this device and driver wrote.
//! * [`quirks`]: every driver workaround, each with its reason.
//! * [`shaders`]: the committed SPIR-V of `shaders/`, checked by build.rs.
//!
//! No function here panics on a `vk::Result`: every failure maps to [`crate::Error`].

pub mod barrier;
pub mod context;
pub mod deferred;
pub mod descriptors;
pub mod device;
pub mod downsample;
pub mod graphics;
pub mod memory;
pub mod messenger;
pub mod pipeline;
pub mod pipeline_cache;
pub mod quirks;
pub mod shaders;
#[cfg(feature = "loaded")]
mod standalone;

pub use context::{check_host, Context, ContextDesc, HostDesc};
pub use deferred::{Deferred, Destroy};
#[cfg(feature = "loaded")]
pub use device::list_devices;
pub use device::{
    required_device_extensions, required_device_features, required_queue_flags, DeviceInfo,
};
pub use pipeline_cache::cache_header_matches;
pub use quirks::Quirks;
