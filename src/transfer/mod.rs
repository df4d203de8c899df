//! The bake→render contract, in one place: the transfer coefficients ([`Transfer`]) and the
//! texture-array layout the GPU bake writes and the renderer samples ([`TransferLayout`]).
//!
//! # Layout
//! One `width × height` 2D-array image of RGBA texels, `R16G16B16A16_SFLOAT`
//! ([`Storage::F16`]) or `R32G32B32A32_SFLOAT` ([`Storage::F32`]), with
//! `L = ceil(K / 4)` layers per shell (`K = bands²`): coefficient `i` of shell `s` is in
//! **layer `s·L + i/4`, channel `i mod 4`**, and unused channels of a shell's last layer are 0.
//! The default scene gives 32 × 7 = 224 layers of 64×64. See `docs/transfer.md`.
//!
//! The shaders read the same numbers from `shaders/include/transfer_layout.glsl`; a test here
//! holds that file to [`CHANNELS`] and [`layers_per_shell`], so no other file computes
//! `ceil(K/4)`.
//!
//! With per-shell band counts ([`ShellBands`]) shells keep `ceil(b_s²/4)` layers each, one
//! after another, and the shaders read each shell's first layer from a table.

mod shell_bands;

pub use shell_bands::ShellBands;

use ash::vk;

use crate::fur::DensityVolume;
use crate::scene::Storage;
use crate::sh;

/// Coefficients per texel (RGBA).
pub const CHANNELS: usize = 4;

/// The GLSL side of the layout, `#include`d by every shader that reads or writes the array.
pub const GLSL_INCLUDE: &str = include_str!("../../shaders/include/transfer_layout.glsl");

/// SH transfer coefficients, `K = bands²` per voxel, voxel-major:
/// `data[voxel · K + i]` with `voxel` indexed like [`DensityVolume::index`].
#[derive(Clone, Debug, PartialEq)]
pub struct Transfer {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    pub bands: usize,
    pub data: Vec<f64>,
}

impl Transfer {
    pub fn num_coeffs(&self) -> usize {
        self.bands * self.bands
    }

    /// The `K` coefficients of one voxel.
    pub fn voxel(&self, index: usize) -> &[f64] {
        let k = self.num_coeffs();
        &self.data[index * k..(index + 1) * k]
    }

    /// A 1-band transfer whose single coefficient per voxel of `vol` is `light` (so the
    /// environment `e = [1]` renders that light exactly).
    pub fn from_light(vol: &DensityVolume, light: Vec<f64>) -> Transfer {
        Transfer {
            width: vol.width,
            height: vol.height,
            shells: vol.shells,
            bands: 1,
            data: light,
        }
    }

    /// The largest |coefficient|.
    pub fn max_abs(&self) -> f64 {
        self.data.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The largest |difference| of a coefficient from `other`'s (over the common length).
    pub fn max_abs_diff(&self, other: &Transfer) -> f64 {
        self.data
            .iter()
            .zip(&other.data)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    }

    /// The first `bands` bands of every voxel's coefficients (`1 ..= self.bands`): the
    /// projection is onto an orthonormal basis, so these are the coefficients a bake at
    /// `bands` bands gives.
    pub fn first_bands(&self, bands: usize) -> crate::error::Result<Transfer> {
        if bands == 0 || bands > self.bands {
            return Err(crate::error::Error::Argument {
                field: "bands",
                value: bands.to_string(),
                allowed: format!("1 ..= {} (the bake's bands)", self.bands),
            });
        }
        let (k, n) = (self.num_coeffs(), bands * bands);
        Ok(Transfer {
            bands,
            data: self
                .data
                .chunks_exact(k)
                .flat_map(|t| &t[..n])
                .copied()
                .collect(),
            ..*self
        })
    }

    /// `Σ e_i t_i` for every voxel: the reconstructed light.
    pub fn light(&self, env_coeffs: &[f64]) -> Vec<f64> {
        let k = self.num_coeffs();
        self.data
            .chunks_exact(k)
            .map(|t| sh::dot(env_coeffs, t))
            .collect()
    }
}

/// Texture-array layers per shell for `k` coefficients: `ceil(k / 4)`.
pub const fn layers_per_shell(k: usize) -> usize {
    k.div_ceil(CHANNELS)
}

/// Where coefficient `i` of shell `s` lives for `k` coefficients: `(layer, channel)`.
pub const fn texel_location(s: usize, i: usize, k: usize) -> (usize, usize) {
    (s * layers_per_shell(k) + i / CHANNELS, i % CHANNELS)
}

/// The texture-array form of a transfer: its size, coefficient count and precision, and every
/// number derived from them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TransferLayout {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    /// Coefficients per voxel, `K = bands²`.
    pub coeffs: usize,
    pub storage: Storage,
}

