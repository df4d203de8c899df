//! Length, density and colour maps over a mesh's UVs on the machine's Vulkan device (lavapipe
//! in CI), validation on: white maps change no bit, black length or density maps leave bare
//! skin, grey ones give the closed-form transmittance, and the colour map scales the albedo.

mod common;

use common::{shoot_mesh, MeshShot};
use furprt::fur::DensityVolume;
use furprt::mesh::Mesh;
use furprt::render::camera::Camera;
use furprt::render::{Frame, MeshSurface, Mode, Surface, SurfaceMaps};
use furprt::transfer::Transfer;
use glam::Vec3;
use image::{GrayImage, Luma, Rgb, RgbImage};

const S: usize = 8;
const SIZE: u32 = 48;

fn shell_density(s: usize) -> f32 {
    0.1 + 0.05 * s as f32
}

/// An 8×8×8 tile, density constant over each shell, light 1 + s.
fn volume() -> (DensityVolume, Transfer) {
    let mut vol = DensityVolume::filled(8, 8, S, 1.0, 0.5, 0.0);
    let mut light = vec![0.0; vol.voxels()];
    for s in 0..S {
        vol.data[s * 64..(s + 1) * 64].fill(shell_density(s));
        light[s * 64..(s + 1) * 64].fill(1.0 + s as f64);
    }
    let t = Transfer::from_light(&vol, light);
    (vol, t)
}

/// A 20×20 plane (one tile across) seen from straight above, so that it fills the view and
/// every ray crosses every shell once; fur and skin colours as given.
fn shoot(maps: SurfaceMaps<'_>, mode: Mode, fur: [f32; 3], skin: [f32; 3]) -> Frame {
    let (vol, t) = volume();
    let mesh = Mesh::plane(10.0, 4).unwrap();
    let camera = Camera {
        position: Vec3::new(0.0, -1e-3, 40.0),
        target: Vec3::ZERO,
        fov_deg: 20.0,
    };
    let surface = Surface::Mesh(MeshSurface {
        mesh: &mesh,
        uv_repeat: [1.0, 1.0],
        fins: false,
        smooth_extrusion: true,
        maps,
        dynamics: None,
    });
    let shot = MeshShot {
        camera,
        mode,
        fur_height: 4.0,
        colours: [fur, skin],
        fins: None,
        lod: 0,
    };
    shoot_mesh(&vol, &t, surface, SIZE, &shot)
}

fn grey(v: u8) -> GrayImage {
    GrayImage::from_pixel(16, 16, Luma([v]))
}

const FUR: [f32; 3] = [1.0, 0.8, 0.6];
const SKIN: [f32; 3] = [0.1, 0.2, 0.3];

#[test]
fn white_maps_change_no_bit() {
    let (l, d, c) = (
        grey(255),
        grey(255),
        RgbImage::from_pixel(8, 8, Rgb([255; 3])),
    );
    for mode in Mode::ALL {
        let maps = SurfaceMaps {
            length: Some(&l),
            density: Some(&d),
            colour: Some(&c),
        };
        let with = shoot(maps, mode, FUR, SKIN);
        let without = shoot(SurfaceMaps::default(), mode, FUR, SKIN);
        assert!(with == without, "{mode:?}: white maps change the image");
        // And the fur is there: not every pixel is the skin.
        assert!(with
            .rgba
            .chunks_exact(4)
            .any(|p| (p[0] - SKIN[0]).abs() > 0.05));
    }
}

#[test]
fn a_black_length_or_density_map_shows_bare_skin() {
    let black = grey(0);
    for mode in Mode::ALL {
        for maps in [
            SurfaceMaps {
                length: Some(&black),
                ..Default::default()
            },
            SurfaceMaps {
                density: Some(&black),
                ..Default::default()
            },
        ] {
            let f = shoot(maps, mode, FUR, SKIN);
            // The skin as the RGBA16F target stores it (f16: within 2⁻¹⁰).
            for p in f.rgba.chunks_exact(4) {
                for (c, want) in p.iter().zip(SKIN) {
                    assert!((c - want).abs() <= want * 2f32.powi(-10), "{mode:?}: {p:?}");
                }
            }
        }
    }
}

