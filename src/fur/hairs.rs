//! Procedural hairs (paper §2.1): a tapered width and a parabolic curl in a random direction.
//!
//! A hair is rooted on the skin (`z = 0`) at a uniformly random point of the tile and rises
//! along `z`. At height `z` (world units) it has
//! * centre `root + dir · κ z²/2` (the parabola; `dir` a random unit vector in the tile plane,
//!   `κ` the curvature in 1/world units, offsets converted to texels by the texel size),
//! * diameter `w0 · (1 − (1 − tip)·z/L)`, a linear taper from the base width `w0` to
//!   `tip · w0` at its length `L`.
//!
//! Each layer draws its hairs from its own seeded stream (`Rng::new(seed, layer index)`),
//! in a fixed order of draws per hair, so adding a layer never changes the hairs of another.

use crate::rng::Rng;
use crate::scene::{LayerDesc, Scene};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hair {
    /// Root position in texels, in `[0, width) × [0, height)`.
    pub root: [f64; 2],
    /// Base diameter in texels.
    pub base_width: f64,
    /// Length in world units.
    pub length: f64,
    /// Tip diameter as a fraction of the base diameter.
    pub tip: f64,
    /// Unit direction of the curl in the tile plane.
    pub curl_dir: [f64; 2],
    /// Curvature κ in 1/world units.
    pub curvature: f64,
}

impl Hair {
    /// The cross-section at height `z` (world units): `(centre x, centre y, radius)` in
    /// texels, or `None` above the tip.
    #[inline]
    pub fn section(&self, z: f64, texel_size: f64) -> Option<(f64, f64, f64)> {
        if z > self.length || self.length <= 0.0 {
            return None;
        }
        let offset = 0.5 * self.curvature * z * z / texel_size;
        let width = self.base_width * (1.0 - (1.0 - self.tip) * z / self.length);
        Some((
            self.root[0] + self.curl_dir[0] * offset,
            self.root[1] + self.curl_dir[1] * offset,
            0.5 * width,
        ))
    }

    /// The unit tangent (growth direction) at height `z` (world units), in the tile's frame
    /// (`x`, `y` along the texels, `z` the skin normal): the derivative of the centre,
    /// `(κ z · dir, 1)`, normalised. It does not depend on the texel size.
    #[inline]
    pub fn tangent(&self, z: f64) -> [f64; 3] {
        let s = self.curvature * z;
        let (x, y) = (s * self.curl_dir[0], s * self.curl_dir[1]);
        let n = (x * x + y * y + 1.0).sqrt();
        [x / n, y / n, 1.0 / n]
    }
}

/// All hairs of a layer, deterministically from `(seed, layer_index)`.
pub fn generate_layer(scene: &Scene, layer_index: usize, layer: &LayerDesc) -> Vec<Hair> {
    let mut rng = Rng::new(scene.seed, layer_index as u64 + 1);
    let (w, h) = (scene.volume.width as f64, scene.volume.height as f64);
    let height = scene.fur_height();
    (0..layer.count)
        .map(|_| {
            let root = [rng.unit() * w, rng.unit() * h];
            let base_width = rng.range(layer.base_width[0], layer.base_width[1]);
            let length = rng.range(layer.length[0], layer.length[1]) * height;
            let angle = rng.unit() * std::f64::consts::TAU;
            let curvature = rng.range(layer.curvature[0], layer.curvature[1]);
            Hair {
                root,
                base_width,
                length,
                tip: layer.tip_width,
                curl_dir: [angle.cos(), angle.sin()],
                curvature,
            }
        })
        .collect()
}

/// Every layer's hairs, in layer order.
pub fn generate(scene: &Scene) -> Vec<Hair> {
    scene
        .layers
        .iter()
        .enumerate()
        .flat_map(|(i, l)| generate_layer(scene, i, l))
        .collect()
}
