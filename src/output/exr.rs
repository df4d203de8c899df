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
//!
//! # Compressed layout
//! A transfer in clustered-PCA form ([`crate::compress`]; [`write_compressed`]) has the same
//! shell layers, each with the channels `density`, `cluster` (the voxel's cluster id, an
//! integer in f32) and `w00` … `w{M−1}` (its weights), and one more layer, `clusters`, of
//! `K × C·(M + 1)` pixels with one f32 channel `v`: pixel row `c·(M + 1) + j` is cluster `c`'s
//! mean (`j = 0`) or its basis vector `j`, its `K` coefficients along the row. `K`, `C` and `M`
//! follow from the sizes and the channel count.

use std::path::Path;

use exr::prelude::*;

use crate::compress::{ClusterTable, Compressed};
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
    let layers = shell_layers(vol, k, &|i| coeff_channel(i, k), &|v, i| {
        transfer.data[v * k + i] as f32
    });
    write_layers(path, vol, layers)
}

/// The shell layers: `density` and `values` channels named by `name`, channel `i` of voxel
/// `v` (in [`DensityVolume::index`] order) being `value(v, i)`.
fn shell_layers(
    vol: &DensityVolume,
    values: usize,
    name: &dyn Fn(usize) -> String,
    value: &(dyn Fn(usize, usize) -> f32 + Sync),
) -> Vec<Layer<AnyChannels<FlatSamples>>> {
    let plane = vol.width * vol.height;
    let size = Vec2(vol.width, vol.height);
    (0..vol.shells)
        .map(|s| {
            let mut channels = SmallVec::<[AnyChannel<FlatSamples>; 4]>::new();
            channels.push(AnyChannel::new(
                "density",
                FlatSamples::F32(vol.shell(s).to_vec()),
            ));
            for i in 0..values {
                let vals = (0..plane).map(|p| value(s * plane + p, i)).collect();
                channels.push(AnyChannel::new(name(i).as_str(), FlatSamples::F32(vals)));
            }
            Layer::new(
                size,
                LayerAttributes::named(shell_layer(s, vol.shells).as_str()),
                ENCODING,
                AnyChannels::sort(channels),
            )
        })
        .collect()
}

/// Writes `layers` (the display window the volume's tile) to `path`, atomically.
fn write_layers(
    path: &Path,
    vol: &DensityVolume,
    layers: Vec<Layer<AnyChannels<FlatSamples>>>,
) -> Result<()> {
    let size = Vec2(vol.width, vol.height);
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

/// A layer's name (empty without one).
fn layer_name(l: &Layer<AnyChannels<FlatSamples>>) -> String {
    l.attributes
        .layer_name
        .as_ref()
        .map(|t| t.to_string())
        .unwrap_or_default()
}

/// Channel `n` of a layer as f32 values, if it has one.
fn channel(l: &Layer<AnyChannels<FlatSamples>>, n: &str) -> Option<Vec<f32>> {
    l.channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == n)
        .map(|c| c.sample_data.values_as_f32().collect())
}

