//! Files furprt writes: the baked volume as multi-layer OpenEXR ([`exr`]) and the PNG
//! contact sheet ([`sheet`]). Every writer goes through [`write_atomic`]: it writes a
//! temporary file beside the target and renames it, so a failed write leaves no partial file.

pub mod exr;
pub mod sheet;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Runs `write(tmp_path)` and renames the temporary file onto `path` on success; removes it
/// on failure.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if path.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "is a directory, expected a file path",
            ),
        ));
    }
    let tmp = temp_path(path);
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.{}.partial", std::process::id()))
}
