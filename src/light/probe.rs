//! Lat-long HDR light probes: loading (OpenEXR or Radiance .hdr), a generated licence-clean
//! sky, and the solid-angle-weighted SH projection.
//!
//! # Mapping
//! Pixel `(i, j)` of a `W × H` probe covers azimuth `φ ∈ [2πi/W, 2π(i+1)/W)` (φ = atan2(y, x))
//! and polar angle `θ ∈ [πj/H, π(j+1)/H)` from +z, so row 0 is straight up. Its solid angle
//! is exactly `(2π/W)·(cos θ_j − cos θ_{j+1})`, which the projection uses as the weight; the
//! weights sum to 4π. Probes are reduced to luminance (Rec. 709 weights): the transfer is
//! scalar and the fur's colour comes from the scene.

use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::Error as FurError;

/// Largest probe accepted (pixels per side).
pub const MAX_PROBE_SIDE: usize = 16384;
/// Largest probe file read (bytes): a 16384 × 8192 RGBA f32 image, uncompressed, with room.
pub const MAX_PROBE_FILE_BYTES: u64 = 3 << 30;

/// The two probe file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbeFormat {
    /// OpenEXR (any compression the `exr` crate reads); the first RGBA layer.
    Exr,
    /// Radiance RGBE (`.hdr`).
    Hdr,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    pub width: usize,
    pub height: usize,
    /// Luminance, row-major from the top row (θ = 0).
    pub data: Vec<f32>,
}

fn luminance(r: f32, g: f32, b: f32) -> f32 {
    0.2126 * r + 0.7152 * g + 0.0722 * b
}

impl Probe {
    /// Builds a probe from RGB (or luminance, `channels = 1`) values, checking size and values.
    pub fn from_rgb(width: usize, height: usize, rgb: &[f32], origin: &str) -> Result<Probe> {
        let bad = |field: &str, value: String, allowed: &str| Error::SceneField {
            origin: origin.into(),
            field: field.into(),
            value,
            allowed: allowed.into(),
        };
        if width == 0 || height == 0 || width > MAX_PROBE_SIDE || height > MAX_PROBE_SIDE {
            return Err(bad(
                "probe size",
                format!("{width}×{height}"),
                &format!("1 ..= {MAX_PROBE_SIDE} pixels per side"),
            ));
        }
        if rgb.len() != width * height * 3 {
            return Err(bad(
                "probe data",
                format!("{} values", rgb.len()),
                "width × height × 3",
            ));
        }
        let mut data = Vec::with_capacity(width * height);
        for (i, p) in rgb.chunks_exact(3).enumerate() {
            let l = luminance(p[0], p[1], p[2]);
            if !l.is_finite() || p.iter().any(|c| *c < 0.0 || !c.is_finite()) {
                return Err(bad(
                    &format!("probe pixel ({}, {})", i % width, i / width),
                    format!("{p:?}"),
                    "finite and >= 0 in every channel",
                ));
            }
            data.push(l);
        }
        Ok(Probe {
            width,
            height,
            data,
        })
    }

