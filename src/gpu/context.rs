//! The Vulkan context: instance, physical device, device, one queue, the allocator, and the
//! validation messenger.
//!
//! # Design
//! * **Headless.** No window, surface or swapchain extension is touched; everything renders
//!   to images furprt (or a host engine) owns.
//! * **Device choice.** A discrete GPU first, then integrated, virtual, and CPU devices
//!   (lavapipe) last. `ContextDesc::device_name` or the `FURPRT_DEVICE` environment variable
//!   picks a device by case-insensitive substring of its name instead.
//! * **Requirements.** Vulkan 1.3 with `synchronization2` and `dynamicRendering`, and a
//!   queue family with compute and graphics. [`check_device`] reports everything missing at
//!   once, before any device is created.
//! * **Validation.** With `ContextDesc::validation`, the Khronos validation layer runs with
//!   synchronization validation, and a debug-utils messenger collects every message of
//!   warning level or above into a canary that tests drain with
//!   [`Context::take_validation_messages`] and fail on. Messages are silenced only by VUID,
//!   in [`SUPPRESSED_VUIDS`], each with its reason.
//! * **Ownership (DropGuard semantics).** A context either creates its instance and device
//!   ([`Context::new`], behind the default `loaded` feature) or adopts a host engine's
//!   ([`Context::from_host`]): then the host's instance, device, queue and (optionally)
//!   gpu-allocator `Allocator` are borrowed, never destroyed. Either way the context destroys
//!   exactly what it created (its command pool, its own allocator, and in the standalone case
//!   the device, messenger and instance), once, in reverse order, after waiting for the device.
//!   Both paths end in the same constructor, so the standalone CLI runs the embedding code.
//!   The allocator's leak report stays on; [`Context::live_allocations`] lists furprt's live
//!   allocations (by their `furprt` name prefix) so tests assert zero at teardown.

use std::ffi::CString;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::device::{missing_requirements, required_queue_flags};
use super::quirks::Quirks;
use crate::error::{Error, Result};

pub use super::messenger::{Canary, SUPPRESSED_VUIDS, VALIDATION_LAYER};

/// Creation parameters of a [`Context`].
#[derive(Clone, Debug, Default)]
pub struct ContextDesc {
    /// Enable the validation layer, synchronization validation and the message canary.
    pub validation: bool,
    /// Pick the device whose name contains this (case-insensitive). `None`: `FURPRT_DEVICE`,
    /// else the best device by type.
    pub device_name: Option<String>,
    /// Create a pipeline cache for every pipeline, seeded with this data (what
    /// [`Context::pipeline_cache_data`] returned before; empty, or data of another device or
    /// driver, starts it empty). `None`: no cache.
    pub pipeline_cache: Option<Vec<u8>>,
}

/// The allocator a context uses: its own, or the host's (shared, never dropped by furprt).
enum AllocatorSlot {
    Own(Box<ManuallyDrop<Mutex<Allocator>>>),
    Host(Arc<Mutex<Allocator>>),
}

impl AllocatorSlot {
    fn get(&self) -> &Mutex<Allocator> {
        match self {
            AllocatorSlot::Own(a) => a,
            AllocatorSlot::Host(a) => a,
        }
    }
}

/// A host engine's Vulkan objects for [`Context::from_host`]. furprt borrows all of them and
/// destroys none; they must outlive the context.
pub struct HostDesc {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: ash::Device,
    /// A family with graphics and compute ([`required_queue_flags`]).
    pub queue_family: u32,
    pub queue_index: u32,
    /// The host's allocator, shared; `None`: furprt makes (and frees) its own.
    pub allocator: Option<Arc<Mutex<Allocator>>>,
    /// The instance has `VK_EXT_debug_utils` enabled (furprt then names its objects).
    pub debug_utils: bool,
    /// The Vulkan 1.3 features the host enabled on the device (Vulkan cannot be asked), checked
    /// against [`required_device_features`].
    pub enabled_features: vk::PhysicalDeviceVulkan13Features<'static>,
    /// The device extensions the host enabled, checked against [`required_device_extensions`].
    pub enabled_extensions: Vec<CString>,
    /// The host enabled the core feature `samplerAnisotropy`: furprt's mip samplers then
    /// filter anisotropically ([`Context::sampler_anisotropy`]).
    pub sampler_anisotropy: bool,
    /// The host enabled the core feature `fragmentStoresAndAtomics`: the exact order's
    /// per-pixel lists need it (`MeshOrder::Exact`, docs/meshes.md).
    pub fragment_stores_and_atomics: bool,
    /// The host enabled the core feature `shaderClipDistance`: the sorted order's depth slabs
    /// need it (`MeshOrder::Sorted`).
    pub shader_clip_distance: bool,
    /// The host's pipeline cache, used for every pipeline furprt creates and never destroyed
    /// by it; null: none. It must be created without `EXTERNALLY_SYNCHRONIZED` (furprt's
    /// constructors may create two pipelines at once on two threads).
    pub pipeline_cache: vk::PipelineCache,
}

pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub properties: vk::PhysicalDeviceProperties,
    pub device_name: String,
    /// `VkPhysicalDeviceDriverProperties::driverID`.
    pub driver_id: vk::DriverId,
    /// The driver's workarounds ([`Quirks`]).
    pub quirks: Quirks,
    /// The anisotropy furprt's mip samplers use: the device's `maxSamplerAnisotropy` (at most
    /// 16) where `samplerAnisotropy` is enabled and the driver filters correctly
    /// ([`Quirks::no_anisotropy`]), else `None` (trilinear only).
    pub sampler_anisotropy: Option<f32>,
    /// `fragmentStoresAndAtomics` is enabled ([`HostDesc::fragment_stores_and_atomics`]).
    pub fragment_stores_and_atomics: bool,
    /// `shaderClipDistance` is enabled ([`HostDesc::shader_clip_distance`]).
    pub shader_clip_distance: bool,
    allocator: AllocatorSlot,
    /// Whether this context created (and so destroys) the instance and the device.
    owns_instance: bool,
    owns_device: bool,
    debug_instance: Option<ash::ext::debug_utils::Instance>,
    debug_device: Option<ash::ext::debug_utils::Device>,
    messenger: vk::DebugUtilsMessengerEXT,
    canary: Arc<Canary>,
    command_pool: vk::CommandPool,
    /// The pool and the queue are externally synchronised objects: one submission at a time.
    submit_lock: Mutex<()>,
    /// Every pipeline's cache (null: none), and whether this context created it.
    pub(crate) pipeline_cache: vk::PipelineCache,
    owns_pipeline_cache: bool,
}

/// Everything a host's objects lack for furprt, all at once (empty when usable): the device's
/// API version, the enabled features and extensions, and the queue family's capabilities.
///
/// # Safety
/// * `desc.physical_device` must be enumerated from `desc.instance`.
pub unsafe fn check_host(desc: &HostDesc) -> Vec<String> {
    let props = unsafe {
        desc.instance
            .get_physical_device_properties(desc.physical_device)
    };
    let mut missing = missing_requirements(
        props.api_version,
        &desc.enabled_features,
        |req| desc.enabled_extensions.iter().any(|e| e.as_c_str() == req),
        " (enable it on the device)",
    );
    let families = unsafe {
        desc.instance
            .get_physical_device_queue_family_properties(desc.physical_device)
    };
    match families.get(desc.queue_family as usize) {
        None => missing.push(format!(
            "queue family {} (the device has {})",
            desc.queue_family,
            families.len()
        )),
        Some(f) => {
            if !f.queue_flags.contains(required_queue_flags()) {
                missing.push(format!(
                    "graphics and compute on queue family {} (it has {:?})",
                    desc.queue_family, f.queue_flags
                ));
            }
            if desc.queue_index >= f.queue_count {
                missing.push(format!(
                    "queue {} of family {} (it has {})",
                    desc.queue_index, desc.queue_family, f.queue_count
                ));
            }
        }
    }
    missing
}

