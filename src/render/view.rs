//! What a scene file says about viewing: the camera, the colours and the surface, turned into
//! frame descriptions for the patch ([`SceneView`]) and for a mesh ([`MeshView`]), and the
//! `--light-angle` convention.

use glam::{DMat3, Mat4, Vec3};

use super::camera::Camera;
use super::lod::LodRule;
use super::mesh::{MeshBuffers, MeshFrameDesc};
use super::shells::{FrameDesc, Mode};
use crate::error::{Error, Result};
use crate::mesh::chart::{with_unique_atlas, AtlasChart};
use crate::mesh::skin::Rig;
use crate::mesh::{Character, Mesh};
use crate::scene::{rotation_deg, CameraDesc, MeshKind, Scene, UpAxis};

/// The camera, patch and colours of a scene, and the light angle convention.
#[derive(Clone, Debug)]
pub struct SceneView {
    pub camera: Camera,
    pub half_extent: f32,
    pub fur_colour: [f32; 3],
    pub skin_colour: [f32; 3],
    /// `[render.lod]`, with the fur's height and shell count it is applied to.
    pub lod: LodView,
    /// `[render.specular]`; `None`: off.
    pub specular: Option<super::Specular>,
    /// The patch's fins and their fade (`render.fins`, `render.fin_fade`); `None`: none.
    pub fins: Option<f32>,
    /// The patch's fins per tile and axis (`render.fin_slices`).
    pub fin_slices: u32,
    /// How the shells are filtered (`render.filter`).
    pub filter: crate::scene::Filter,
}

/// A scene's level-of-detail rule and what it is applied to.
#[derive(Clone, Copy, Debug)]
pub struct LodView {
    pub rule: LodRule,
    /// The fur's height in world units.
    pub fur_height: f32,
    pub shells: u32,
}

impl LodView {
    /// The level for a frame through `camera` `height` pixels high.
    pub fn level(&self, camera: &Camera, height: u32) -> u32 {
        super::lod::level_for(&self.rule, self.fur_height, camera, height, self.shells)
    }
}

impl SceneView {
    pub fn from_scene(scene: &crate::Scene) -> SceneView {
        let v = |a: [f64; 3]| glam::Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
        let c = |a: [f64; 3]| a.map(|x| x as f32);
        let tile = scene.volume.texel_size * scene.volume.width.max(scene.volume.height) as f64;
        SceneView {
            camera: Camera {
                position: v(scene.camera.position),
                target: v(scene.camera.target),
                fov_deg: scene.camera.fov_deg as f32,
            },
            half_extent: (0.5 * scene.render.repeat * tile) as f32,
            fur_colour: c(scene.render.fur_colour),
            skin_colour: c(scene.render.skin_colour),
            lod: LodView {
                rule: LodRule::from_desc(&scene.render.lod),
                fur_height: scene.fur_height() as f32,
                shells: scene.volume.shells,
            },
            specular: super::Specular::from_desc(&scene.render.specular),
            fins: (scene.render.fins.on(false)).then_some(scene.render.fin_fade as f32),
            fin_slices: scene.render.fin_slices,
            filter: scene.render.filter,
        }
    }

    /// A frame of this view: `env` are the environment's SH coefficients.
    pub fn frame<'a>(&self, env: &'a [f64], mode: Mode, width: u32, height: u32) -> FrameDesc<'a> {
        FrameDesc {
            model: glam::Mat4::IDENTITY,
            view: self.camera.view(),
            proj: self.camera.proj(width as f32 / height.max(1) as f32),
            viewport: None,
            half_extent: self.half_extent,
            env,
            fur_colour: self.fur_colour,
            skin_colour: self.skin_colour,
            mode,
            lod: self.lod.level(&self.camera, height),
            specular: self.specular,
            fins: self.fins,
            frame_slot: 0,
        }
    }
}

/// `--light-angle`: the environment turned by `degrees` about the world x axis, so positive
/// angles swing light from overhead toward the camera's side of the patch (−y) and down.
pub fn light_rotation(degrees: f64) -> DMat3 {
    DMat3::from_rotation_x(degrees.to_radians())
}