    /// Loads a lat-long probe from `.exr` or `.hdr` (by extension). The file is read whole
    /// (at most [`MAX_PROBE_FILE_BYTES`]) and decoded by [`Probe::decode`].
    pub fn load(path: &Path) -> Result<Probe> {
        let origin = path.display().to_string();
        if path.is_dir() {
            return Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a directory, expected a probe file",
                ),
            ));
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let format = match ext.as_deref() {
            Some("exr") => ProbeFormat::Exr,
            Some("hdr") => ProbeFormat::Hdr,
            _ => {
                return Err(Error::SceneField {
                    origin,
                    field: "environment.probe".into(),
                    value: path.display().to_string(),
                    allowed: "a .exr or .hdr file".into(),
                })
            }
        };
        let size = std::fs::metadata(path)
            .map_err(|e| Error::io(path, e))?
            .len();
        if size > MAX_PROBE_FILE_BYTES {
            return Err(Error::TooLarge {
                what: "a light probe file",
                field: format!("environment.probe ({origin})"),
                needed: size,
                limit: MAX_PROBE_FILE_BYTES,
                unit: "bytes",
            });
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Probe::decode(&bytes, format, &origin)
    }

    /// Decodes a lat-long probe from the bytes of an `.exr` or `.hdr` file. `origin` names the
    /// file in errors. Every failure is an error (never a panic): a corrupt or truncated file,
    /// a side over [`MAX_PROBE_SIDE`] (checked from the header, before any pixel is
    /// allocated), or a value that is not finite and ≥ 0.
    pub fn decode(bytes: &[u8], format: ProbeFormat, origin: &str) -> Result<Probe> {
        let path = std::path::PathBuf::from(origin);
        let too_big = |w: usize, h: usize| Error::SceneField {
            origin: origin.into(),
            field: "environment.probe".into(),
            value: format!("{w}×{h} pixels"),
            allowed: format!("1 ..= {MAX_PROBE_SIDE} pixels per side"),
        };
        match format {
            ProbeFormat::Exr => {
                use exr::prelude::*;
                let exr_err = |e: exr::error::Error| FurError::Exr {
                    path: path.clone(),
                    message: e.to_string(),
                };
                let meta =
                    exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
                        .map_err(exr_err)?;
                for h in &meta.headers {
                    let (w, hh) = (h.layer_size.width(), h.layer_size.height());
                    if w == 0 || hh == 0 || w > MAX_PROBE_SIDE || hh > MAX_PROBE_SIDE {
                        return Err(too_big(w, hh));
                    }
                }
                let image = read()
                    .no_deep_data()
                    .largest_resolution_level()
                    .rgba_channels(
                        |res, _| {
                            (
                                res.width(),
                                res.height(),
                                vec![0.0f32; res.width() * res.height() * 3],
                            )
                        },
                        |(w, _, px): &mut (usize, usize, Vec<f32>),
                         pos: Vec2<usize>,
                         (r, g, b, _a): (f32, f32, f32, f32)| {
                            let i = (pos.y() * *w + pos.x()) * 3;
                            if let Some(p) = px.get_mut(i..i + 3) {
                                p.copy_from_slice(&[r, g, b]);
                            }
                        },
                    )
                    .first_valid_layer()
                    .all_attributes()
                    .from_buffered(std::io::Cursor::new(bytes))
                    .map_err(exr_err)?;
                let (w, h, px) = image.layer_data.channel_data.pixels;
                Probe::from_rgb(w, h, &px, origin)
            }
            ProbeFormat::Hdr => {
                let mut reader = image::ImageReader::with_format(
                    std::io::Cursor::new(bytes),
                    image::ImageFormat::Hdr,
                );
                let mut limits = image::Limits::default();
                limits.max_image_width = Some(MAX_PROBE_SIDE as u32);
                limits.max_image_height = Some(MAX_PROBE_SIDE as u32);
                reader.limits(limits);
                let img = reader.decode().map_err(|e| Error::Image {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                let rgb = img.to_rgb32f();
                Probe::from_rgb(
                    rgb.width() as usize,
                    rgb.height() as usize,
                    rgb.as_raw(),
                    origin,
                )
            }
        }
    }

    pub fn pixel_direction(&self, i: usize, j: usize) -> DVec3 {
        let phi = (i as f64 + 0.5) / self.width as f64 * std::f64::consts::TAU;
        let theta = (j as f64 + 0.5) / self.height as f64 * std::f64::consts::PI;
        DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    /// Exact solid angle of a pixel in row `j`.
    pub fn pixel_solid_angle(&self, j: usize) -> f64 {
        let h = self.height as f64;
        let (t0, t1) = (
            std::f64::consts::PI * j as f64 / h,
            std::f64::consts::PI * (j + 1) as f64 / h,
        );
        std::f64::consts::TAU / self.width as f64 * (t0.cos() - t1.cos())
    }

    /// Nearest-pixel luminance toward `d` (a unit vector).
    pub fn lookup(&self, d: DVec3) -> f64 {
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU);
        let i = ((phi / std::f64::consts::TAU * self.width as f64) as usize).min(self.width - 1);
        let j = ((theta / std::f64::consts::PI * self.height as f64) as usize).min(self.height - 1);
        self.data[j * self.width + i] as f64
    }
}

/// A generated, licence-clean sky probe (furprt's own data): a horizon-to-zenith gradient,
/// a darker ground, and a small bright sun at 40° elevation, azimuth 30°. RGB, row-major.
pub fn generated_sky(width: usize, height: usize) -> Vec<f32> {
    let sun = {
        let (el, az) = (40f64.to_radians(), 30f64.to_radians());
        DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    };
    let probe = Probe {
        width,
        height,
        data: vec![],
    };
    let mut out = Vec::with_capacity(width * height * 3);
    for j in 0..height {
        for i in 0..width {
            let d = probe.pixel_direction(i, j);
            let (mut r, mut g, mut b) = if d.z >= 0.0 {
                let t = d.z;
                (0.6 - 0.35 * t, 0.75 - 0.3 * t, 1.0 - 0.1 * t)
            } else {
                (0.25, 0.2, 0.15)
            };
            let c = d.dot(sun);
            if c > 0.995 {
                let s = 40.0 * ((c - 0.995) / 0.005);
                r += s;
                g += 0.95 * s;
                b += 0.85 * s;
            }
            out.extend_from_slice(&[r as f32, g as f32, b as f32]);
        }
    }
    out
}

/// Writes RGB data as a Radiance .hdr (by extension `.hdr`) or an OpenEXR file, atomically.
pub fn write_rgb(path: &Path, width: usize, height: usize, rgb: &[f32]) -> Result<()> {
    let is_hdr = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("hdr"));
    crate::output::write_atomic(path, |tmp| {
        if is_hdr {
            let img = image::Rgb32FImage::from_raw(width as u32, height as u32, rgb.to_vec())
                .ok_or_else(|| Error::Image {
                    path: path.to_path_buf(),
                    message: "pixel buffer does not match the size".into(),
                })?;
            image::DynamicImage::ImageRgb32F(img)
                .save_with_format(tmp, image::ImageFormat::Hdr)
                .map_err(|e| Error::Image {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })
        } else {
            use exr::prelude::{Image, SpecificChannels, Vec2, WritableImage};
            // Tiles in increasing order, so a write is the same bytes every time
            // (`output::exr::ENCODING`).
            let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
                let i = (y * width + x) * 3;
                (rgb[i], rgb[i + 1], rgb[i + 2])
            });
            Image::from_encoded_channels((width, height), crate::output::exr::ENCODING, channels)
                .write()
                .to_file(tmp)
                .map_err(|e| FurError::Exr {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })
        }
    })
}
