//! The standalone context (behind the default `loaded` feature): furprt loads the Vulkan
//! loader and creates its own instance, validation messenger and device, then hands them to
//! the constructor the embedding path uses too (`Context::assemble`, the module doc of
//! [`super::context`]).

use std::ffi::{c_void, CStr, CString};
use std::sync::{Arc, Mutex};

use ash::vk;

use super::context::{Context, ContextDesc, HostDesc, Owned};
use super::device::{
    check_device, device_kind, pick_queue_family, required_device_extensions,
    required_device_features,
};
use super::messenger::{messenger_callback, Canary, VALIDATION_LAYER};
use crate::error::{Error, Result};

impl Context {
    /// Creates a standalone, headless context.
    pub fn new(desc: &ContextDesc) -> Result<Context> {
        // SAFETY: loading the system Vulkan loader.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::LoadVulkan(e.to_string()))?;

        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .map_err(Error::vk("vkEnumerateInstanceLayerProperties"))?;
        let has_layer = layers
            .iter()
            .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
        if desc.validation && !has_layer {
            return Err(Error::Unsupported {
                device: "instance".into(),
                missing: vec![format!(
                    "layer {} (install vulkan-validationlayers)",
                    VALIDATION_LAYER.to_string_lossy()
                )],
            });
        }
        let exts = unsafe { entry.enumerate_instance_extension_properties(None) }
            .map_err(Error::vk("vkEnumerateInstanceExtensionProperties"))?;
        let has_ext = |name: &CStr| {
            exts.iter()
                .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
        };
        let debug_utils = has_ext(ash::ext::debug_utils::NAME) || desc.validation;
        let mut ext_names = vec![];
        if debug_utils {
            ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        let layer_names = if desc.validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        if desc.validation {
            ext_names.push(ash::ext::validation_features::NAME.as_ptr());
        }

        let canary: Arc<Canary> = Arc::new(Mutex::new(Vec::new()));
        let messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(messenger_callback))
            .user_data(Arc::as_ptr(&canary) as *mut c_void);
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);

        let app_name = c"furprt";
        let app = vk::ApplicationInfo::default()
            .application_name(app_name)
            .engine_name(app_name)
            .api_version(vk::API_VERSION_1_3);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        // A copy chained into the instance info, so instance creation and destruction are
        // reported too (the original stays unchained for vkCreateDebugUtilsMessengerEXT).
        let mut chained_messenger = messenger_info;
        if desc.validation {
            info = info
                .push_next(&mut features)
                .push_next(&mut chained_messenger);
        }
        // SAFETY: every pointer in `info` outlives this call.
        let instance =
            unsafe { entry.create_instance(&info, None) }.map_err(Error::vk("vkCreateInstance"))?;
        // From here on, a failure must destroy what was made: `Partial` does that on drop.
        let mut partial = Partial {
            instance: Some(instance.clone()),
            debug: None,
            messenger: vk::DebugUtilsMessengerEXT::null(),
            device: None,
        };
        let (debug_instance, messenger) = if debug_utils {
            let di = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let m = if desc.validation {
                unsafe { di.create_debug_utils_messenger(&messenger_info, None) }
                    .map_err(Error::vk("vkCreateDebugUtilsMessengerEXT"))?
            } else {
                vk::DebugUtilsMessengerEXT::null()
            };
            partial.debug = Some(di.clone());
            partial.messenger = m;
            (Some(di), m)
        } else {
            (None, vk::DebugUtilsMessengerEXT::null())
        };