/// A light a viewer turns: `light_rotation(elevation_deg)`, then `azimuth_deg` about the
/// world z axis (`Rz · Rx`).
pub fn light_turn(azimuth_deg: f64, elevation_deg: f64) -> DMat3 {
    DMat3::from_rotation_z(azimuth_deg.to_radians()) * light_rotation(elevation_deg)
}

/// Segments of the built-in torus around z and around the tube.
pub const TORUS_SEGMENTS: [u32; 2] = [96, 48];

/// Where the default camera looks at a mesh file from, relative to its target (the direction
/// only: `mesh.frame_camera` sets the distance): the front (−Y once upright), 19° above.
const FILE_VIEW: Vec3 = Vec3::new(0.0, -1.0, 0.35);
/// The direction the default camera sees the creature from.
const CREATURE_VIEW: Vec3 = Vec3::new(0.55, -1.0, 0.4);
/// The creature's animation when the scene names none.
pub const CREATURE_ANIMATION: &str = "walk";
/// The built-in torus's radii (centre to tube centre, tube).
pub const TORUS_RADII: [f32; 2] = [1.0, 0.4];

/// `Mesh::y_up_to_z_up` as a matrix: `(x, y, z) → (x, −z, y)`.
const Y_UP_TO_Z_UP: Mat4 = Mat4::from_cols_array(&[
    1.0, 0.0, 0.0, 0.0, //
    0.0, 0.0, 1.0, 0.0, //
    0.0, -1.0, 0.0, 0.0, //
    0.0, 0.0, 0.0, 1.0,
]);

/// A rigged file's animation as a [`super::mesh::GpuSkin`] plays it: the bind mesh vertex for
/// vertex the view's mesh (split as its atlas chart split it), the rig, the animation and the
/// turn from the file's axes to furprt's.
#[derive(Clone, Debug)]
pub struct SkinnedView {
    /// In the file's axes; its vertex `i` is the view mesh's vertex `i`.
    pub bind: Mesh,
    /// Its influences likewise.
    pub rig: Rig,
    pub animation: usize,
    /// Applied after the joints: the `up = "y"` turn, or the identity.
    pub axes: Mat4,
}

impl SkinnedView {
    /// The joint matrices at `t` seconds, the axes' turn applied (f32, for the GPU pass).
    pub fn joints(&self, t: f32) -> Vec<Mat4> {
        let axes = self.axes.as_dmat4();
        self.rig
            .joint_matrices(&self.rig.pose(Some(self.animation), t))
            .iter()
            .map(|j| (axes * *j).as_mat4())
            .collect()
    }

    /// This bind mesh and rig with the vertex split `source` (for each new vertex, the one it
    /// copies) and the split mesh's UVs and triangles.
    fn split(&self, source: &[u32], split: &Mesh) -> SkinnedView {
        let mut bind = self.bind.gather(source);
        bind.atlas_uvs = split.atlas_uvs.clone();
        bind.indices = split.indices.clone();
        SkinnedView {
            bind,
            rig: self.rig.remap(source),
            animation: self.animation,
            axes: self.axes,
        }
    }
}

/// A scene's mesh, tile layout, placement, camera and colours (`[mesh]`, `[camera]`,
/// `[render]`).
#[derive(Clone, Debug)]
pub struct MeshView {
    pub kind: MeshKind,
    /// With a unique lit-atlas chart ([`crate::mesh::chart::with_unique_atlas`]).
    pub mesh: Mesh,
    /// Where the atlas chart came from.
    pub atlas: AtlasChart,
    /// A rigged file with `mesh.animation`: what a GPU skinning pass needs to pose `mesh`
    /// at any time.
    pub skin: Option<SkinnedView>,
    pub uv_repeat: [f32; 2],
    pub fur_height: f32,
    /// Mesh → world: `mesh.rotation_deg`.
    pub model: Mat4,
    pub camera: Camera,
    pub fur_colour: [f32; 3],
    pub skin_colour: [f32; 3],
    pub lod: LodView,
    /// Fins and their fade (`render.fins`, `render.fin_fade`); `None`: none.
    pub fins: Option<f32>,
    /// `mesh.length_map`, `mesh.density_map`, `mesh.colour_map`, read.
    pub maps: MeshMaps,
    /// `[render.specular]`; `None`: off.
    pub specular: Option<super::Specular>,
    /// How the shells are filtered (`render.filter`).
    pub filter: crate::scene::Filter,
    /// The order its shells and fins are drawn in (`render.order`).
    pub order: crate::scene::Order,
    /// The exact order's list nodes per pixel (`render.exact_fragments`).
    pub exact_fragments: u32,
    /// The sorted order's depth slabs (`render.order_slices`).
    pub order_slices: u32,
    /// `[mesh.dynamics]` and its clock.
    pub motion: super::motion::MotionView,
}

