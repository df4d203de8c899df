//! Explicit Vulkan (ash + gpu-allocator), headless.
//!
//! * [`context`]: instance, device, queue, allocator, validation canary, one-shot submits.
//! * [`memory`]: named buffers and images, each destroyed by its creator.
//! * [`barrier`]: (previous access → next access) barriers behind one helper.
//! * [`pipeline`]: compute pipelines from embedded SPIR-V.
//! * [`conv`]: the one place furprt's types map to Vulkan's.
//! * [`shaders`]: the SPIR-V build.rs compiled from `shaders/`.
//!
//! No function here panics on a `vk::Result`: every failure maps to [`crate::Error`].

pub mod barrier;
pub mod context;
pub mod conv;
pub mod deferred;
pub mod memory;
pub mod pipeline;
pub mod shaders;

#[cfg(feature = "loaded")]
pub use context::list_devices;
pub use context::{
    check_host, required_device_extensions, required_device_features, required_queue_flags,
    Context, ContextDesc, DeviceInfo, HostDesc,
};
pub use deferred::{Deferred, Destroy};