impl Context {
    /// Adopts a host engine's instance, device and queue (and optionally its allocator): the
    /// embedding entry point. Everything the host's objects lack is reported at once
    /// ([`check_host`]) before anything is created. furprt creates only a command pool (for
    /// its own standalone submissions) and, without a host allocator, an allocator; it destroys
    /// those and nothing of the host's. No validation messenger is made: the host owns its
    /// instance's messages.
    ///
    /// # Safety
    /// * Every handle in `desc` is valid, and `desc.device` was created from
    ///   `desc.physical_device` with the features and extensions `desc` says are enabled.
    /// * They outlive the context (drop it, or let it go, before destroying them).
    /// * The queue is externally synchronised: furprt submits on it only inside
    ///   [`Context::submit_and_wait`] (the standalone wrappers); `record_*` calls never submit.
    pub unsafe fn from_host(desc: HostDesc) -> Result<Context> {
        let missing = unsafe { check_host(&desc) };
        if !missing.is_empty() {
            let props = unsafe {
                desc.instance
                    .get_physical_device_properties(desc.physical_device)
            };
            return Err(Error::Unsupported {
                device: props
                    .device_name_as_c_str()
                    .map(|c| c.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                missing,
            });
        }
        let debug_instance = desc
            .debug_utils
            .then(|| ash::ext::debug_utils::Instance::new(&desc.entry, &desc.instance));
        Context::assemble(
            desc,
            Owned {
                instance_and_device: false,
                debug_instance,
                messenger: vk::DebugUtilsMessengerEXT::null(),
                canary: Arc::new(Mutex::new(Vec::new())),
                pipeline_cache: None,
            },
        )
    }

    /// The one constructor both paths end in. On failure it destroys what it made and, when
    /// `owned.instance_and_device`, the device, messenger and instance.
    pub(super) fn assemble(host: HostDesc, owned: Owned) -> Result<Context> {
        let HostDesc {
            entry,
            instance,
            physical_device,
            device,
            queue_family,
            queue_index,
            allocator,
            pipeline_cache: host_cache,
            sampler_anisotropy,
            fragment_stores_and_atomics,
            shader_clip_distance,
            ..
        } = host;
        let fail = |e: Error, own: &Owned| {
            if own.instance_and_device {
                // SAFETY: created by `Context::new`, not yet shared, nothing in flight.
                unsafe {
                    device.destroy_device(None);
                    if let (Some(di), false) = (
                        &own.debug_instance,
                        own.messenger == vk::DebugUtilsMessengerEXT::null(),
                    ) {
                        di.destroy_debug_utils_messenger(own.messenger, None);
                    }
                    instance.destroy_instance(None);
                }
            }
            e
        };
        // SAFETY (queries below): the physical device is the instance's.
        let properties = unsafe { instance.get_physical_device_properties(physical_device) };
        let device_name = properties
            .device_name_as_c_str()
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        // SAFETY: Vulkan 1.3 device (checked), so properties2 is core.
        unsafe { instance.get_physical_device_properties2(physical_device, &mut p2) };
        let driver_id = driver.driver_id;
        // SAFETY: the family and index were checked against the device's queues.
        let queue = unsafe { device.get_device_queue(queue_family, queue_index) };
        let allocator = match allocator {
            Some(a) => AllocatorSlot::Host(a),
            None => match Allocator::new(&AllocatorCreateDesc {
                instance: instance.clone(),
                device: device.clone(),
                physical_device,
                debug_settings: Default::default(),
                buffer_device_address: false,
                allocation_sizes: Default::default(),
            }) {
                Ok(a) => AllocatorSlot::Own(Box::new(ManuallyDrop::new(Mutex::new(a)))),
                Err(e) => {
                    return Err(fail(
                        Error::Allocation {
                            name: "allocator".into(),
                            message: e.to_string(),
                        },
                        &owned,
                    ))
                }
            },
        };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid create info for this device.
        let command_pool = match unsafe { device.create_command_pool(&pool_info, None) } {
            Ok(p) => p,
            Err(e) => {
                drop(allocator_into_drop(allocator));
                return Err(fail(Error::vk("vkCreateCommandPool")(e), &owned));
            }
        };
        // The host's cache, else one of our own seeded with data this device and driver wrote.
        let (pipeline_cache, owns_pipeline_cache) = match (&owned.pipeline_cache, host_cache) {
            (_, c) if c != vk::PipelineCache::null() => (c, false),
            (None, _) => (vk::PipelineCache::null(), false),
            (Some(data), _) => match super::pipeline_cache::create(&device, &properties, data) {
                Ok(c) => (c, true),
                Err(e) => {
                    // SAFETY: created above, used by nothing yet.
                    unsafe { device.destroy_command_pool(command_pool, None) };
                    drop(allocator_into_drop(allocator));
                    return Err(fail(e, &owned));
                }
            },
        };
        let debug_device = owned
            .debug_instance
            .as_ref()
            .map(|_| ash::ext::debug_utils::Device::new(&instance, &device));
        let ctx = Context {
            entry,
            instance,
            physical_device,
            device,
            queue,
            queue_family,
            properties,
            device_name,
            driver_id,
            quirks: Quirks::of(driver_id),
            sampler_anisotropy: (sampler_anisotropy && !Quirks::of(driver_id).no_anisotropy)
                .then_some(properties.limits.max_sampler_anisotropy.min(16.0))
                .filter(|a| *a > 1.0),
            fragment_stores_and_atomics,
            shader_clip_distance,
            allocator,
            owns_instance: owned.instance_and_device,
            owns_device: owned.instance_and_device,
            debug_instance: owned.debug_instance,
            debug_device,
            messenger: owned.messenger,
            canary: owned.canary,
            command_pool,
            submit_lock: Mutex::new(()),
            pipeline_cache,
            owns_pipeline_cache,
        };
        if ctx.owns_device {
            ctx.name(ctx.device.handle(), "furprt device");
            ctx.name(ctx.queue, "furprt queue");
        }
        ctx.name(ctx.command_pool, "furprt command pool");
        Ok(ctx)
    }

    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.properties.limits
    }

