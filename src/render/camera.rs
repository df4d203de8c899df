//! The camera: position, target and vertical field of view, z up (the skin normal).
//!
//! Conventions, written out here rather than borrowed: a right-handed view space looking
//! down −z, and a Vulkan clip space (depth 0 at the near plane, 1 at the far plane; clip y
//! points down the image).

use glam::{Mat4, Vec3, Vec4};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    /// Vertical field of view in degrees.
    pub fov_deg: f32,
}

/// World → view, right-handed, looking from `eye` toward `target` with `up` roughly up.
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize_or_zero();
    let mut s = f.cross(up).normalize_or_zero();
    if s == Vec3::ZERO {
        s = f.any_orthonormal_vector();
    }
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// View → Vulkan clip: vertical field of view `fov_y` (radians), depth 0..1, y down.
pub fn perspective_vulkan(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let focal = 1.0 / (0.5 * fov_y).tan();
    let a = far / (near - far);
    let b = near * far / (near - far);
    Mat4::from_cols(
        Vec4::new(focal / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, -focal, 0.0, 0.0),
        Vec4::new(0.0, 0.0, a, -1.0),
        Vec4::new(0.0, 0.0, b, 0.0),
    )
}

impl Camera {
    /// World → view (right-handed, z up in the world).
    pub fn view(&self) -> Mat4 {
        look_at(self.position, self.target, Vec3::Z)
    }

    /// View → clip (Vulkan depth 0..1) for an image of the given aspect (width / height),
    /// near and far planes at 1/100 and 10× the distance to the target.
    pub fn proj(&self, aspect: f32) -> Mat4 {
        let dist = (self.position - self.target).length().max(1e-3);
        perspective_vulkan(
            self.fov_deg.to_radians(),
            aspect.max(1e-6),
            dist * 0.01,
            dist * 10.0,
        )
    }

    /// World → clip for an image of the given aspect (width / height).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        self.proj(aspect) * self.view()
    }
}
