//! The PNG contact sheet of a baked volume: for every shell, its density (grey) beside the
//! light reaching it (warm false colour), shells in reading order from the skin (top left)
//! to the tips.
//!
//! Density maps `[0, 1]` to black–white. Light is divided by the largest value in the
//! volume and encoded with the sRGB curve, so the sheet shows relative light; the numbers
//! themselves are in the EXR from `furprt bake`.

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::error::{Error, Result};
use crate::fur::DensityVolume;

/// Layout of the sheet.
#[derive(Clone, Copy, Debug)]
pub struct SheetDesc {
    /// Pixels per texel.
    pub scale: u32,
    /// Shell pairs per row.
    pub columns: u32,
    /// Gap between tiles, in pixels.
    pub gap: u32,
}

impl Default for SheetDesc {
    fn default() -> Self {
        SheetDesc {
            scale: 2,
            columns: 4,
            gap: 4,
        }
    }
}

fn srgb(v: f64) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Renders the sheet. `light` has one value per voxel, indexed like the volume.
pub fn render_sheet(vol: &DensityVolume, light: &[f64], desc: &SheetDesc) -> Result<RgbImage> {
    if light.len() != vol.voxels() {
        return Err(Error::Argument {
            field: "light",
            value: light.len().to_string(),
            allowed: format!("one value per voxel ({})", vol.voxels()),
        });
    }
    let sc = desc.scale.max(1);
    let (tw, th) = (vol.width as u32 * sc, vol.height as u32 * sc);
    let cols = desc.columns.max(1);
    let rows = (vol.shells as u32).div_ceil(cols);
    let cell_w = 2 * tw + desc.gap;
    let img_w = cols * cell_w + desc.gap * 2 + (cols - 1) * desc.gap;
    let img_h = rows * (th + desc.gap) + desc.gap;
    let mut img = RgbImage::from_pixel(img_w, img_h, Rgb([40, 40, 48]));
    let lmax = light.iter().cloned().fold(0.0f64, f64::max).max(1e-300);
    for s in 0..vol.shells {
        let (c, r) = (s as u32 % cols, s as u32 / cols);
        let ox = desc.gap + c * (cell_w + desc.gap);
        let oy = desc.gap + r * (th + desc.gap);
        for y in 0..vol.height {
            for x in 0..vol.width {
                let i = vol.index(x, y, s);
                let d = srgb(vol.data[i] as f64);
                let l = light[i] / lmax;
                let lc = Rgb([srgb(l), srgb(l * 0.85), srgb(l * 0.6)]);
                for sy in 0..sc {
                    for sx in 0..sc {
                        let px = ox + x as u32 * sc + sx;
                        let py = oy + y as u32 * sc + sy;
                        img.put_pixel(px, py, Rgb([d, d, d]));
                        img.put_pixel(px + tw + desc.gap, py, lc);
                    }
                }
            }
        }
    }
    Ok(img)
}

/// Writes the sheet as PNG, atomically.
pub fn write_sheet(path: &Path, img: &RgbImage) -> Result<()> {
    super::write_atomic(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::Image {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    })
}