    /// Loop iterations one shader invocation may run in total, where the driver caps them
    /// ([`Quirks::max_loop_iterations`]).
    pub fn max_loop_iterations(&self) -> Option<u64> {
        self.quirks.max_loop_iterations
    }

    /// Gives an object a debug name (best effort: a failure to name is not an error).
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let (Some(d), Ok(cname)) = (&self.debug_device, CString::new(name)) {
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(handle)
                .object_name(&cname);
            // SAFETY: `handle` is an object of this device.
            let _ = unsafe { d.set_debug_utils_object_name(&info) };
        }
    }

    /// The canary itself: hold a clone to read messages sent while the context is destroyed.
    pub fn canary(&self) -> Arc<Canary> {
        Arc::clone(&self.canary)
    }

    /// Drains the validation canary: every message of warning level or above so far.
    pub fn take_validation_messages(&self) -> Vec<String> {
        self.canary
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    /// Runs `f` with the allocator locked.
    pub fn with_allocator<T>(&self, f: impl FnOnce(&mut Allocator) -> T) -> Result<T> {
        let mut guard = self.allocator.get().lock().map_err(|_| Error::Allocation {
            name: "allocator".into(),
            message: "the allocator lock is poisoned".into(),
        })?;
        Ok(f(&mut guard))
    }

    /// furprt's allocations still alive (for leak checks at teardown): every allocation furprt
    /// makes is named `furprt …`, so with a shared host allocator the host's are not counted.
    pub fn live_allocations(&self) -> Vec<String> {
        self.with_allocator(|a| {
            a.generate_report()
                .allocations
                .into_iter()
                .map(|r| r.name)
                .filter(|n| n.starts_with("furprt"))
                .collect()
        })
        .unwrap_or_default()
    }

    /// Bytes of furprt's live allocations (as the allocator placed them, alignment included).
    pub fn live_allocation_bytes(&self) -> u64 {
        self.with_allocator(|a| {
            a.generate_report()
                .allocations
                .into_iter()
                .filter(|r| r.name.starts_with("furprt"))
                .map(|r| r.size)
                .sum()
        })
        .unwrap_or_default()
    }

    /// Whether this context created its instance and device (the standalone path).
    pub fn owns_device(&self) -> bool {
        self.owns_device
    }

    /// The pipeline cache every pipeline furprt creates goes through (null: none).
    pub fn pipeline_cache(&self) -> vk::PipelineCache {
        self.pipeline_cache
    }

    /// The pipeline cache's data, to seed [`ContextDesc::pipeline_cache`] next time (empty
    /// without a cache).
    pub fn pipeline_cache_data(&self) -> Result<Vec<u8>> {
        if self.pipeline_cache == vk::PipelineCache::null() {
            return Ok(vec![]);
        }
        // SAFETY: the context's cache; furprt creates pipelines only in constructors that
        // take `&Context` on the caller's thread, and the host synchronises its own cache.
        unsafe { self.device.get_pipeline_cache_data(self.pipeline_cache) }
            .map_err(Error::vk("vkGetPipelineCacheData"))
    }

    /// Records with `record` into a fresh primary command buffer, submits it and waits.
    pub fn submit_and_wait(
        &self,
        name: &str,
        record: impl FnOnce(vk::CommandBuffer) -> Result<()>,
    ) -> Result<()> {
        let d = &self.device;
        let _serial = self.submit_lock.lock().map_err(|_| Error::Argument {
            field: "submission lock",
            value: "poisoned".into(),
            allowed: "a context whose earlier submission did not panic".into(),
        })?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool belongs to this device; `submit_lock` serialises its use.
        let cmds = unsafe { d.allocate_command_buffers(&alloc) }
            .map_err(Error::vk("vkAllocateCommandBuffers"))?;
        let cmd = cmds[0];
        self.name(cmd, name);
        let fence = match unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) } {
            Ok(f) => f,
            Err(e) => {
                unsafe { d.free_command_buffers(self.command_pool, &cmds) };
                return Err(Error::vk("vkCreateFence")(e));
            }
        };
        self.name(fence, name);
        let result = (|| {
            let begin = vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            unsafe { d.begin_command_buffer(cmd, &begin) }
                .map_err(Error::vk("vkBeginCommandBuffer"))?;
            record(cmd)?;
            unsafe { d.end_command_buffer(cmd) }.map_err(Error::vk("vkEndCommandBuffer"))?;
            let cmd_info = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmd_info)];
            unsafe { d.queue_submit2(self.queue, &submit, fence) }
                .map_err(Error::vk("vkQueueSubmit2"))?;
            unsafe { d.wait_for_fences(&[fence], true, u64::MAX) }
                .map_err(Error::vk("vkWaitForFences"))
        })();
        if result.is_err() {
            // The submission may or may not be in flight: wait before freeing.
            let _ = unsafe { d.device_wait_idle() };
        }
        unsafe {
            d.destroy_fence(fence, None);
            d.free_command_buffers(self.command_pool, &cmds);
        }
        result
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: everything below was created by this context and is destroyed once, in
        // reverse order, after the device is idle.
        // Only what this context created: a host's device, instance and allocator stay.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(self.command_pool, None);
            if self.owns_pipeline_cache {
                self.device
                    .destroy_pipeline_cache(self.pipeline_cache, None);
            }
            // An own allocator frees its blocks (and reports leaks) before the device goes.
            if let AllocatorSlot::Own(a) = &mut self.allocator {
                ManuallyDrop::drop(&mut **a);
            }
            if self.owns_device {
                self.device.destroy_device(None);
            }
            if let Some(di) = &self.debug_instance {
                if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                    di.destroy_debug_utils_messenger(self.messenger, None);
                }
            }
            if self.owns_instance {
                self.instance.destroy_instance(None);
            }
        }
    }
}

/// What [`Context::assemble`] takes ownership of besides the host objects.
pub(super) struct Owned {
    /// The instance and device were created by `Context::new` (destroy them).
    pub(super) instance_and_device: bool,
    pub(super) debug_instance: Option<ash::ext::debug_utils::Instance>,
    pub(super) messenger: vk::DebugUtilsMessengerEXT,
    pub(super) canary: Arc<Canary>,
    /// [`ContextDesc::pipeline_cache`].
    pub(super) pipeline_cache: Option<Vec<u8>>,
}

/// Drops an allocator slot: an own allocator is freed, a host one only released.
fn allocator_into_drop(slot: AllocatorSlot) -> Option<Allocator> {
    match slot {
        AllocatorSlot::Own(a) => ManuallyDrop::into_inner(*a).into_inner().ok(),
        AllocatorSlot::Host(_) => None,
    }
}
