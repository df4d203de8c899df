//! The range checks of a parsed scene ([`Scene::validate`]): every field against its range in
//! [`super::limits`], an error naming the field, the value and the range.

use super::{
    limits, CompressMethod, CoverageMode, EnvironmentKind, FurMaskSource, MeshKind, Scene,
};
use crate::error::{Error, Result};

impl Scene {
    /// Checks every range. Errors name the field, the value and the allowed range.
    pub fn validate(&self, origin: &str) -> Result<()> {
        use limits::*;
        let c = Checker { origin };
        let v = &self.volume;
        c.int("volume.width", v.width as u64, 1, MAX_TILE as u64)?;
        c.int("volume.height", v.height as u64, 1, MAX_TILE as u64)?;
        c.int("volume.shells", v.shells as u64, 1, MAX_SHELLS as u64)?;
        let voxels = v.width as u64 * v.height as u64 * v.shells as u64;
        if voxels > MAX_VOXELS {
            return Err(Error::SceneField {
                origin: origin.into(),
                field: "volume.width * volume.height * volume.shells".into(),
                value: voxels.to_string(),
                allowed: format!("1 ..= {MAX_VOXELS} voxels"),
            });
        }
        c.positive("volume.texel_size", v.texel_size, MAX_SIZE)?;
        c.positive("volume.shell_spacing", v.shell_spacing, MAX_SIZE)?;

        let b = &self.bake;
        c.int("bake.bands", b.bands as u64, 1, MAX_BANDS as u64)?;
        c.int(
            "bake.directions",
            b.directions as u64,
            4,
            MAX_DIRECTIONS as u64,
        )?;
        if b.directions % 4 != 0 {
            return Err(c.field(
                "bake.directions",
                b.directions,
                format!("a multiple of 4 in 4 ..= {MAX_DIRECTIONS}"),
            ));
        }
        c.real("bake.absorption", b.absorption, 0.0, MAX_ABSORPTION)?;
        c.positive("bake.max_ray_length", b.max_ray_length, MAX_RAY_LENGTH)?;
        c.real("bake.tolerance", b.tolerance, 0.0, 1.0)?;
        c.real("bake.sweep_budget", b.sweep_budget, 1.0, MAX_SWEEP_BUDGET)?;
        c.real("bake.sweep_steep", b.sweep_steep, 0.0, MAX_SWEEP_STEEP)?;
        c.real("bake.snap_deg", b.snap_deg, 0.0, MAX_SNAP_DEG)?;
        // render::MAX_F16_CLUSTERS (ids are f16 in the default storage).
        c.int("compress.clusters", self.compress.clusters as u64, 1, 2048)?;
        c.real(
            "compress.shell_tolerance",
            self.compress.shell_tolerance,
            0.0,
            1.0,
        )?;
        // Checked against the bands only when compressing (the default 24 suits 5 bands up).
        if self.compress.method == CompressMethod::Cpca {
            let k = b.bands as u64 * b.bands as u64;
            c.int("compress.weights", self.compress.weights as u64, 0, k)?;
        }
        if self.compress.method == CompressMethod::Auto && b.tolerance <= 0.0 {
            return Err(c.field(
                "compress.method",
                "\"auto\"",
                "\"auto\" only with bake.tolerance > 0 (it is chosen by the tolerance); else \"none\" or \"cpca\"".into(),
            ));
        }

        let e = &self.environment;
        c.real("environment.intensity", e.intensity, 0.0, MAX_INTENSITY)?;
        c.real("environment.sharpness", e.sharpness, 0.0, MAX_SHARPNESS)?;
        if e.kind == EnvironmentKind::Probe && e.probe.is_empty() {
            return Err(c.field(
                "environment.probe",
                "\"\"",
                "a path to a lat-long .exr or .hdr file".into(),
            ));
        }
        for (i, a) in e.rotation_deg.iter().enumerate() {
            c.real(&format!("environment.rotation_deg[{i}]"), *a, -1e6, 1e6)?;
        }

        let r = &self.render;
        c.int("render.width", r.width as u64, 1, 16384)?;
        c.int("render.height", r.height as u64, 1, 16384)?;
        for (name, col) in [
            ("render.fur_colour", r.fur_colour),
            ("render.skin_colour", r.skin_colour),
            ("render.specular.colour", r.specular.colour),
        ] {
            for (i, v) in col.iter().enumerate() {
                c.real(&format!("{name}[{i}]"), *v, 0.0, 1e3)?;
            }
        }
        c.real("render.exposure", r.exposure, 0.0, 1e9)?;
        c.positive("render.repeat", r.repeat, 1e4)?;
        c.real("render.fin_fade", r.fin_fade, 0.0, 1.0)?;
        c.int("render.fin_slices", r.fin_slices as u64, 1, 4096)?;
        c.int("render.exact_fragments", r.exact_fragments as u64, 1, 4096)?;
        c.int("render.order_slices", r.order_slices as u64, 1, 32)?;
        if self.mesh.kind == super::MeshKind::Patch && r.fins.on(false) {
            // The patch's fin segments a side (`render::fins::PatchFins::segments`).
            let (w, h) = (
                self.volume.width.max(1) as f64,
                self.volume.height.max(1) as f64,
            );
            let segments = r.repeat * r.fin_slices as f64 * w.max(h) / w.min(h);
            if segments > 4096.0 {
                return Err(c.field(
                    "render.fin_slices",
                    r.fin_slices,
                    format!(
                        "repeat × fin_slices × the tile's aspect ratio <= 4096 fin segments a side \
                         (here {segments:.0})"
                    ),
                ));
            }
        }
        c.real("render.value_jitter", r.value_jitter, 0.0, 1.0)?;
        c.real("render.hue_jitter_deg", r.hue_jitter_deg, 0.0, 180.0)?;
        c.real("render.specular.exponent", r.specular.exponent, 1.0, 1e4)?;
        c.real("render.specular.shift", r.specular.shift, -1.0, 1.0)?;
        // render::lod::MAX_LEVELS (the scene layer cannot name render).
        c.int("render.lod.level", r.lod.level as u64, 0, 3)?;
        c.int("render.lod.max_level", r.lod.max_level as u64, 0, 3)?;
        c.positive("render.lod.pixels_per_shell", r.lod.pixels_per_shell, 1e4)?;
        c.int("render.lod.min_shells", r.lod.min_shells as u64, 1, 4096)?;
        let cam = &self.camera;
        for (i, v) in cam.position.iter().chain(&cam.target).enumerate() {
            let field = if i < 3 {
                format!("camera.position[{i}]")
            } else {
                format!("camera.target[{}]", i - 3)
            };
            c.real(&field, *v, -1e9, 1e9)?;
        }
        c.real("camera.fov_deg", cam.fov_deg, 1.0, 170.0)?;
        if cam.position == cam.target {
            return Err(c.field(
                "camera.position",
                format!("{:?}", cam.position),
                "a point other than camera.target".into(),
            ));
        }
        let m = &self.mesh;
        if let Some(h) = m.fur_height {
            c.real("mesh.fur_height", h, 0.0, MAX_SIZE)?;
        }
        c.real("mesh.fur_height_rel", m.fur_height_rel, 0.0, 1.0)?;
        c.real("mesh.time", m.time, 0.0, 1e6)?;
        let d = &m.dynamics;
        c.real("mesh.dynamics.stiffness", d.stiffness, 1e-6, 1e8)?;
        c.real("mesh.dynamics.damping", d.damping, 0.0, 1e6)?;
        c.real("mesh.dynamics.exponent", d.exponent, 0.5, 8.0)?;
        c.real("mesh.dynamics.max_bend", d.max_bend, 0.0, 4.0)?;
        for (name, v) in [("gravity", d.gravity), ("wind", d.wind)] {
            for (i, x) in v.iter().enumerate() {
                c.real(&format!("mesh.dynamics.{name}[{i}]"), *x, -1e6, 1e6)?;
            }
        }
        c.real("mesh.dynamics.turbulence", d.turbulence, 0.0, 4.0)?;
        c.real("mesh.dynamics.gust_length", d.gust_length, 1e-6, 1e6)?;
        c.real("mesh.dynamics.gust_period", d.gust_period, 1e-6, 1e6)?;
        if let Some(t) = d.teleport {
            c.real("mesh.dynamics.teleport", t, 1e-9, MAX_SIZE)?;
        }
        if d.enabled && m.kind == MeshKind::Patch {
            return Err(c.field(
                "mesh.dynamics.enabled",
                "true",
                "false unless mesh.kind names a mesh (the patch's fur does not move)".into(),
            ));
        }
        if !m.animation.is_empty() && !matches!(m.kind, MeshKind::File | MeshKind::Creature) {
            return Err(c.field(
                "mesh.animation",
                &m.animation,
                "\"\" unless mesh.kind = \"file\" or \"creature\" (the torus and plane have no rig)"
                    .into(),
            ));
        }
        if m.kind != MeshKind::File && (!m.primitives.is_empty() || m.mask != FurMaskSource::None) {
            return Err(c.field(
                "mesh.primitives / mesh.mask",
                format!("{:?} / {:?}", m.primitives, m.mask),
                "[] and \"none\" unless mesh.kind = \"file\"".into(),
            ));
        }
        for (i, r) in m.uv_repeat.iter().enumerate() {
            if !r.is_finite() || *r <= 0.0 || *r > 1e4 {
                return Err(c.field(
                    &format!("mesh.uv_repeat[{i}]"),
                    r,
                    "finite, > 0 and <= 10000".into(),
                ));
            }
        }
        for (i, a) in m.rotation_deg.iter().enumerate() {
            c.real(&format!("mesh.rotation_deg[{i}]"), *a, -1e6, 1e6)?;
        }
        if m.kind == MeshKind::File && m.path.is_empty() {
            return Err(c.field(
                "mesh.path",
                "\"\"",
                "a path to a .gltf or .glb file (mesh.kind = \"file\")".into(),
            ));
        }
        if self.layers.len() > MAX_LAYERS {
            return Err(c.field(
                "layers",
                self.layers.len(),
                format!("0 ..= {MAX_LAYERS} layers"),
            ));
        }
        let max_width = match v.coverage {
            CoverageMode::Exact => MAX_WIDTH_EXACT,
            CoverageMode::Approximate => MAX_WIDTH_APPROX,
        };
        for (i, l) in self.layers.iter().enumerate() {
            let p = format!("layers[{i}]");
            c.int(
                &format!("{p}.count"),
                l.count as u64,
                0,
                MAX_HAIRS_PER_LAYER as u64,
            )?;
            let width_note = match v.coverage {
                CoverageMode::Exact => "",
                CoverageMode::Approximate => {
                    " (volume.coverage = \"approximate\" is limited to 1 texel, as in the paper; use \"exact\" for wider hairs)"
                }
            };
            c.range(
                &format!("{p}.base_width"),
                l.base_width,
                0.0,
                max_width,
                width_note,
            )?;
            c.range(&format!("{p}.length"), l.length, 0.0, 1.0, "")?;
            c.real(&format!("{p}.tip_width"), l.tip_width, 0.0, 1.0)?;
            c.range(
                &format!("{p}.curvature"),
                l.curvature,
                0.0,
                MAX_CURVATURE,
                "",
            )?;
        }
        Ok(())
    }
}

struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    fn field(&self, field: &str, value: impl std::fmt::Display, allowed: String) -> Error {
        Error::SceneField {
            origin: self.origin.into(),
            field: field.into(),
            value: value.to_string(),
            allowed,
        }
    }

    fn int(&self, field: &str, value: u64, lo: u64, hi: u64) -> Result<()> {
        if value < lo || value > hi {
            return Err(self.field(field, value, format!("{lo} ..= {hi}")));
        }
        Ok(())
    }

    fn real(&self, field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
        if !value.is_finite() || value < lo || value > hi {
            return Err(self.field(field, value, format!("finite, {lo} ..= {hi}")));
        }
        Ok(())
    }

    fn positive(&self, field: &str, value: f64, hi: f64) -> Result<()> {
        if !value.is_finite() || value <= 0.0 || value > hi {
            return Err(self.field(field, value, format!("finite, > 0 and <= {hi}")));
        }
        Ok(())
    }

    fn range(&self, field: &str, value: [f64; 2], lo: f64, hi: f64, note: &str) -> Result<()> {
        let ok = value.iter().all(|x| x.is_finite() && *x >= lo && *x <= hi);
        if !ok || value[0] > value[1] {
            return Err(self.field(
                field,
                format!("[{}, {}]", value[0], value[1]),
                format!("[min, max] with {lo} <= min <= max <= {hi}{note}"),
            ));
        }
        Ok(())
    }
}