/// A mesh's maps, read from their files ([`super::SurfaceMaps`]).
#[derive(Clone, Debug, Default)]
pub struct MeshMaps {
    pub length: Option<image::GrayImage>,
    pub density: Option<image::GrayImage>,
    pub colour: Option<image::RgbImage>,
}

impl MeshMaps {
    /// The maps `scene` names, read relative to `base_dir`.
    pub fn from_scene(scene: &Scene, base_dir: Option<&std::path::Path>) -> Result<MeshMaps> {
        let m = &scene.mesh;
        let open = |p: &str| -> Result<Option<image::DynamicImage>> {
            if p.is_empty() {
                return Ok(None);
            }
            let path = match base_dir {
                Some(b) if std::path::Path::new(p).is_relative() => b.join(p),
                _ => std::path::PathBuf::from(p),
            };
            image::open(&path).map(Some).map_err(|e| Error::Image {
                path,
                message: e.to_string(),
            })
        };
        Ok(MeshMaps {
            length: open(&m.length_map)?.map(|i| i.to_luma8()),
            density: open(&m.density_map)?.map(|i| i.to_luma8()),
            colour: open(&m.colour_map)?.map(|i| i.to_rgb8()),
        })
    }

    /// The maps as a renderer takes them.
    pub fn surface(&self) -> super::SurfaceMaps<'_> {
        super::SurfaceMaps {
            length: self.length.as_ref(),
            density: self.density.as_ref(),
            colour: self.colour.as_ref(),
        }
    }
}

