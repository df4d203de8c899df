//! The viewer's own Vulkan, owned as an engine owns it: the instance (the window system's
//! surface extensions; with `--validate` the Khronos validation layer with synchronization
//! validation and the viewer's messenger), the window's surface, a device that can present to
//! it, one queue and a gpu-allocator `Allocator`. furprt adopts them
//! ([`furprt::gpu::Context::from_host`]) and creates nothing of this.

use std::ffi::{c_void, CStr, CString};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::Window;

/// Validation messages of warning level or above (the viewer fails at exit on any).
pub static MESSAGES: AtomicUsize = AtomicUsize::new(0);

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    if severity >= vk::DebugUtilsMessageSeverityFlagsEXT::WARNING && !data.is_null() {
        MESSAGES.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the layer passes valid callback data for the duration of the call.
        let msg = unsafe { (*data).message_as_c_str() }
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        eprintln!("furprt view: validation: {msg}");
    }
    vk::FALSE
}

const VALIDATION: &CStr = c"VK_LAYER_KHRONOS_validation";

/// The instance-level objects: instance, messenger and surface.
struct Instance {
    entry: ash::Entry,
    instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    surface_fn: ash::khr::surface::Instance,
    surface: vk::SurfaceKHR,
}

impl Instance {
    fn new(window: &Window, validate: bool) -> Result<Instance> {
        // SAFETY: loading the system Vulkan loader.
        let entry = unsafe { ash::Entry::load() }
            .context("no Vulkan loader (Debian: libvulkan1 and mesa-vulkan-drivers)")?;
        let display = window
            .display_handle()
            .map_err(|e| anyhow!("the window's display: {e}"))?
            .as_raw();
        let handle = window
            .window_handle()
            .map_err(|e| anyhow!("the window's handle: {e}"))?
            .as_raw();
        let mut exts: Vec<*const i8> = ash_window::enumerate_required_extensions(display)
            .map_err(|e| anyhow!("this window system has no Vulkan surface extension ({e})"))?
            .to_vec();
        let mut layers = vec![];
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        if validate {
            // SAFETY: a plain query.
            let have = unsafe { entry.enumerate_instance_layer_properties() }?;
            if !have
                .iter()
                .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION))
            {
                bail!(
                    "--validate: the Khronos validation layer is not installed (Debian: \
                     vulkan-validationlayers)"
                );
            }
            layers.push(VALIDATION.as_ptr());
            exts.push(ash::ext::debug_utils::NAME.as_ptr());
            exts.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let app = vk::ApplicationInfo::default()
            .application_name(c"furprt view")
            .api_version(vk::API_VERSION_1_3);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts);
        if validate {
            info = info.push_next(&mut features);
        }
        // SAFETY: every pointer in `info` outlives the call.
        let instance = unsafe { entry.create_instance(&info, None) }
            .map_err(|e| anyhow!("vkCreateInstance: {e}"))?;
        let mut out = Instance {
            surface_fn: ash::khr::surface::Instance::new(&entry, &instance),
            entry,
            instance,
            debug: None,
            surface: vk::SurfaceKHR::null(),
        };
        if validate {
            let debug = ash::ext::debug_utils::Instance::new(&out.entry, &out.instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message));
            // SAFETY: a valid create info.
            match unsafe { debug.create_debug_utils_messenger(&info, None) } {
                Ok(m) => out.debug = Some((debug, m)),
                Err(e) => {
                    out.destroy();
                    bail!("vkCreateDebugUtilsMessengerEXT: {e}");
                }
            }
        }
        // SAFETY: the handles are the live window's; the surface is destroyed before it.
        match unsafe {
            ash_window::create_surface(&out.entry, &out.instance, display, handle, None)
        } {
            Ok(s) => out.surface = s,
            Err(e) => {
                out.destroy();
                bail!("creating the window's Vulkan surface: {e}");
            }
        }
        Ok(out)
    }

    fn destroy(self) {
        // SAFETY: created here; nothing made from them is alive.
        unsafe {
            if self.surface != vk::SurfaceKHR::null() {
                self.surface_fn.destroy_surface(self.surface, None);
            }
            if let Some((debug, m)) = self.debug {
                debug.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The viewer's instance, surface, device, queue and allocator.
pub struct ViewHost {
    inst: Instance,
    pub pd: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub family: u32,
    pub swapchain_fn: ash::khr::swapchain::Device,
    allocator: Arc<Mutex<Allocator>>,
    pub device_name: String,
    /// The viewer's pipeline cache, seeded from the CLI's file and written back at exit; furprt
    /// adopts it (`HostDesc::pipeline_cache`).
    pipeline_cache: vk::PipelineCache,
    /// `samplerAnisotropy` was enabled on the device.
    anisotropy: bool,
    /// `fragmentStoresAndAtomics` was enabled (the exact order).
    fragment_stores: bool,
    /// `shaderClipDistance` was enabled (the sorted order).
    clip_distance: bool,
}

/// A device the viewer can use: Vulkan 1.3, the swapchain extension, and a queue family with
/// graphics, compute and presentation to `surface`; else why not.
fn usable(inst: &Instance, pd: vk::PhysicalDevice) -> std::result::Result<u32, String> {
    // SAFETY: plain queries on a device of this instance.
    let props = unsafe { inst.instance.get_physical_device_properties(pd) };
    if props.api_version < vk::API_VERSION_1_3 {
        return Err("Vulkan 1.3 is needed".into());
    }
    let exts = unsafe { inst.instance.enumerate_device_extension_properties(pd) }
        .map_err(|e| e.to_string())?;
    if !exts
        .iter()
        .any(|e| e.extension_name_as_c_str() == Ok(ash::khr::swapchain::NAME))
    {
        return Err("no VK_KHR_swapchain".into());
    }
    let families = unsafe {
        inst.instance
            .get_physical_device_queue_family_properties(pd)
    };
    for (i, f) in families.iter().enumerate() {
        let presents = unsafe {
            inst.surface_fn
                .get_physical_device_surface_support(pd, i as u32, inst.surface)
        }
        .unwrap_or(false);
        if f.queue_flags.contains(furprt::gpu::required_queue_flags()) && presents {
            return Ok(i as u32);
        }
    }
    Err("no queue family with graphics, compute and presentation to this window".into())
}

/// The device-level objects [`open_device`] makes.
struct OpenDevice {
    pd: vk::PhysicalDevice,
    device: ash::Device,
    queue: vk::Queue,
    family: u32,
    allocator: Arc<Mutex<Allocator>>,
    name: String,
    anisotropy: bool,
    fragment_stores: bool,
    clip_distance: bool,
}

/// Picks the device (`gpu`: part of its name, else `FURPRT_DEVICE`, else the first usable
/// one) and creates it, its queue and the allocator.
fn open_device(inst: &Instance, gpu: Option<&str>) -> Result<OpenDevice> {
    let wanted = gpu
        .map(str::to_owned)
        .or_else(|| std::env::var("FURPRT_DEVICE").ok())
        .map(|s| s.to_lowercase());
    // SAFETY: a plain query.
    let pds = match unsafe { inst.instance.enumerate_physical_devices() } {
        Ok(p) => p,
        Err(e) => return Err(anyhow!("vkEnumeratePhysicalDevices: {e}")),
    };
    let mut refused = vec![];
    let mut found = None;
    for pd in pds {
        // SAFETY: a plain query.
        let props = unsafe { inst.instance.get_physical_device_properties(pd) };
        let name = props
            .device_name_as_c_str()
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        if wanted
            .as_ref()
            .is_some_and(|w| !name.to_lowercase().contains(w))
        {
            continue;
        }
        match usable(inst, pd) {
            Ok(family) => {
                found = Some((pd, family, name));
                break;
            }
            Err(why) => refused.push(format!("{name}: {why}")),
        }
    }
    let Some((pd, family, device_name)) = found else {
        let what = match &wanted {
            Some(w) => format!("no Vulkan device named like `{w}` can present to the window"),
            None => "no Vulkan device can present to the window".into(),
        };
        let why = if refused.is_empty() {
            "(furprt devices lists them)".into()
        } else {
            format!("({})", refused.join("; "))
        };
        return Err(anyhow!("{what} {why}"));
    };
    let mut f13 = furprt::gpu::required_device_features();
    let mut ext: Vec<&CStr> = furprt::gpu::required_device_extensions();
    ext.push(ash::khr::swapchain::NAME);
    let ext_ptrs: Vec<*const i8> = ext.iter().map(|c| c.as_ptr()).collect();
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    // Anisotropic filtering where offered, which furprt is then told of (`adopt`).
    // SAFETY: a plain query on a device of this instance.
    let offered = unsafe { inst.instance.get_physical_device_features(pd) };
    let anisotropy = offered.sampler_anisotropy == vk::TRUE;
    let fragment_stores = offered.fragment_stores_and_atomics == vk::TRUE;
    let clip_distance = offered.shader_clip_distance == vk::TRUE;
    let core = vk::PhysicalDeviceFeatures::default()
        .sampler_anisotropy(anisotropy)
        .fragment_stores_and_atomics(fragment_stores)
        .shader_clip_distance(clip_distance);
    let info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&ext_ptrs)
        .enabled_features(&core)
        .push_next(&mut f13);
    // SAFETY: `pd` has Vulkan 1.3 and the swapchain extension (`usable`).
    let device = match unsafe { inst.instance.create_device(pd, &info, None) } {
        Ok(d) => d,
        Err(e) => return Err(anyhow!("vkCreateDevice on {device_name}: {e}")),
    };
    let allocator = Allocator::new(&AllocatorCreateDesc {
        instance: inst.instance.clone(),
        device: device.clone(),
        physical_device: pd,
        debug_settings: Default::default(),
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    });
    let allocator = match allocator {
        Ok(a) => Arc::new(Mutex::new(a)),
        Err(e) => {
            // SAFETY: nothing was made on the device.
            unsafe { device.destroy_device(None) };
            return Err(anyhow!("creating the allocator: {e}"));
        }
    };
    // SAFETY: the family was created with one queue.
    let queue = unsafe { device.get_device_queue(family, 0) };
    Ok(OpenDevice {
        pd,
        device,
        queue,
        family,
        allocator,
        name: device_name,
        anisotropy,
        fragment_stores,
        clip_distance,
    })
}

impl ViewHost {
    /// The host for `window`; `gpu`: a case-insensitive part of the device name (else
    /// `FURPRT_DEVICE`, else the first usable device).
    pub fn new(window: &Window, validate: bool, gpu: Option<&str>) -> Result<ViewHost> {
        let inst = Instance::new(window, validate)?;
        match open_device(&inst, gpu) {
            Ok(d) => {
                // The CLI's file, where it was written by this device and driver.
                let props = unsafe { inst.instance.get_physical_device_properties(d.pd) };
                let seed = crate::common::pipeline_cache_file()
                    .and_then(|f| std::fs::read(f).ok())
                    .unwrap_or_default();
                // Destroyed in `destroy`; without a cache the viewer runs as before.
                let pipeline_cache = furprt::gpu::pipeline_cache::create(&d.device, &props, &seed)
                    .unwrap_or(vk::PipelineCache::null());
                Ok(ViewHost {
                    swapchain_fn: ash::khr::swapchain::Device::new(&inst.instance, &d.device),
                    inst,
                    pd: d.pd,
                    device: d.device,
                    queue: d.queue,
                    family: d.family,
                    allocator: d.allocator,
                    device_name: d.name,
                    pipeline_cache,
                    anisotropy: d.anisotropy,
                    fragment_stores: d.fragment_stores,
                    clip_distance: d.clip_distance,
                })
            }
            Err(e) => {
                inst.destroy();
                Err(e)
            }
        }
    }

    pub fn surface_fn(&self) -> &ash::khr::surface::Instance {
        &self.inst.surface_fn
    }

    pub fn surface(&self) -> vk::SurfaceKHR {
        self.inst.surface
    }

    /// furprt adopting the viewer's objects and allocating from its allocator.
    ///
    /// # Safety
    /// * The context is dropped before [`ViewHost::destroy`].
    pub unsafe fn adopt(&self) -> Result<furprt::gpu::Context> {
        // SAFETY: the handles are valid, enabled as stated, and outlive the context.
        Ok(unsafe {
            furprt::gpu::Context::from_host(furprt::gpu::HostDesc {
                entry: self.inst.entry.clone(),
                instance: self.inst.instance.clone(),
                physical_device: self.pd,
                device: self.device.clone(),
                queue_family: self.family,
                queue_index: 0,
                allocator: Some(self.allocator.clone()),
                debug_utils: self.inst.debug.is_some(),
                enabled_features: furprt::gpu::required_device_features(),
                sampler_anisotropy: self.anisotropy,
                fragment_stores_and_atomics: self.fragment_stores,
                shader_clip_distance: self.clip_distance,
                enabled_extensions: vec![CString::from(ash::khr::swapchain::NAME)],
                pipeline_cache: self.pipeline_cache,
            })
        }?)
    }

    /// Tears everything down (after furprt's context and every object made on the device are
    /// gone); fails on an allocation still in the allocator.
    pub fn destroy(self) -> Result<()> {
        // SAFETY: the device is the viewer's; waiting has no other precondition.
        let idle = unsafe { self.device.device_wait_idle() };
        let live = self
            .allocator
            .lock()
            .map(|a| a.generate_report().allocations.len())
            .unwrap_or(usize::MAX);
        drop(self.allocator);
        if self.pipeline_cache != vk::PipelineCache::null() {
            // SAFETY: the viewer's cache; furprt's context, which used it, is gone.
            let data = unsafe { self.device.get_pipeline_cache_data(self.pipeline_cache) };
            if let (Ok(data), Some(file)) = (data, crate::common::pipeline_cache_file()) {
                crate::common::save_pipeline_cache(&file, &data);
            }
            unsafe {
                self.device
                    .destroy_pipeline_cache(self.pipeline_cache, None)
            };
        }
        // SAFETY: nothing made on the device is alive (the caller's contract).
        unsafe { self.device.destroy_device(None) };
        self.inst.destroy();
        idle.map_err(|e| anyhow!("vkDeviceWaitIdle: {e}"))?;
        if live != 0 {
            bail!("the viewer's allocator still holds {live} allocations at exit");
        }
        Ok(())
    }
}
