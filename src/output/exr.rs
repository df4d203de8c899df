//! The baked volume as a multi-layer OpenEXR file.
//!
//! # Layout
//! * One layer (EXR part) per shell, named `shell00`, `shell01`, … (two digits at least,
//!   more when there are over 100 shells); shell 0 is at the skin.
//! * Each layer is `width × height` pixels, row `y` of the tile at pixel row `y`.
//! * Channels, all f32: `density` (ρ in `[0, 1]`) and `t00` … `t{K−1}`, the SH transfer
//!   coefficients `t_i = ∫ T Y_i dω` with `i = l(l+1) + m` (see [`crate::sh`]). EXR stores
//!   channels sorted by name; readers look them up by name.
//! * Units: positions in texels (`texel_size` world units each) and shells
//!   (`shell_spacing` world units each); `t_i` is dimensionless (steradian-weighted
//!   transmittance), so `Σ e_i t_i` has the units of the environment's radiance × sr.

use std::path::Path;

use exr::prelude::*;

use crate::error::{Error, Result};
use crate::fur::DensityVolume;
use crate::transfer::Transfer;

/// Channel name of coefficient `i` out of `k`.
pub fn coeff_channel(i: usize, k: usize) -> String {
    let digits = (k.saturating_sub(1)).to_string().len().max(2);
    format!("t{i:0digits$}")
}

/// Layer name of shell `s` out of `shells`.
pub fn shell_layer(s: usize, shells: usize) -> String {
    let digits = (shells.saturating_sub(1)).to_string().len().max(2);
    format!("shell{s:0digits$}")
}

/// How each layer (and each probe or frame written as EXR, `light::probe::write_rgb`) is
/// stored: the exr crate's `FAST_LOSSLESS` (RLE in 64 × 64 tiles) with the tiles in increasing
/// order. The crate compresses tiles in parallel, and with its default
/// unspecified order it writes them as they finish, so the same bake gave different bytes
/// from one write to the next; in increasing order it sorts them first.
pub(crate) const ENCODING: Encoding = Encoding {
    line_order: LineOrder::Increasing,
    ..Encoding::FAST_LOSSLESS
};

/// Writes `vol` and `transfer` (same dimensions) to `path`, atomically. The same arguments
/// give the same bytes.
pub fn write_bake(path: &Path, vol: &DensityVolume, transfer: &Transfer) -> Result<()> {
    if (vol.width, vol.height, vol.shells) != (transfer.width, transfer.height, transfer.shells) {
        return Err(Error::Argument {
            field: "transfer dimensions",
            value: format!("{}×{}×{}", transfer.width, transfer.height, transfer.shells),
            allowed: format!("the volume's {}×{}×{}", vol.width, vol.height, vol.shells),
        });
    }
    let k = transfer.num_coeffs();
    let plane = vol.width * vol.height;
    let size = Vec2(vol.width, vol.height);
    let layers: Vec<Layer<AnyChannels<FlatSamples>>> = (0..vol.shells)
        .map(|s| {
            let mut channels = SmallVec::<[AnyChannel<FlatSamples>; 4]>::new();
            channels.push(AnyChannel::new(
                "density",
                FlatSamples::F32(vol.shell(s).to_vec()),
            ));
            for i in 0..k {
                let vals = (0..plane)
                    .map(|p| transfer.data[(s * plane + p) * k + i] as f32)
                    .collect();
                channels.push(AnyChannel::new(
                    coeff_channel(i, k).as_str(),
                    FlatSamples::F32(vals),
                ));
            }
            Layer::new(
                size,
                LayerAttributes::named(shell_layer(s, vol.shells).as_str()),
                ENCODING,
                AnyChannels::sort(channels),
            )
        })
        .collect();
    let image = Image::from_layers(
        ImageAttributes::new(IntegerBounds::from_dimensions(size)),
        layers,
    );
    super::write_atomic(path, |tmp| {
        image.write().to_file(tmp).map_err(|e| Error::Exr {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    })
}

/// A baked volume read back from a file written by [`write_bake`].
#[derive(Clone, Debug)]
pub struct BakeFile {
    pub width: usize,
    pub height: usize,
    /// Per shell: `(layer name, density, coefficients channel-major [i][pixel])`.
    pub shells: Vec<(String, Vec<f32>, Vec<Vec<f32>>)>,
}

/// Reads a file written by [`write_bake`], looking channels up by name.
pub fn read_bake(path: &Path) -> Result<BakeFile> {
    let err = |message: String| Error::Exr {
        path: path.to_path_buf(),
        message,
    };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| err(e.to_string()))?;
    let mut shells = Vec::new();
    let (mut width, mut height) = (0, 0);
    for layer in &image.layer_data {
        let name = layer
            .attributes
            .layer_name
            .as_ref()
            .map(|t| t.to_string())
            .unwrap_or_default();
        width = layer.size.0;
        height = layer.size.1;
        let find = |n: &str| {
            layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == n)
                .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
        };
        let density =
            find("density").ok_or_else(|| err(format!("layer {name} has no `density` channel")))?;
        let k = layer.channel_data.list.len() - 1;
        let mut coeffs = Vec::with_capacity(k);
        for i in 0..k {
            let c = coeff_channel(i, k);
            coeffs.push(find(&c).ok_or_else(|| err(format!("layer {name} has no `{c}` channel")))?);
        }
        shells.push((name, density, coeffs));
    }
    Ok(BakeFile {
        width,
        height,
        shells,
    })
}