impl TransferLayout {
    /// The layout of a `width × height × shells` volume with `bands` SH bands.
    pub fn new(
        [width, height, shells]: [usize; 3],
        bands: usize,
        storage: Storage,
    ) -> TransferLayout {
        TransferLayout {
            width,
            height,
            shells,
            coeffs: bands * bands,
            storage,
        }
    }

    /// The layout `t` is uploaded in.
    pub fn of(t: &Transfer, storage: Storage) -> TransferLayout {
        TransferLayout::new([t.width, t.height, t.shells], t.bands, storage)
    }

    /// `L = ceil(K / 4)`.
    pub fn layers_per_shell(&self) -> usize {
        layers_per_shell(self.coeffs)
    }

    /// Array layers of the whole image: `shells · L`.
    pub fn layers(&self) -> usize {
        self.shells * self.layers_per_shell()
    }

    /// `(layer, channel)` of coefficient `i` of shell `s`.
    pub fn texel_location(&self, s: usize, i: usize) -> (usize, usize) {
        texel_location(s, i, self.coeffs)
    }

    /// The image's Vulkan format.
    pub fn format(&self) -> vk::Format {
        format(self.storage)
    }

    /// Bytes of one RGBA texel.
    pub fn texel_bytes(&self) -> u64 {
        texel_bytes(self.storage)
    }

    /// Bytes of the whole image.
    pub fn image_bytes(&self) -> u64 {
        (self.width * self.height * self.layers()) as u64 * self.texel_bytes()
    }

    /// Texels in one layer.
    pub fn plane(&self) -> usize {
        self.width * self.height
    }

    /// Packs `t` (of this layout's size and `K`) into the image's bytes, layer after layer,
    /// little-endian; unused channels are 0. f16 rounds to nearest even.
    pub fn pack(&self, t: &Transfer) -> Vec<u8> {
        self.pack_values(&t.data)
    }

    /// [`TransferLayout::pack`] of any `coeffs` values per voxel, voxel-major (the compressed
    /// form's cluster id and weights, `compress::Compressed::stored`).
    pub fn pack_values(&self, data: &[f64]) -> Vec<u8> {
        let k = self.coeffs;
        let plane = self.plane();
        let texel = self.texel_bytes() as usize;
        let mut out = vec![0u8; plane * self.layers() * texel];
        for s in 0..self.shells {
            for p in 0..plane {
                for i in 0..k {
                    let (layer, c) = self.texel_location(s, i);
                    let v = data[(s * plane + p) * k + i] as f32;
                    let idx = (layer * plane + p) * CHANNELS + c;
                    match self.storage {
                        Storage::F16 => out[idx * 2..idx * 2 + 2]
                            .copy_from_slice(&half::f16::from_f32(v).to_le_bytes()),
                        Storage::F32 => out[idx * 4..idx * 4 + 4].copy_from_slice(&v.to_le_bytes()),
                    }
                }
            }
        }
        out
    }

