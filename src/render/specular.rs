//! The strand highlight (Kajiya and Kay 1989, with Scheuermann's shifted tangent, 2004): an
//! optional term added to the paper's `albedo × light / 4π` (docs/fins-lod-shading.md).
//!
//! For a voxel with hair tangent `T` (`fur::tangent`, tile frame, `N = ẑ` the skin normal),
//! the dominant light `(d, E)` of the environment (`sh::dominant`: the directional light with
//! the environment's first band) and the direction `V` toward the eye, all in the surface's
//! frame, the highlight is
//!
//! `colour · S · sin(T', H)^p`, `T' = normalize(T + shift N)`, `H = normalize(d + V)`,
//!
//! with `S = E · V_T(d) / 4π` the dominant light's share of the light that reaches the voxel:
//! `V_T(d) = Σ_i Y_i(d) t_i` is the visibility toward `d` reconstructed from the voxel's own
//! transfer (the bake's `t_i` carry the visibility in every direction), so the highlight is
//! shadowed exactly as the diffuse light of that light is, and is 0 where the transmittance
//! toward the light is 0 (up to the SH reconstruction's error, measured in the docs). The
//! frame uniform carries `E Y_i(d)`, so `S` is one more dot product per transfer layer.
//! `sin(T, H)^p` is `(1 − (T·H)²)^{p/2}`, which depends on `T` only up to sign.
//!
//! `shaders/include/strand.glsl` is the GLSL twin of [`strand`].

use glam::Vec3;

use crate::scene::SpecularDesc;
use crate::sh::dominant::{dominant, Dominant};

/// A frame's highlight parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Specular {
    /// Linear colour (it scales the dominant light).
    pub colour: [f32; 3],
    /// `p` in `sin(T', H)^p`.
    pub exponent: f32,
    /// `T' = normalize(T + shift N)`.
    pub shift: f32,
}

impl Specular {
    /// A scene's `[render.specular]`, or `None` when it is off.
    pub fn from_desc(desc: &SpecularDesc) -> Option<Specular> {
        desc.enabled.then(|| Specular {
            colour: desc.colour.map(|c| c as f32),
            exponent: desc.exponent as f32,
            shift: desc.shift as f32,
        })
    }
}

/// `sin(T', H)^p` with `T' = normalize(T + shift ẑ)` and `H = normalize(l + v)` (`l`, `v` unit;
/// `t` need not be). A degenerate `T'` falls back to `ẑ`, a degenerate `H` (light opposite the
/// eye) gives 0.
pub fn strand(t: Vec3, l: Vec3, v: Vec3, shift: f32, exponent: f32) -> f32 {
    let t = t.normalize_or_zero() + Vec3::Z * shift;
    let t = if t.length_squared() > 1e-12 {
        t.normalize()
    } else {
        Vec3::Z
    };
    let h = l + v;
    if h.length_squared() <= 1e-12 {
        return 0.0;
    }
    let th = t.dot(h.normalize());
    (1.0 - th * th).max(0.0).powf(0.5 * exponent)
}

/// The dominant light of `env` as the shaders take it: `E Y_i(d)` for `i < env.len()` (the
/// rest 0), and `(d, E / 4π)`. A constant environment (no first band) gives zeros: no highlight.
pub(super) fn light_terms(env: &[f64]) -> ([f32; 64], [f32; 4]) {
    let mut ye = [0.0f32; 64];
    let Some(Dominant {
        direction: d,
        irradiance: e,
    }) = dominant(env)
    else {
        return (ye, [0.0, 0.0, 1.0, 0.0]);
    };
    let bands = (env.len().min(64) as f64).sqrt() as usize;
    let y = crate::sh::Basis::new(bands.max(1)).eval_vec(d);
    for (o, y) in ye.iter_mut().zip(&y) {
        *o = (e * y) as f32;
    }
    let inv_4pi = 1.0 / (4.0 * std::f64::consts::PI);
    (
        ye,
        [d.x as f32, d.y as f32, d.z as f32, (e * inv_4pi) as f32],
    )
}

/// The eye of a view matrix `view · model` in the model's space.
pub(super) fn eye_in(view_model: glam::Mat4) -> [f32; 4] {
    let e = view_model.inverse().transform_point3(Vec3::ZERO);
    [e.x, e.y, e.z, 1.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lobe_peaks_where_the_half_vector_is_across_the_strand() {
        let t = Vec3::X;
        // H ⊥ T: full; H ∥ T: none; in between sin^p.
        assert_eq!(strand(t, Vec3::Z, Vec3::Z, 0.0, 40.0), 1.0);
        assert_eq!(strand(t, Vec3::X, Vec3::X, 0.0, 40.0), 0.0);
        let a = 0.3f32;
        let l = Vec3::new(a.sin(), 0.0, a.cos());
        let s = strand(t, l, l, 0.0, 40.0);
        assert!((s - a.cos().powf(40.0)).abs() < 1e-5, "{s}");
        // Symmetric in the tangent's sign, unchanged by its length.
        assert_eq!(strand(-3.0 * t, l, l, 0.0, 40.0), s);
        // The shift tilts the tangent toward the normal: a straight hair (T = N) shifted by
        // -1 falls back to N; light opposite the eye gives 0.
        assert_eq!(strand(Vec3::Z, Vec3::X, Vec3::X, -1.0, 8.0), 1.0);
        assert_eq!(strand(t, Vec3::Z, -Vec3::Z, 0.0, 8.0), 0.0);
    }

    #[test]
    fn a_constant_environment_has_no_highlight_light() {
        let (ye, l) = light_terms(&[1.0, 0.0, 0.0, 0.0]);
        assert!(ye.iter().all(|v| *v == 0.0) && l[3] == 0.0);
    }
}
