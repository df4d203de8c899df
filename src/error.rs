//! The crate's one error type.
//!
//! Every failure the library can hit on user input is a variant here, and each names what
//! was wrong: the file, the field, the value and the allowed range. The library never
//! panics on user input; the CLI adds context with `anyhow` on top of these.

use std::path::PathBuf;

/// Result alias used throughout furprt.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene text is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("{origin}:{line}:{column}: {field}: {message}")]
    SceneParse {
        origin: String,
        line: usize,
        column: usize,
        /// Dotted path of the offending key, as far as it could be located (`volume.width`).
        field: String,
        message: String,
    },

    /// A scene value is outside its allowed range.
    #[error("{origin}: {field} = {value} is out of range; allowed: {allowed}")]
    SceneField {
        origin: String,
        field: String,
        value: String,
        allowed: String,
    },

    /// Work whose size would exceed a fixed limit of this machine or of furprt.
    #[error("{what} needs {needed} {unit}, above the limit of {limit} {unit} (set by {field})")]
    TooLarge {
        what: &'static str,
        field: String,
        needed: u64,
        limit: u64,
        unit: &'static str,
    },

    /// A file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        /// Included in the message (not chained as a source) so it prints once.
        error: std::io::Error,
    },

    /// OpenEXR encoding or decoding failed.
    #[error("{path}: OpenEXR: {message}")]
    Exr { path: PathBuf, message: String },

    /// PNG (or other raster) encoding failed.
    #[error("{path}: image: {message}")]
    Image { path: PathBuf, message: String },

    /// A glTF file cannot be used as a fur mesh: it does not parse, or a field of one of its
    /// meshes is missing, out of range or not finite.
    #[error("{path}: mesh `{mesh}`: {field}: {message}")]
    Gltf {
        path: PathBuf,
        /// The glTF mesh's name (or `#index`), or `-` for the file as a whole.
        mesh: String,
        field: String,
        message: String,
    },

    /// A Vulkan call failed.
    #[error("Vulkan: {call} failed: {result}")]
    Vulkan {
        call: &'static str,
        result: ash::vk::Result,
    },

    /// The Vulkan loader could not be found or opened.
    #[error("Vulkan: cannot load the Vulkan loader libvulkan.so.1 (Debian: libvulkan1): {0}")]
    LoadVulkan(String),

    /// GPU memory could not be allocated or freed.
    #[error("GPU memory for `{name}`: {message}")]
    Allocation { name: String, message: String },

    /// No Vulkan device fits; `available` lists what was seen, with the reasons it was passed over.
    #[error("no suitable Vulkan device{}: {}", .wanted.as_ref().map(|w| format!(" named like `{w}`")).unwrap_or_default(), .available.join("; "))]
    NoDevice {
        wanted: Option<String>,
        available: Vec<String>,
    },

    /// The device (or instance) lacks what furprt needs; every missing item is listed at once.
    #[error("the Vulkan device `{device}` lacks what furprt needs: {}", .missing.join(", "))]
    Unsupported {
        device: String,
        missing: Vec<String>,
    },

    /// A scene needs more than a device limit allows.
    #[error("{field} needs {needed} ({what}), above the device limit {limit} = {max}")]
    DeviceLimit {
        field: String,
        what: String,
        needed: u64,
        limit: &'static str,
        max: u64,
    },

    /// An argument given through the API is out of its allowed range.
    #[error("{field} = {value} is out of range; allowed: {allowed}")]
    Argument {
        field: &'static str,
        value: String,
        allowed: String,
    },
}

impl Error {
    /// Maps a failed Vulkan call.
    pub(crate) fn vk(call: &'static str) -> impl FnOnce(ash::vk::Result) -> Error {
        move |result| Error::Vulkan { call, result }
    }

    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            error,
        }
    }
}
