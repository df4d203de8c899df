//! The options several commands share.

use clap::ValueEnum;

use furprt::render::Mode;
use furprt::scene::Scene;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Device {
    Cpu,
    Gpu,
}

#[derive(clap::Args, Clone, Debug)]
pub struct GpuArgs {
    /// Vulkan device to use: a case-insensitive part of its name (also `FURPRT_DEVICE`).
    #[arg(long = "gpu", value_name = "NAME")]
    pub name: Option<String>,
    /// Enable the Khronos validation layer and synchronization validation.
    #[arg(long)]
    pub validate: bool,
}

#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    /// Image width (default: the scene's render.width).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (default: the scene's render.height).
    #[arg(long)]
    pub height: Option<u32>,
    /// Reconstruction mode (default: the scene's render.mode).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Bake again instead of reading or writing the bake cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Camera position `x,y,z` in world units (default: the scene's camera.position).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera_position: Option<[f64; 3]>,
    /// Camera target `x,y,z` (default: the scene's camera.target).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera_target: Option<[f64; 3]>,
    /// Vertical field of view in degrees (default: the scene's camera.fov_deg).
    #[arg(long)]
    pub fov: Option<f64>,
    /// What the fur grows on: `default` (the built-in torus), `plane`, `patch`, or a .gltf /
    /// .glb file (default: the scene's mesh.kind).
    #[arg(long, value_name = "default|plane|patch|FILE")]
    pub mesh: Option<String>,
    /// Draw at this shell level of detail: ceil(shells / 2^LEVEL) shells, 0..=3 (default: the
    /// scene's render.lod).
    #[arg(long, value_name = "LEVEL")]
    pub lod: Option<u32>,
    /// Fins on a mesh's edges or the patch's grid lines (default: the scene's render.fins:
    /// on meshes, off on the patch).
    #[arg(long, value_enum)]
    pub fins: Option<OnOff>,
    /// Filtering where a pixel covers several texels (default: the scene's render.filter,
    /// prefiltered; docs/filtering.md).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// The order a mesh's shells and fins are drawn in (default: the scene's render.order,
    /// sorted; exact is the slow yardstick; docs/meshes.md).
    #[arg(long, value_enum)]
    pub order: Option<OrderArg>,
    /// The strand highlight (default: the scene's render.specular.enabled).
    #[arg(long, value_enum)]
    pub specular: Option<OnOff>,
    /// Fur that moves on a mesh: gravity, the surface's own motion and the wind (default:
    /// the scene's mesh.dynamics.enabled, off; docs/dynamics.md).
    #[arg(long, value_enum)]
    pub dynamics: Option<OnOff>,
    /// Draw with reverse-Z (depth compare GREATER_OR_EQUAL, cleared to 0, a reverse-Z
    /// projection), as many engines do; the image is the same.
    #[arg(long)]
    pub reverse_z: bool,
    /// Samples per pixel (1, 2, 4, 8: what the device has), resolved before the tone map.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub msaa: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OrderArg {
    Shell,
    Sorted,
    Exact,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FilterArg {
    Prefiltered,
    Mip,
    None,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// `x,y,z` → three finite numbers.
fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("`{p}`: {e}")))
        .collect::<std::result::Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("`{s}`: expected three finite numbers x,y,z")),
    }
}

impl ViewArgs {
    /// Only `--mesh` given (the rest as not given).
    pub fn with_mesh(mesh: String) -> ViewArgs {
        ViewArgs {
            width: None,
            height: None,
            mode: None,
            no_cache: false,
            camera_position: None,
            camera_target: None,
            fov: None,
            mesh: Some(mesh),
            lod: None,
            fins: None,
            filter: None,
            order: None,
            specular: None,
            dynamics: None,
            reverse_z: false,
            msaa: 1,
        }
    }

    /// The target conventions `--reverse-z` and `--msaa` state (furprt's formats).
    pub fn target(&self) -> furprt::render::TargetDesc {
        furprt::render::TargetDesc {
            depth: if self.reverse_z {
                furprt::render::DepthConvention::Reverse
            } else {
                furprt::render::DepthConvention::Forward
            },
            samples: ash::vk::SampleCountFlags::from_raw(self.msaa),
            ..furprt::render::TargetDesc::new(
                furprt::render::COLOUR_FORMAT,
                furprt::render::DEPTH_FORMAT,
            )
        }
    }

    /// Applies the camera flags to the scene and checks the result like a scene file.
    pub fn apply(&self, scene: &mut Scene) -> anyhow::Result<()> {
        if let Some(p) = self.camera_position {
            scene.camera.position = p;
        }
        if let Some(t) = self.camera_target {
            scene.camera.target = t;
        }
        if let Some(f) = self.fov {
            scene.camera.fov_deg = f;
        }
        if let Some(f) = self.fins {
            scene.render.fins = match f {
                OnOff::On => furprt::scene::Fins::On,
                OnOff::Off => furprt::scene::Fins::Off,
            };
        }
        if let Some(s) = self.specular {
            scene.render.specular.enabled = s == OnOff::On;
        }
        if let Some(d) = self.dynamics {
            scene.mesh.dynamics.enabled = d == OnOff::On;
        }
        if let Some(f) = self.filter {
            scene.render.filter = match f {
                FilterArg::Prefiltered => furprt::scene::Filter::Prefiltered,
                FilterArg::Mip => furprt::scene::Filter::Mip,
                FilterArg::None => furprt::scene::Filter::None,
            };
        }
        if let Some(o) = self.order {
            scene.render.order = match o {
                OrderArg::Shell => furprt::scene::Order::Shell,
                OrderArg::Sorted => furprt::scene::Order::Sorted,
                OrderArg::Exact => furprt::scene::Order::Exact,
            };
        }
        if let Some(l) = self.lod {
            scene.render.lod.rule = furprt::scene::LodKind::Fixed;
            scene.render.lod.level = l;
        }
        if let Some(m) = &self.mesh {
            use furprt::scene::MeshKind;
            scene.mesh.kind = match m.as_str() {
                "default" | "torus" => MeshKind::Torus,
                "plane" => MeshKind::Plane,
                "patch" => MeshKind::Patch,
                "creature" => MeshKind::Creature,
                file => {
                    // A path on the command line is the caller's, relative to the working
                    // folder (a scene file's is relative to its own folder).
                    let p = std::path::absolute(file)
                        .map_err(|e| anyhow::anyhow!("--mesh {file}: {e}"))?;
                    scene.mesh.path = p.display().to_string();
                    MeshKind::File
                }
            };
        }
        scene.validate("command line")?;
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    Fragment,
    Texture,
    Floor,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Fragment => Mode::Fragment,
            ModeArg::Texture => Mode::Texture,
            ModeArg::Floor => Mode::Floor,
        }
    }
}
