//! A scene's fur dynamics as a view draws it (`[mesh.dynamics]`, docs/dynamics.md): the
//! renderer's build ([`crate::render::mesh::MeshDynamicsDesc`]) and each frame's step
//! ([`crate::render::mesh::DynamicsFrame`]) from the scene, the mesh's scale and a clock.

use glam::{DVec3, Vec3};

use super::mesh::{DynamicsFrame, MeshDynamicsDesc};
use crate::error::Result;
use crate::fur::dynamics::{Spring, Wind};
use crate::mesh::Mesh;
use crate::scene::Scene;

/// The teleport bound, as a fraction of the mesh's bounding box diagonal, where the scene
/// states none.
pub const TELEPORT_REL: f64 = 0.25;

/// The frame time a view steps by until its clock is set (s).
pub const DEFAULT_STEP: f32 = 1.0 / 60.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionView {
    pub desc: MeshDynamicsDesc,
    pub gravity: Vec3,
    pub wind: Wind,
    /// Whether the renderer builds the tips' state (the scene's `enabled`, or a viewer that
    /// may switch it on).
    pub built: bool,
    /// Whether frames step and bend the fur.
    pub on: bool,
    /// This frame's and the previous frame's duration, and the wind's clock (s).
    pub dt: f32,
    pub dt_prev: f32,
    pub time: f32,
}

impl MotionView {
    /// `scene`'s `[mesh.dynamics]` for `mesh` (its bounding box sizes the default teleport
    /// bound; placed by a rotation, which keeps it).
    pub fn from_scene(scene: &Scene, mesh: &Mesh) -> Result<MotionView> {
        let d = &scene.mesh.dynamics;
        let diagonal = mesh.bounding_diagonal();
        let teleport = d.teleport.unwrap_or(TELEPORT_REL * diagonal.max(1e-9));
        let desc = MeshDynamicsDesc {
            spring: Spring::new(d.stiffness, d.damping)?,
            exponent: d.exponent as f32,
            max_bend: d.max_bend as f32,
            teleport: teleport as f32,
        };
        // The scene's ranges, checked when it was read, cover `desc` (the renderer checks it
        // again); the wind's length, which they do not, is checked here, before any bake.
        let wind = Wind {
            mean: DVec3::from_array(d.wind),
            turbulence: d.turbulence,
            wavelength: d.gust_length,
            period: d.gust_period,
            seed: scene.seed,
        };
        wind.check()?;
        Ok(MotionView {
            desc,
            gravity: DVec3::from_array(d.gravity).as_vec3(),
            wind,
            built: d.enabled,
            on: d.enabled,
            dt: DEFAULT_STEP,
            dt_prev: DEFAULT_STEP,
            time: scene.mesh.time as f32,
        })
    }

    /// The renderer's build, where it has one.
    pub fn build(&self) -> Option<MeshDynamicsDesc> {
        self.built.then_some(self.desc)
    }

    /// This frame's step, where the fur moves.
    pub fn frame(&self) -> Option<DynamicsFrame> {
        (self.built && self.on).then_some(DynamicsFrame {
            dt: self.dt,
            dt_prev: self.dt_prev,
            time: self.time,
            gravity: self.gravity,
            wind: self.wind,
            velocities: None,
        })
    }

    /// Advances the clock by a frame of `dt` seconds.
    pub fn tick(&mut self, dt: f32) {
        self.dt_prev = self.dt;
        self.dt = dt;
        self.time += dt;
    }
}
