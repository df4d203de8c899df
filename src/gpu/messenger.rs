//! The validation layer's messages: the layer furprt enables, the suppression list (empty),
//! and the messenger callback that fills a context's canary with every message of warning
//! level or above.

#[cfg(feature = "loaded")]
use std::ffi::c_void;
use std::ffi::CStr;
use std::sync::Mutex;

#[cfg(feature = "loaded")]
use ash::vk;

/// The validation layer furprt enables in tests.
pub const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Validation messages silenced by VUID: `(VUID, why)`. Empty: nothing is silenced.
pub const SUPPRESSED_VUIDS: &[(&str, &str)] = &[];

/// The messenger's canary: messages of warning level or above. Shared, so a test can keep
/// reading it after the context (and the instance) are destroyed.
pub type Canary = Mutex<Vec<String>>;

#[cfg(feature = "loaded")]
pub(super) unsafe extern "system" fn messenger_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    if severity < vk::DebugUtilsMessageSeverityFlagsEXT::WARNING || data.is_null() || user.is_null()
    {
        return vk::FALSE;
    }
    // SAFETY: the layer passes a valid callback-data pointer for the duration of the call;
    // `user` is the Context's `Arc<Canary>`, alive until the messenger and instance are gone.
    let (data, canary) = unsafe { (&*data, &*(user as *const Canary)) };
    let id = if data.p_message_id_name.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(data.p_message_id_name) }
            .to_string_lossy()
            .into_owned()
    };
    if SUPPRESSED_VUIDS.iter().any(|(v, _)| *v == id) {
        return vk::FALSE;
    }
    let text = if data.p_message.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(data.p_message) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut list) = canary.lock() {
        list.push(format!("[{severity:?} {kind:?}] {id}: {text}"));
    }
    vk::FALSE
}