impl MeshView {
    /// The mesh of `scene` (`None` for the patch); a file is read relative to `base_dir`.
    /// A plane takes the patch's extent, tiles, fur height and camera; a torus or a file
    /// takes `[mesh]`'s, and with `mesh.frame_camera` a camera framing it.
    pub fn from_scene(
        scene: &Scene,
        base_dir: Option<&std::path::Path>,
    ) -> Result<Option<MeshView>> {
        let patch = SceneView::from_scene(scene);
        let m = &scene.mesh;
        let repeat = m.uv_repeat.map(|r| r as f32);
        let mut skin = None;
        let (mesh, uv_repeat, fur_height) = match m.kind {
            MeshKind::Patch => return Ok(None),
            MeshKind::Plane => {
                let r = scene.render.repeat as f32;
                (
                    Mesh::patch_plane(patch.half_extent, 16, r)?,
                    [r, r],
                    scene.fur_height() as f32,
                )
            }
            MeshKind::Torus => {
                let [big, small] = TORUS_RADII;
                let [s, r] = TORUS_SEGMENTS;
                let height = m.fur_height.unwrap_or(crate::scene::TORUS_FUR_HEIGHT);
                (Mesh::torus(big, small, s, r)?, repeat, height as f32)
            }
            MeshKind::File | MeshKind::Creature => {
                let (character, up, animation) = if m.kind == MeshKind::File {
                    let p = std::path::Path::new(&m.path);
                    let path = match base_dir {
                        Some(b) if p.is_relative() => b.join(p),
                        _ => p.to_path_buf(),
                    };
                    let select = crate::mesh::FurSelect {
                        primitives: m.primitives.clone(),
                        colour_mask: m.mask == crate::scene::FurMaskSource::Color0,
                    };
                    let c = Character::load_gltf_with(&path, &select)?;
                    (c, m.up, m.animation.as_str())
                } else {
                    // furprt's own axes; it walks unless told otherwise.
                    let a = if m.animation.is_empty() {
                        CREATURE_ANIMATION
                    } else {
                        m.animation.as_str()
                    };
                    (Character::creature()?, UpAxis::Z, a)
                };
                let mut rest = character.rest();
                let mut mesh = if animation.is_empty() {
                    rest.clone()
                } else {
                    character.posed(animation, m.time as f32)?
                };
                if up == UpAxis::Y {
                    rest.y_up_to_z_up();
                    mesh.y_up_to_z_up();
                }
                if let (false, Some(rig)) = (animation.is_empty(), &character.rig) {
                    skin = Some(SkinnedView {
                        bind: character.bind.clone(),
                        rig: rig.clone(),
                        animation: rig.find_animation(animation)?,
                        axes: if up == UpAxis::Y {
                            Y_UP_TO_Z_UP
                        } else {
                            Mat4::IDENTITY
                        },
                    });
                }
                // Relative to the rest pose, so a pose does not change the fur's length.
                let height = m
                    .fur_height
                    .unwrap_or_else(|| m.fur_height_rel * rest.bounding_diagonal());
                (mesh, repeat, height as f32)
            }
        };
        // Texture mode's lit atlas needs a unique chart; one past the renderer's size limit is
        // refused there, so it is not laid out here.
        let tile = [scene.volume.width as usize, scene.volume.height as usize];
        let size = super::mesh::lit_atlas_size(tile, uv_repeat);
        let (mesh, atlas) = if size.iter().all(|s| *s <= super::mesh::MAX_ATLAS_SIDE) {
            let (mesh, atlas, source) = with_unique_atlas(mesh, size)?;
            // The skinning pass writes the drawn vertices: its bind mesh is split likewise.
            if let (Some(s), Some(source)) = (&mut skin, source) {
                *s = s.split(&source, &mesh);
            }
            (mesh, atlas)
        } else {
            (mesh, AtlasChart::Uv0)
        };
        let rotation = rotation_deg(m.rotation_deg);
        let model = Mat4::from_mat3(rotation.as_mat3());
        let mut camera = patch.camera;
        if m.frame_camera && m.kind != MeshKind::Plane {
            if scene.camera == CameraDesc::default() {
                match m.kind {
                    // A file's front (glTF's +Z, furprt's −Y once upright), from slightly above.
                    MeshKind::File => camera.position = camera.target + FILE_VIEW,
                    // The creature from its front left, above: its walk seen from the side.
                    MeshKind::Creature => camera.position = camera.target + CREATURE_VIEW,
                    _ => {}
                }
            }
            camera = framing(&mesh, model, camera)?;
        }
        let motion = super::motion::MotionView::from_scene(scene, &mesh)?;
        Ok(Some(MeshView {
            kind: m.kind,
            atlas,
            skin,
            uv_repeat,
            fur_height,
            model,
            camera,
            fur_colour: patch.fur_colour,
            skin_colour: patch.skin_colour,
            lod: LodView {
                fur_height,
                ..patch.lod
            },
            fins: scene
                .render
                .fins
                .on(true)
                .then_some(scene.render.fin_fade as f32),
            maps: MeshMaps::from_scene(scene, base_dir)?,
            specular: patch.specular,
            filter: patch.filter,
            order: scene.render.order,
            exact_fragments: scene.render.exact_fragments,
            order_slices: scene.render.order_slices,
            motion,
            mesh,
        }))
    }

    /// A frame of this view over the uploaded `buffers`; `model` replaces the view's own
    /// placement (an animation turns it).
    pub fn frame<'a>(
        &self,
        env: &'a [f64],
        mode: Mode,
        [width, height]: [u32; 2],
        mesh: MeshBuffers,
        model: Mat4,
    ) -> MeshFrameDesc<'a> {
        MeshFrameDesc {
            model,
            view: self.camera.view(),
            proj: self.camera.proj(width as f32 / height.max(1) as f32),
            viewport: None,
            mesh,
            fur_height: self.fur_height,
            env,
            fur_colour: self.fur_colour,
            skin_colour: self.skin_colour,
            mode,
            lod: self.lod.level(&self.camera, height),
            fins: self.fins,
            specular: self.specular,
            frame_slot: 0,
            dynamics: self.motion.frame(),
        }
    }
}