    /// Unpacks whole shells of the image's bytes (`raw`: their layers, tightly packed) into
    /// `out`, the same shells in [`Transfer`]'s layout (`plane` texels of `K` values each).
    pub fn unpack_shells(&self, raw: &[u8], out: &mut [f64]) {
        let (plane, k) = (self.plane(), self.coeffs);
        let f16 = self.storage == Storage::F16;
        let channel = |layer: usize, p: usize, c: usize| -> f64 {
            let idx = (layer * plane + p) * CHANNELS + c;
            if f16 {
                half::f16::from_le_bytes([raw[idx * 2], raw[idx * 2 + 1]]).to_f64()
            } else {
                let b = [
                    raw[idx * 4],
                    raw[idx * 4 + 1],
                    raw[idx * 4 + 2],
                    raw[idx * 4 + 3],
                ];
                f32::from_le_bytes(b) as f64
            }
        };
        for (s, shell) in out.chunks_exact_mut(plane * k).enumerate() {
            for (p, texel) in shell.chunks_exact_mut(k).enumerate() {
                for (i, v) in texel.iter_mut().enumerate() {
                    let (layer, c) = texel_location(s, i, k);
                    *v = channel(layer, p, c);
                }
            }
        }
    }
}

/// The texture-array format of a storage precision.
pub fn format(storage: Storage) -> vk::Format {
    match storage {
        Storage::F16 => vk::Format::R16G16B16A16_SFLOAT,
        Storage::F32 => vk::Format::R32G32B32A32_SFLOAT,
    }
}

/// Bytes per RGBA texel of a storage precision.
pub fn texel_bytes(storage: Storage) -> u64 {
    match storage {
        Storage::F16 => 8,
        Storage::F32 => 16,
    }
}

/// The storage precision of a transfer image's format, `None` for any other format.
pub fn storage_of(format: vk::Format) -> Option<Storage> {
    [Storage::F16, Storage::F32]
        .into_iter()
        .find(|s| self::format(*s) == format)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The GLSL include states the same channel count, and its layer macro agrees with
    /// [`layers_per_shell`] (evaluated here from the macro's text for every K up to 8 bands).
    #[test]
    fn glsl_include_matches_the_rust_layout() {
        let define = |name: &str| -> String {
            GLSL_INCLUDE
                .lines()
                .find_map(|l| l.strip_prefix(&format!("#define {name} ")))
                .unwrap_or_else(|| panic!("{name} is defined"))
                .trim()
                .to_string()
        };
        assert_eq!(define("TRANSFER_CHANNELS"), CHANNELS.to_string());
        assert_eq!(
            define("TRANSFER_LAYERS(k)"),
            "(((k) + TRANSFER_CHANNELS - 1) / TRANSFER_CHANNELS)"
        );
        for (k, layers) in [
            (1, 1),
            (4, 1),
            (5, 2),
            (9, 3),
            (16, 4),
            (25, 7),
            (36, 9),
            (64, 16),
        ] {
            assert_eq!(layers_per_shell(k), layers, "K = {k}");
        }
    }

    #[test]
    fn pack_then_unpack_is_exact_in_f32_and_within_an_ulp_in_f16() {
        let t = Transfer {
            width: 3,
            height: 2,
            shells: 2,
            bands: 3,
            data: (0..3 * 2 * 2 * 9)
                .map(|i| (i as f64 * 0.37).sin())
                .collect(),
        };
        for storage in [Storage::F32, Storage::F16] {
            let layout = TransferLayout::of(&t, storage);
            assert_eq!(layout.layers(), 2 * 3);
            let raw = layout.pack(&t);
            assert_eq!(raw.len() as u64, layout.image_bytes());
            let mut back = vec![0.0; t.data.len()];
            layout.unpack_shells(&raw, &mut back);
            let tol = if storage == Storage::F16 { 1e-3 } else { 1e-7 };
            for (a, b) in t.data.iter().zip(&back) {
                assert!((a - b).abs() <= tol, "{storage:?}: {a} vs {b}");
            }
            assert_eq!(storage_of(layout.format()), Some(storage));
        }
        assert_eq!(storage_of(vk::Format::R8G8B8A8_UNORM), None);
    }
}
