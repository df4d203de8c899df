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
pub mod memory;
pub mod pipeline;
pub mod shaders;

pub use context::{list_devices, Context, ContextDesc, DeviceInfo};