/// `camera` moved to look at the bounding sphere of `mesh` placed by `model` from the
/// direction it looked from, at the distance where the sphere (and the fur on it, 10 %
/// margin) fills the vertical field of view.
fn framing(mesh: &Mesh, model: Mat4, camera: Camera) -> Result<Camera> {
    let p: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| model.transform_point3(*p))
        .collect();
    let (lo, hi) = p
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let centre = 0.5 * (lo + hi);
    let radius = p
        .iter()
        .map(|v| (*v - centre).length())
        .fold(0.0f32, f32::max);
    if !(radius.is_finite() && radius > 0.0) {
        return Err(Error::Argument {
            field: "mesh",
            value: format!("bounding radius {radius}"),
            allowed: "a mesh of some extent (to frame the camera; or mesh.frame_camera = false)"
                .into(),
        });
    }
    let dir = (camera.position - camera.target).normalize_or(Vec3::new(0.0, -0.6, 0.8));
    let half = (0.5 * camera.fov_deg).to_radians();
    let distance = 1.1 * radius / half.sin();
    Ok(Camera {
        position: centre + dir * distance,
        target: centre,
        fov_deg: camera.fov_deg,
    })
}

/// What a scene draws: the patch or a mesh, ready to build an [`super::Offscreen`] for and to
/// render frames of (the CLI's `render`, `animate` and `golden` paths share this).
#[derive(Clone, Debug)]
// One per run or viewer: boxing the larger variant would save nothing that matters.
#[allow(clippy::large_enum_variant)]
pub enum SurfaceView {
    Patch(SceneView),
    Mesh(MeshView),
}

impl SurfaceView {
    /// `scene`'s surface (`mesh.kind`); a mesh file is read relative to `base_dir`.
    pub fn from_scene(scene: &Scene, base_dir: Option<&std::path::Path>) -> Result<SurfaceView> {
        Ok(match MeshView::from_scene(scene, base_dir)? {
            Some(m) => SurfaceView::Mesh(m),
            None => SurfaceView::Patch(SceneView::from_scene(scene)),
        })
    }

    /// An offscreen renderer of this surface for `modes` at `size`, with the levels of detail
    /// its rule can pick (replacing `options.lod_levels`) and the rest of `options` (the
    /// scene's tint and tangents, a compressed form, the target's conventions).
    pub fn offscreen(
        &self,
        ctx: &crate::gpu::Context,
        (vol, transfer, storage): (
            &crate::fur::DensityVolume,
            &crate::transfer::Transfer,
            crate::scene::Storage,
        ),
        size: [u32; 2],
        modes: &[Mode],
        options: super::OffscreenOptions<'_>,
    ) -> Result<super::Offscreen> {
        let options = super::OffscreenOptions {
            lod_levels: self.lod().rule.max_level(),
            fin_slices: self.fin_slices(),
            filter: self.filter(),
            order: self.order(),
            exact_fragments: self.exact_fragments(),
            order_slices: self.order_slices(),
            ..options
        };
        super::Offscreen::new_surface(
            ctx,
            vol,
            transfer,
            storage,
            size,
            modes,
            self.surface(),
            options,
        )
    }

    /// The patch's fins per tile and axis, if the patch draws fins
    /// ([`super::ShellRendererDesc::fin_slices`]; a mesh's are in [`Self::surface`]).
    pub fn fin_slices(&self) -> Option<u32> {
        match self {
            SurfaceView::Patch(v) => v.fins.map(|_| v.fin_slices),
            SurfaceView::Mesh(_) => None,
        }
    }

    /// How a renderer of this view filters ([`super::ShellRendererDesc::filter`]):
    /// `render.filter` (docs/filtering.md).
    pub fn filter(&self) -> crate::scene::Filter {
        match self {
            SurfaceView::Patch(v) => v.filter,
            SurfaceView::Mesh(m) => m.filter,
        }
    }

