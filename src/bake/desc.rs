//! What a bake is asked to compute ([`BakeDesc`]), from a scene or built by hand.

use glam::DVec3;

use super::sweep::{snap_directions, Lattice, Walk};
use super::transmittance::MarchDesc;
use crate::error::{Error, Result};
use crate::scene::{BakeMethod, Scene};
use crate::sh;

/// Creation parameters of a bake.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeDesc {
    pub bands: usize,
    pub directions: Vec<DVec3>,
    pub march: MarchDesc,
    /// Exact march per voxel, or the shell sweep (`bake::sweep`).
    pub method: BakeMethod,
    /// The sweep's walk budget in texel steps (`bake.sweep_budget`; see `bake::sweep::stride`).
    pub sweep_budget: f64,
    /// Directions moving less than this many texels sideways per shell walk to the top
    /// (`bake.sweep_steep`; module `bake::sweep`, "Steep directions").
    pub sweep_steep: f64,
}

impl BakeDesc {
    /// The bake a (validated) scene asks for.
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        let n = scene.bake.directions as usize;
        let mut directions =
            sh::directions::fibonacci_quad_symmetric(n).ok_or_else(|| Error::Argument {
                field: "bake.directions",
                value: n.to_string(),
                allowed: "a positive multiple of 4".into(),
            })?;
        if scene.bake.snap_deg > 0.0 {
            let lattice = Lattice {
                texel: scene.volume.texel_size,
                spacing: scene.volume.shell_spacing,
                shells: scene.volume.shells as usize,
                budget: scene.bake.sweep_budget,
                steep: scene.bake.sweep_steep,
            };
            directions = snap_directions(
                &directions[..n / 4],
                &lattice,
                scene.bake.snap_deg.to_radians(),
            );
        }
        Ok(BakeDesc {
            bands: scene.bake.bands as usize,
            directions,
            march: MarchDesc {
                absorption: scene.bake.absorption,
                skin: scene.bake.skin,
                max_ray_length: scene.bake.max_ray_length,
            },
            method: scene.bake.method,
            sweep_budget: scene.bake.sweep_budget,
            sweep_steep: scene.bake.sweep_steep,
        })
    }

    /// How the sweep walks (`bake.sweep_budget`, `bake.sweep_steep`).
    pub fn walk(&self) -> Walk {
        Walk {
            budget: self.sweep_budget,
            steep: self.sweep_steep,
        }
    }
}

impl BakeDesc {
    /// How far each direction lies from the Fibonacci direction of the same index, in
    /// degrees: what `bake.snap_deg` moved it onto the lattice (all 0 without snapping).
    pub fn snap_moves_deg(&self) -> Vec<f64> {
        let fib =
            sh::directions::fibonacci_quad_symmetric(self.directions.len()).unwrap_or_default();
        self.directions
            .iter()
            .zip(&fib)
            .map(|(a, b)| a.dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
            .collect()
    }
}
