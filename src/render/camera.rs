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

/// A camera as a viewer moves it: around its target (orbit), across the view (pan) and
/// toward the target (zoom), with z up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    /// From the target to the eye, in world units (kept in `1e-3 ..= 1e6`).
    pub distance: f32,
    /// The eye's direction from the target about z, radians from +x toward +y.
    pub azimuth: f32,
    /// The eye's direction above the xy plane, radians (kept within ±89.9°, where `look_at`
    /// with z up is defined).
    pub elevation: f32,
    pub fov_deg: f32,
}

const MAX_ELEVATION: f32 = 89.9 * std::f32::consts::PI / 180.0;

impl Orbit {
    /// The orbit through `camera` (a camera at its target gets distance 1e-3 above it).
    pub fn from_camera(camera: &Camera) -> Orbit {
        let d = camera.position - camera.target;
        let distance = d.length();
        let (azimuth, elevation) = if distance > 0.0 {
            (d.y.atan2(d.x), (d.z / distance).clamp(-1.0, 1.0).asin())
        } else {
            (0.0, MAX_ELEVATION)
        };
        Orbit {
            target: camera.target,
            distance: distance.clamp(1e-3, 1e6),
            azimuth,
            elevation: elevation.clamp(-MAX_ELEVATION, MAX_ELEVATION),
            fov_deg: camera.fov_deg,
        }
    }

    pub fn camera(&self) -> Camera {
        let (se, ce) = self.elevation.sin_cos();
        let (sa, ca) = self.azimuth.sin_cos();
        Camera {
            position: self.target + self.distance * Vec3::new(ce * ca, ce * sa, se),
            target: self.target,
            fov_deg: self.fov_deg,
        }
    }

    /// Turns the eye about the target by the given radians.
    pub fn orbit(&mut self, d_azimuth: f32, d_elevation: f32) {
        self.azimuth = (self.azimuth + d_azimuth).rem_euclid(std::f32::consts::TAU);
        self.elevation = (self.elevation + d_elevation).clamp(-MAX_ELEVATION, MAX_ELEVATION);
    }

    /// Moves eye and target across the view by `dx` view heights to the right and `dy` up
    /// (a view height: the image's height at the target's distance).
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let c = self.camera();
        let f = (c.target - c.position).normalize();
        let right = f.cross(Vec3::Z).normalize_or(Vec3::X);
        let up = right.cross(f);
        let height = 2.0 * self.distance * (0.5 * self.fov_deg.to_radians()).tan();
        self.target += height * (dx * right + dy * up);
    }

    /// Scales the distance to the target by `factor` (> 1: away).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-3, 1e6);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(3.0, -40.0, 25.0),
            target: Vec3::new(1.0, 2.0, -0.5),
            fov_deg: 40.0,
        }
    }

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol * b.length().max(1.0)
    }

    #[test]
    fn an_orbit_gives_back_the_camera_it_was_made_from() {
        let c = camera();
        let o = Orbit::from_camera(&c);
        assert!(close(o.camera().position, c.position, 1e-5));
        assert_eq!(o.camera().target, c.target);
        // A whole turn about z, and up then down again, come back to it.
        let mut turned = o;
        turned.orbit(std::f32::consts::TAU, 0.3);
        turned.orbit(0.0, -0.3);
        assert!(close(turned.camera().position, c.position, 1e-5));
        // Over the pole is refused: the eye stops short of straight above the target.
        turned.orbit(0.0, 10.0);
        let d = (turned.camera().position - c.target).normalize();
        assert!(d.z < 1.0 && d.z > 0.9999, "{d}");
    }

    /// Panning by (dx, dy) view heights moves the old target to where the projection says:
    /// NDC x = −2·dx/aspect, NDC y = +2·dy (Vulkan clip y points down).
    #[test]
    fn a_pan_moves_the_image_by_the_stated_fraction() {
        let aspect = 1.6;
        for (dx, dy) in [(0.25, 0.0), (0.0, -0.1), (0.1, 0.2)] {
            let mut o = Orbit::from_camera(&camera());
            let old = o.target;
            o.pan(dx, dy);
            let clip = o.camera().view_proj(aspect) * old.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            assert!((ndc.x + 2.0 * dx / aspect).abs() < 1e-4, "{dx},{dy}: {ndc}");
            assert!((ndc.y - 2.0 * dy).abs() < 1e-4, "{dx},{dy}: {ndc}");
            assert!((o.distance - Orbit::from_camera(&camera()).distance).abs() < 1e-4);
        }
    }

    #[test]
    fn a_zoom_keeps_the_direction_and_scales_the_distance() {
        let c = camera();
        let mut o = Orbit::from_camera(&c);
        o.zoom(0.5);
        let want = c.target + 0.5 * (c.position - c.target);
        assert!(close(o.camera().position, want, 1e-5));
        o.zoom(0.0);
        o.zoom(f32::NAN);
        assert!(close(o.camera().position, want, 1e-5));
    }
}
