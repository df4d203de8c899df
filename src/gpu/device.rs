//! What furprt needs of a device, and what each device lacks: the requirements, their check
//! (for a device furprt picks and for a host's), queue-family choice, and the device list.

use std::ffi::CStr;

use ash::vk;

#[cfg(feature = "loaded")]
use crate::error::{Error, Result};

/// What furprt saw of one physical device.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub name: String,
    pub kind: &'static str,
    pub api_version: String,
    pub driver: String,
    /// Everything it lacks for furprt; empty when usable.
    pub missing: Vec<String>,
}

#[cfg(feature = "loaded")]
pub(super) fn device_kind(t: vk::PhysicalDeviceType) -> (&'static str, u32) {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => ("discrete", 0),
        vk::PhysicalDeviceType::INTEGRATED_GPU => ("integrated", 1),
        vk::PhysicalDeviceType::VIRTUAL_GPU => ("virtual", 2),
        vk::PhysicalDeviceType::CPU => ("cpu", 3),
        _ => ("other", 4),
    }
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// The device extensions furprt needs (none beyond Vulkan 1.3 core).
pub fn required_device_extensions() -> Vec<&'static CStr> {
    Vec::new()
}

/// The Vulkan 1.3 features furprt needs enabled: `synchronization2` and `dynamicRendering`.
pub fn required_device_features() -> vk::PhysicalDeviceVulkan13Features<'static> {
    vk::PhysicalDeviceVulkan13Features::default()
        .synchronization2(true)
        .dynamic_rendering(true)
}

/// The capabilities furprt's queue needs: graphics (the shells) and compute (bake, relight).
pub fn required_queue_flags() -> vk::QueueFlags {
    vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE
}

/// What `pd`'s API version, features `have` and extension test `has_ext` lack of furprt's
/// requirements ([`required_device_features`], [`required_device_extensions`]); `hint` follows
/// each missing feature. Shared by [`check_device`] (what the device supports) and
/// [`check_host`] (what the host enabled).
pub(super) fn missing_requirements(
    api_version: u32,
    have: &vk::PhysicalDeviceVulkan13Features<'_>,
    has_ext: impl Fn(&CStr) -> bool,
    hint: &str,
) -> Vec<String> {
    let mut missing = vec![];
    if api_version < vk::API_VERSION_1_3 {
        missing.push(format!(
            "Vulkan 1.3 (device has {})",
            version_string(api_version)
        ));
    }
    let need = required_device_features();
    if need.synchronization2 == vk::TRUE && have.synchronization2 == vk::FALSE {
        missing.push(format!("feature synchronization2{hint}"));
    }
    if need.dynamic_rendering == vk::TRUE && have.dynamic_rendering == vk::FALSE {
        missing.push(format!("feature dynamicRendering{hint}"));
    }
    for req in required_device_extensions() {
        if !has_ext(req) {
            missing.push(format!("extension {}", req.to_string_lossy()));
        }
    }
    missing
}

/// The queue family furprt uses: graphics and compute.
pub(super) fn pick_queue_family(instance: &ash::Instance, pd: vk::PhysicalDevice) -> Option<u32> {
    // SAFETY: `pd` came from this instance's enumerate_physical_devices.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    families
        .iter()
        .position(|f| f.queue_flags.contains(required_queue_flags()))
        .map(|i| i as u32)
}

/// Everything `pd` lacks for furprt, all at once (empty when usable).
///
/// # Safety
/// * `pd` must be a physical device enumerated from `instance`.
pub unsafe fn check_device(instance: &ash::Instance, pd: vk::PhysicalDevice) -> Vec<String> {
    let props = unsafe { instance.get_physical_device_properties(pd) };
    let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f13);
    if props.api_version >= vk::API_VERSION_1_1 {
        unsafe { instance.get_physical_device_features2(pd, &mut f2) };
    }
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let mut missing = missing_requirements(
        props.api_version,
        &f13,
        |req| {
            exts.iter()
                .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == req))
        },
        "",
    );
    if pick_queue_family(instance, pd).is_none() {
        missing.push("a queue family with graphics and compute".into());
    }
    missing
}

/// Lists the Vulkan devices the loader sees, with what each lacks.
#[cfg(feature = "loaded")]
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    // SAFETY: loading the system Vulkan loader; failures are reported, not assumed away.
    let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::LoadVulkan(e.to_string()))?;
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
    let info = vk::InstanceCreateInfo::default().application_info(&app);
    // SAFETY: a minimal instance with no layers or extensions, destroyed below.
    let instance =
        unsafe { entry.create_instance(&info, None) }.map_err(Error::vk("vkCreateInstance"))?;
    let out = unsafe { describe_devices(&instance) };
    unsafe { instance.destroy_instance(None) };
    out
}

/// # Safety
/// * `instance` must be a live instance.
#[cfg(feature = "loaded")]
unsafe fn describe_devices(instance: &ash::Instance) -> Result<Vec<DeviceInfo>> {
    let pds = unsafe { instance.enumerate_physical_devices() }
        .map_err(Error::vk("vkEnumeratePhysicalDevices"))?;
    Ok(pds
        .into_iter()
        .map(|pd| {
            let props = unsafe { instance.get_physical_device_properties(pd) };
            let mut driver = vk::PhysicalDeviceDriverProperties::default();
            if props.api_version >= vk::API_VERSION_1_2 {
                let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
                unsafe { instance.get_physical_device_properties2(pd, &mut p2) };
            }
            DeviceInfo {
                name: props
                    .device_name_as_c_str()
                    .map(|c| c.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                kind: device_kind(props.device_type).0,
                api_version: version_string(props.api_version),
                driver: format!(
                    "{} {}",
                    driver
                        .driver_name_as_c_str()
                        .map(|c| c.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    driver
                        .driver_info_as_c_str()
                        .map(|c| c.to_string_lossy().into_owned())
                        .unwrap_or_default()
                )
                .trim()
                .to_string(),
                missing: unsafe { check_device(instance, pd) },
            }
        })
        .collect())
}