    /// The order a renderer of this view draws a mesh in (`render.order`; the patch's is the
    /// shell order, exact there).
    pub fn order(&self) -> crate::scene::Order {
        match self {
            SurfaceView::Patch(_) => crate::scene::Order::Shell,
            SurfaceView::Mesh(m) => m.order,
        }
    }

    /// The exact order's list nodes per pixel (`render.exact_fragments`; 0 on the patch).
    pub fn exact_fragments(&self) -> u32 {
        match self {
            SurfaceView::Patch(_) => 0,
            SurfaceView::Mesh(m) => m.exact_fragments,
        }
    }

    /// The sorted order's depth slabs (`render.order_slices`; the default on the patch).
    pub fn order_slices(&self) -> u32 {
        match self {
            SurfaceView::Patch(_) => super::mesh::DEFAULT_SLICES,
            SurfaceView::Mesh(m) => m.order_slices,
        }
    }

    /// What a renderer of this view is built on.
    pub fn surface(&self) -> super::Surface<'_> {
        match self {
            SurfaceView::Patch(_) => super::Surface::Patch,
            SurfaceView::Mesh(m) => super::Surface::Mesh(super::MeshSurface {
                mesh: &m.mesh,
                uv_repeat: m.uv_repeat,
                fins: m.fins.is_some(),
                smooth_extrusion: true,
                maps: m.maps.surface(),
                dynamics: m.motion.build(),
            }),
        }
    }

    /// The level-of-detail rule and what it applies to.
    pub fn lod(&self) -> &LodView {
        match self {
            SurfaceView::Patch(v) => &v.lod,
            SurfaceView::Mesh(m) => &m.lod,
        }
    }

    /// A mesh's fur dynamics and clock (`None` on the patch); a viewer or an animation steps it.
    pub fn motion_mut(&mut self) -> Option<&mut super::motion::MotionView> {
        match self {
            SurfaceView::Patch(_) => None,
            SurfaceView::Mesh(m) => Some(&mut m.motion),
        }
    }

    /// The camera the frames use (the scene's, or the framing one on a mesh); a viewer moves it.
    pub fn camera_mut(&mut self) -> &mut Camera {
        match self {
            SurfaceView::Patch(v) => &mut v.camera,
            SurfaceView::Mesh(m) => &mut m.camera,
        }
    }

    /// A frame of `env` in `mode` at `size` for `renderer` (built on this surface: a mesh's
    /// frame takes its buffers); a mesh is first turned by `turn_deg` about the world z axis.
    pub fn frame<'a>(
        &self,
        renderer: &super::SurfaceRenderer,
        env: &'a [f64],
        mode: Mode,
        size: [u32; 2],
        turn_deg: f32,
    ) -> Result<super::SurfaceFrame<'a>> {
        Ok(match (self, renderer.mesh()) {
            (SurfaceView::Patch(v), None) => {
                super::SurfaceFrame::Patch(v.frame(env, mode, size[0], size[1]))
            }
            (SurfaceView::Mesh(m), Some((_, upload))) => {
                let model = Mat4::from_rotation_z(turn_deg.to_radians()) * m.model;
                super::SurfaceFrame::Mesh(m.frame(env, mode, size, upload.buffers()?, model))
            }
            _ => {
                return Err(Error::Argument {
                    field: "SurfaceView::frame",
                    value: "a renderer built on the other surface".into(),
                    allowed: "the renderer of this view's surface".into(),
                })
            }
        })
    }

    /// Renders one frame of `env` in `mode`; a mesh is first turned by `turn_deg` about the
    /// world z axis (an animation). Returns the GPU time and the pixels.
    pub fn render(
        &self,
        ctx: &crate::gpu::Context,
        off: &mut super::Offscreen,
        env: &[f64],
        mode: Mode,
        size: [u32; 2],
        turn_deg: f32,
    ) -> Result<(f64, Option<super::Frame>)> {
        let renderer = off
            .surface()
            .ok_or_else(|| super::resources::destroyed("Offscreen"))?;
        let frame = self.frame(renderer, env, mode, size, turn_deg)?;
        off.render_surface(ctx, &frame, true)
    }
}