/// Every layer and channel of the EXR at `path`.
fn read_all(path: &Path) -> Result<Image<Layers<AnyChannels<FlatSamples>>>> {
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| Error::Exr {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}

/// Reads a file written by [`write_bake`], looking channels up by name.
pub fn read_bake(path: &Path) -> Result<BakeFile> {
    let err = |message: String| Error::Exr {
        path: path.to_path_buf(),
        message,
    };
    let image = read_all(path)?;
    if image
        .layer_data
        .iter()
        .any(|l| layer_name(l) == CLUSTERS_LAYER)
    {
        return Err(err(
            "a compressed bake (it has a `clusters` layer): read it with read_compressed".into(),
        ));
    }
    let mut shells = Vec::new();
    let (mut width, mut height) = (0, 0);
    for layer in &image.layer_data {
        let name = layer_name(layer);
        width = layer.size.0;
        height = layer.size.1;
        let find = |n: &str| channel(layer, n);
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

/// Channel name of weight `j` out of `m`.
pub fn weight_channel(j: usize, m: usize) -> String {
    let digits = (m.saturating_sub(1)).to_string().len().max(2);
    format!("w{j:0digits$}")
}

/// The name of the cluster table's layer in a compressed file.
pub const CLUSTERS_LAYER: &str = "clusters";

/// Writes `vol` and the compressed transfer `c` (same dimensions) to `path`, atomically, in the
/// compressed layout (module note). The same arguments give the same bytes.
pub fn write_compressed(path: &Path, vol: &DensityVolume, c: &Compressed) -> Result<()> {
    if (vol.width, vol.height, vol.shells) != (c.width, c.height, c.shells) {
        return Err(Error::Argument {
            field: "compressed transfer dimensions",
            value: format!("{}×{}×{}", c.width, c.height, c.shells),
            allowed: format!("the volume's {}×{}×{}", vol.width, vol.height, vol.shells),
        });
    }
    let m = c.weights;
    let name = |i: usize| match i {
        0 => "cluster".to_string(),
        i => weight_channel(i - 1, m),
    };
    let value = |v: usize, i: usize| match i {
        0 => c.ids[v] as f32,
        i => c.w[v * m + i - 1] as f32,
    };
    let mut layers = shell_layers(vol, m + 1, &name, &value);
    let t = &c.table;
    let table = AnyChannel::new(
        "v",
        FlatSamples::F32(t.data.iter().map(|&x| x as f32).collect()),
    );
    layers.push(Layer::new(
        Vec2(t.coeffs, t.clusters * (m + 1)),
        LayerAttributes::named(CLUSTERS_LAYER),
        ENCODING,
        AnyChannels::sort(SmallVec::from_vec(vec![table])),
    ));
    write_layers(path, vol, layers)
}

/// A compressed bake read back from a file written by [`write_compressed`].
#[derive(Clone, Debug)]
pub struct CompressedFile {
    /// Per shell its density, `width × height` values.
    pub density: Vec<Vec<f32>>,
    /// The transfer (ids, weights and table as f32 values widened to f64).
    pub compressed: Compressed,
}

/// Reads a file written by [`write_compressed`], looking channels up by name; a file of another
/// layout is an error naming what is missing.
pub fn read_compressed(path: &Path) -> Result<CompressedFile> {
    let err = |message: String| Error::Exr {
        path: path.to_path_buf(),
        message,
    };
    let image = read_all(path)?;
    let is_table = |l: &Layer<AnyChannels<FlatSamples>>| layer_name(l) == CLUSTERS_LAYER;
    let table_layer = image
        .layer_data
        .iter()
        .find(|l| is_table(l))
        .ok_or_else(|| {
            err(format!(
                "no `{CLUSTERS_LAYER}` layer: not a compressed bake"
            ))
        })?;
    let shells: Vec<_> = image.layer_data.iter().filter(|l| !is_table(l)).collect();
    let first = shells
        .first()
        .ok_or_else(|| err("no shell layers".into()))?;
    let (width, height) = (first.size.0, first.size.1);
    // density, cluster and the M weights.
    let m = first.channel_data.list.len().saturating_sub(2);
    let (k, rows) = (table_layer.size.0, table_layer.size.1);
    let bands = (k as f64).sqrt().round() as usize;
    if bands * bands != k || rows % (m + 1) != 0 {
        return Err(err(format!(
            "the `{CLUSTERS_LAYER}` layer is {k} × {rows}: not bands² × clusters·{}",
            m + 1
        )));
    }
    let data = channel(table_layer, "v")
        .ok_or_else(|| err(format!("layer `{CLUSTERS_LAYER}` has no `v` channel")))?;
    let clusters = rows / (m + 1);
    let (mut density, mut ids, mut w) = (vec![], vec![], vec![0.0; 0]);
    for layer in &shells {
        let name = layer_name(layer);
        if (layer.size.0, layer.size.1) != (width, height) {
            return Err(err(format!("layer {name} is not {width} × {height}")));
        }
        let get = |n: &str| {
            channel(layer, n).ok_or_else(|| err(format!("layer {name} has no `{n}` channel")))
        };
        density.push(get("density")?);
        let weights: Vec<Vec<f32>> = (0..m)
            .map(|j| get(&weight_channel(j, m)))
            .collect::<Result<_>>()?;
        for (p, &id) in get("cluster")?.iter().enumerate() {
            if !(id >= 0.0 && (id as usize) < clusters && id.fract() == 0.0) {
                return Err(err(format!(
                    "layer {name}: cluster id {id} is not an integer in 0 .. {clusters}"
                )));
            }
            ids.push(id as u32);
            w.extend(weights.iter().map(|c| c[p] as f64));
        }
    }
    let shells = density.len();
    Ok(CompressedFile {
        density,
        compressed: Compressed {
            width,
            height,
            shells,
            bands,
            clusters,
            weights: m,
            table: ClusterTable {
                clusters,
                weights: m,
                coeffs: k,
                data: data.iter().map(|&x| x as f64).collect(),
            },
            ids,
            w,
        },
    })
}
