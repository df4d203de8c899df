//! The dominant light of an SH environment, from its first band (Sloan, "Stupid Spherical
//! Harmonics (SH) Tricks", 2008, §"extracting a directional light").
//!
//! A directional light of irradiance `E` (at normal incidence) toward `d` projects to
//! `e_lm = E Y_lm(d)`. Band 1 is linear in `d`: with the module's convention
//! `Y_1^{-1} = −c y`, `Y_1^0 = c z`, `Y_1^1 = −c x`, `c = √(3/4π)`, the vector
//!
//! `v = (−e_3, −e_1, e_2) / c`
//!
//! is `E d` exactly. For any environment `v = ∫ env(ω) ω dω`, its irradiance vector, so
//! `d = v / |v|` and `E = |v|` are the directional light whose first band equals the
//! environment's; a constant (band-0) part adds no direction and no `E`. For the lobe
//! `I max(0, ω·a)^n`, `v = I 2π/(n + 2) a` (tested in `tests/specular.rs`).

use glam::DVec3;

/// `√(3/4π)`, the band-1 normalisation.
const C1: f64 = 0.488_602_511_902_919_9;

/// The directional light that matches an environment's first band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dominant {
    /// Unit direction toward the light.
    pub direction: DVec3,
    /// Its irradiance at normal incidence, `|∫ env(ω) ω dω|`.
    pub irradiance: f64,
}

/// The dominant light of coefficients `e` (at least 4, else `None`); `None` where the first
/// band is 0 (a constant environment has no direction).
pub fn dominant(e: &[f64]) -> Option<Dominant> {
    if e.len() < 4 {
        return None;
    }
    let v = DVec3::new(-e[3], -e[1], e[2]) / C1;
    let irradiance = v.length();
    (irradiance > 0.0 && irradiance.is_finite()).then(|| Dominant {
        direction: v / irradiance,
        irradiance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sh::Basis;

    #[test]
    fn a_directional_light_is_recovered_and_a_constant_has_none() {
        let basis = Basis::new(4);
        for d in [
            DVec3::Z,
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::new(-1.0, 0.2, -0.1).normalize(),
        ] {
            let e: Vec<f64> = basis.eval_vec(d).iter().map(|y| 2.5 * y).collect();
            let l = dominant(&e).unwrap();
            assert!((l.irradiance - 2.5).abs() < 1e-12, "{l:?}");
            assert!((l.direction - d).length() < 1e-12, "{l:?} vs {d}");
        }
        let mut constant = vec![0.0; 16];
        constant[0] = 3.0;
        assert_eq!(dominant(&constant), None);
        assert_eq!(dominant(&[1.0]), None, "one band has no direction");
    }
}