/// Black fur over white skin: a pixel is the transmittance. A density map D scales every
/// alpha (Π (1 − D α_s)); a length map L compresses the fur (Π (1 − α_s)^L). D = L = 128/255.
#[test]
fn grey_maps_give_the_closed_form_transmittance() {
    let half = grey(128);
    let v = 128.0 / 255.0;
    let density: f64 = (0..S).map(|s| 1.0 - v * shell_density(s) as f64).product();
    let length: f64 = (0..S)
        .map(|s| (1.0 - shell_density(s) as f64).powf(v))
        .product();
    for (name, maps, want) in [
        (
            "density",
            SurfaceMaps {
                density: Some(&half),
                ..Default::default()
            },
            density,
        ),
        (
            "length",
            SurfaceMaps {
                length: Some(&half),
                ..Default::default()
            },
            length,
        ),
    ] {
        let f = shoot(maps, Mode::Floor, [0.0; 3], [1.0; 3]);
        let worst = f
            .rgba
            .chunks_exact(4)
            .map(|p| (p[0] as f64 - want).abs())
            .fold(0.0, f64::max);
        eprintln!("{name} map 128/255: transmittance {want:.5}, worst difference {worst:.1e}");
        // One f16 ulp per blend (round toward zero on llvmpipe), plus the 8-bit map.
        assert!(
            worst <= (S + 1) as f64 * 2f64.powi(-10) * want + 1e-4,
            "{name}: {worst}"
        );
    }
}

/// A colour map (128, 255, 255) scales the fur's red by its sRGB decoding (0.2158) and leaves
/// green and blue alone, bit for bit; over a black skin the whole pixel is fur.
#[test]
fn the_colour_map_multiplies_the_albedo() {
    let c = RgbImage::from_pixel(4, 4, Rgb([128, 255, 255]));
    let maps = SurfaceMaps {
        colour: Some(&c),
        ..Default::default()
    };
    let srgb = 128.0f64 / 255.0;
    let factor = ((srgb + 0.055) / 1.055).powf(2.4);
    for mode in Mode::ALL {
        let with = shoot(maps, mode, FUR, [0.0; 3]);
        let without = shoot(SurfaceMaps::default(), mode, FUR, [0.0; 3]);
        let mut worst = 0.0f64;
        for (a, b) in with.rgba.chunks_exact(4).zip(without.rgba.chunks_exact(4)) {
            assert_eq!(&a[1..], &b[1..], "{mode:?}: green, blue or alpha changed");
            worst = worst.max((a[0] as f64 - factor * b[0] as f64).abs() / (b[0] as f64).max(1e-3));
        }
        eprintln!("{mode:?}: red scaled by {factor:.4}, worst relative difference {worst:.1e}");
        assert!(worst < 1e-2, "{mode:?}: {worst}");
    }
}

/// A density map of alternating black and white texels, 192 a side over the plane, 4 texels
/// to a pixel: filtered (its mip chain, `MeshRendererDesc::filter` with mips), every pixel
/// reads the map's mean, so the frame is the frame of a uniform map of that mean (128 of
/// 255, within its 0.4 %); unfiltered, a pixel reads one point of the pattern and the frame
/// is far from it, which shows the test can fail. The mesh's bound counts the map's texels,
/// so these frames are not drawn by the level-zero shells.
#[test]
fn a_minified_map_is_filtered_to_its_mean() {
    use furprt::render::{Filter, OffscreenOptions};
    let checker = GrayImage::from_fn(192, 192, |x, y| {
        Luma([if (x + y) % 2 == 0 { 255 } else { 0 }])
    });
    let mean = GrayImage::from_pixel(192, 192, Luma([128]));
    let (vol, t) = volume();
    let mesh = Mesh::plane(10.0, 4).unwrap();
    let shot_with = |map: &GrayImage, filter: Filter| {
        let surface = Surface::Mesh(MeshSurface {
            mesh: &mesh,
            uv_repeat: [1.0, 1.0],
            fins: false,
            smooth_extrusion: true,
            maps: SurfaceMaps {
                density: Some(map),
                ..Default::default()
            },
            dynamics: None,
        });
        let shot = MeshShot {
            camera: Camera {
                position: Vec3::new(0.0, -1e-3, 40.0),
                target: Vec3::ZERO,
                fov_deg: 20.0,
            },
            mode: Mode::Floor,
            fur_height: 4.0,
            colours: [FUR, SKIN],
            fins: None,
            lod: 0,
        };
        let options = OffscreenOptions {
            filter,
            ..Default::default()
        };
        common::shoot_mesh_with(&vol, &t, surface, SIZE, &shot, options)
    };
    let diff = |a: &Frame, b: &Frame| {
        let d: f32 = a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).sum();
        let m: f32 = b.rgba.iter().sum();
        d / m
    };
    for filter in [Filter::Prefiltered, Filter::Mip, Filter::None] {
        let d = diff(&shot_with(&checker, filter), &shot_with(&mean, filter));
        println!(
            "{filter:?}: the checker's frame against the mean's: {:.3} % of the mean",
            100.0 * d
        );
        if filter == Filter::None {
            assert!(d > 0.015, "{filter:?}: {d}");
        } else {
            assert!(d < 0.002, "{filter:?}: {d}");
        }
    }
}