        let wanted = desc.device_name.clone().or_else(|| {
            std::env::var("FURPRT_DEVICE")
                .ok()
                .filter(|s| !s.is_empty())
        });
        let pds = unsafe { instance.enumerate_physical_devices() }
            .map_err(Error::vk("vkEnumeratePhysicalDevices"))?;
        let mut seen = vec![];
        let mut best: Option<(u32, vk::PhysicalDevice)> = None;
        for pd in pds {
            let props = unsafe { instance.get_physical_device_properties(pd) };
            let name = props
                .device_name_as_c_str()
                .map(|c| c.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (kind, rank) = device_kind(props.device_type);
            let missing = unsafe { check_device(&instance, pd) };
            let name_ok = wanted
                .as_ref()
                .is_none_or(|w| name.to_lowercase().contains(&w.to_lowercase()));
            if !missing.is_empty() {
                seen.push(format!("{name} ({kind}): lacks {}", missing.join(", ")));
            } else if !name_ok {
                seen.push(format!("{name} ({kind}): name does not match"));
            } else if best.is_none_or(|(r, _)| rank < r) {
                best = Some((rank, pd));
            }
            if missing.is_empty() && name_ok {
                seen.push(format!("{name} ({kind}): usable"));
            }
        }
        let Some((_, physical_device)) = best else {
            return Err(Error::NoDevice {
                wanted,
                available: if seen.is_empty() {
                    vec!["the loader reports no Vulkan device".into()]
                } else {
                    seen
                },
            });
        };
        let queue_family =
            pick_queue_family(&instance, physical_device).ok_or_else(|| Error::Unsupported {
                device: "the chosen device".into(),
                missing: vec!["a queue family with graphics and compute".into()],
            })?;

        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut f13 = required_device_features();
        // Anisotropic filtering where the device offers it (docs/filtering.md).
        // SAFETY: the physical device is the instance's.
        let offered = unsafe { instance.get_physical_device_features(physical_device) };
        let aniso = offered.sampler_anisotropy == vk::TRUE;
        // Fragment stores where offered: the exact order's lists.
        let stores = offered.fragment_stores_and_atomics == vk::TRUE;
        // Clip distances where offered: the sorted order's depth slabs.
        let clip = offered.shader_clip_distance == vk::TRUE;
        let core = vk::PhysicalDeviceFeatures::default()
            .sampler_anisotropy(aniso)
            .fragment_stores_and_atomics(stores)
            .shader_clip_distance(clip);
        let dev_exts: Vec<*const i8> = required_device_extensions()
            .iter()
            .map(|c| c.as_ptr())
            .collect();
        let dinfo = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&dev_exts)
            .enabled_features(&core)
            .push_next(&mut f13);
        // SAFETY: `physical_device` is from this instance and supports every feature enabled.
        let device = unsafe { instance.create_device(physical_device, &dinfo, None) }
            .map_err(Error::vk("vkCreateDevice"))?;
        // From here `assemble` owns the cleanup of what this function made.
        std::mem::forget(partial);
        let host = HostDesc {
            entry,
            instance,
            physical_device,
            device,
            queue_family,
            queue_index: 0,
            allocator: None,
            debug_utils,
            enabled_features: required_device_features(),
            enabled_extensions: required_device_extensions()
                .iter()
                .map(|c| CString::from(*c))
                .collect(),
            sampler_anisotropy: aniso,
            fragment_stores_and_atomics: stores,
            shader_clip_distance: clip,
            pipeline_cache: vk::PipelineCache::null(),
        };
        Context::assemble(
            host,
            Owned {
                instance_and_device: true,
                debug_instance,
                messenger,
                canary,
                pipeline_cache: desc.pipeline_cache.clone(),
            },
        )
    }
}

/// Destroys a half-built context when [`Context::new`] fails part-way.
struct Partial {
    instance: Option<ash::Instance>,
    debug: Option<ash::ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    device: Option<ash::Device>,
}

impl Drop for Partial {
    fn drop(&mut self) {
        // SAFETY: only handles created by `Context::new` before it failed are here.
        unsafe {
            if let Some(d) = &self.device {
                d.destroy_device(None);
            }
            if let (Some(di), false) = (
                &self.debug,
                self.messenger == vk::DebugUtilsMessengerEXT::null(),
            ) {
                di.destroy_debug_utils_messenger(self.messenger, None);
            }
            if let Some(i) = &self.instance {
                i.destroy_instance(None);
            }
        }
    }
}
