//! The bake cache: `furprt render`, `animate` and `bench` reuse a bake of an unchanged scene.
//!
//! * Location: `$FURPRT_CACHE` if set, else `$XDG_CACHE_HOME/furprt`, else
//!   `$HOME/.cache/furprt`.
//! * Key: a 64-bit FNV-1a hash of everything that changes the bake (seed, `[volume]`, `[bake]`,
//!   `[[layers]]`, in their canonical TOML form) and of furprt's version. The file is
//!   `<key>.exr` in the bake's EXR layout. `--no-cache` neither reads nor writes it.

use std::path::PathBuf;

use crate::error::Result;
use crate::fur::DensityVolume;
use crate::transfer::Transfer;
use crate::Scene;

/// The cache folder.
pub fn dir() -> Option<PathBuf> {
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    env("FURPRT_CACHE")
        .or_else(|| env("XDG_CACHE_HOME").map(|p| p.join("furprt")))
        .or_else(|| env("HOME").map(|p| p.join(".cache").join("furprt")))
}

/// The hash of what determines a bake.
pub fn key(scene: &Scene) -> String {
    #[derive(serde::Serialize)]
    struct BakeInputs<'a> {
        version: &'a str,
        seed: u64,
        volume: &'a crate::scene::VolumeDesc,
        bake: &'a crate::scene::BakeSettings,
        layers: &'a [crate::scene::LayerDesc],
    }
    let text = toml::to_string(&BakeInputs {
        version: env!("CARGO_PKG_VERSION"),
        seed: scene.seed,
        volume: &scene.volume,
        bake: &scene.bake,
        layers: &scene.layers,
    })
    .unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The cache file of a scene.
pub fn path(scene: &Scene) -> Option<PathBuf> {
    dir().map(|d| d.join(format!("{}.exr", key(scene))))
}

/// A cached transfer for `scene` if one is there and matches the volume's size.
pub fn load(scene: &Scene, vol: &DensityVolume) -> Option<Transfer> {
    let file = crate::output::exr::read_bake(&path(scene)?).ok()?;
    let bands = scene.bake.bands as usize;
    let k = bands * bands;
    if (file.width, file.height, file.shells.len()) != (vol.width, vol.height, vol.shells) {
        return None;
    }
    let plane = vol.width * vol.height;
    let mut data = vec![0.0; vol.voxels() * k];
    for (s, (_, _, coeffs)) in file.shells.iter().enumerate() {
        if coeffs.len() != k {
            return None;
        }
        for (i, c) in coeffs.iter().enumerate() {
            for (p, v) in c.iter().enumerate() {
                data[(s * plane + p) * k + i] = *v as f64;
            }
        }
    }
    Some(Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands,
        data,
    })
}

/// Stores a bake for `scene` (creating the folder).
pub fn store(scene: &Scene, vol: &DensityVolume, t: &Transfer) -> Result<()> {
    let Some(p) = path(scene) else {
        return Ok(());
    };
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).map_err(|e| crate::Error::io(parent, e))?;
    }
    crate::output::exr::write_bake(&p, vol, t)
}
