//! What the viewer shows: the scene, its surface, the bake, the band count and mode, the
//! light, and furprt's renderer of them (a [`SurfaceRenderer`] over a [`TransferArray`]).
//! Every change that rebuilds GPU objects is made with the device idle (the caller's
//! contract) and builds the new objects before it frees the old, so a refused change leaves
//! the view as it was.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use furprt::bake::{BakeDesc, Transfer};
use furprt::fur::{DensityVolume, VoxelExtras};
use furprt::gpu::Context;
use furprt::light::Environment;
use furprt::render::mesh::{GpuSkin, SkinDesc, SkinTargets};
use furprt::render::{
    self, Camera, Mode, SurfaceFrame, SurfaceRenderer, SurfaceRendererDesc, SurfaceView,
    TransferArray,
};
use furprt::scene::{MeshKind, Scene};
use furprt::sh::Basis;

use crate::common::{load_scene, scene_dir, transfer};

/// The GPU side of a view: the array and the renderer reading it, and for a playing
/// animation the skinning pass that poses the renderer's mesh.
struct Gpu {
    array: TransferArray,
    renderer: SurfaceRenderer,
    /// The modes the renderer was built with.
    modes: Vec<Mode>,
    skin: Option<GpuSkin>,
}

impl Gpu {
    fn destroy(&mut self, ctx: &Context) -> Result<()> {
        let s = self.skin.as_mut().map_or(Ok(()), |s| s.destroy(ctx));
        let r = self.renderer.destroy(ctx);
        self.array.destroy(ctx).and(r).and(s)?;
        Ok(())
    }
}

/// A frame to record: furprt's renderer and its frame, after the skinning pass when an
/// animation plays.
pub struct ViewFrame<'a> {
    pub renderer: &'a mut SurfaceRenderer,
    pub frame: SurfaceFrame<'a>,
    /// The pass, this frame's joint matrices and the renderer's vertex streams it writes.
    pub skin: Option<(&'a mut GpuSkin, Vec<glam::Mat4>, SkinTargets)>,
}

pub struct Content {
    pub scene: Scene,
    path: Option<PathBuf>,
    pub surface: SurfaceView,
    vol: DensityVolume,
    /// The tint and tangents of `scene` over `vol` (`render.value_jitter`, `hue_jitter_deg`,
    /// `render.specular`).
    extras: VoxelExtras,
    /// The bake at `scene.bake.bands`.
    baked: Transfer,
    /// The bands shown (`1 ..= baked.bands`).
    pub bands: usize,
    pub mode: Mode,
    env: Environment,
    /// The light's turn: azimuth about z and elevation about x, degrees
    /// ([`render::light_turn`]).
    pub light: [f64; 2],
    coeffs: Vec<f64>,
    no_cache: bool,
    /// The L key's level of detail (`None`: the scene's rule).
    pub lod: Option<u32>,
    /// The viewer's attachments (`--reverse-z`, `--msaa`), which every renderer is built for.
    target: render::TargetDesc,
    /// The animation's time in seconds (from `mesh.time`), and whether it stands still.
    pub clock: f64,
    pub paused: bool,
    gpu: Gpu,
}

/// Builds the array of the first `bands` bands of `baked` (in the scene's `[compress]` form
/// where the renderer draws it: the patch at the bake's bands without a highlight; else plain,
/// with a message) and a renderer of `surface` for every mode (texture mode left out, with a
/// message, where the mesh refuses it), and uploads them.
#[allow(clippy::too_many_arguments)]
fn build(
    ctx: &Context,
    target: render::TargetDesc,
    (scene, env): (&Scene, &Environment),
    vol: &DensityVolume,
    extras: &VoxelExtras,
    surface: &SurfaceView,
    baked: &Transfer,
    bands: usize,
) -> Result<Gpu> {
    let t = baked.first_bands(bands)?;
    let patch = matches!(surface, SurfaceView::Patch(_));
    let compressed = match furprt::compress::CpcaDesc::from_scene(scene) {
        Some(d) if bands == baked.bands && (!patch || extras.tangents.is_none()) => {
            eprintln!(
                "furprt view: compressing: {} clusters × {} weights ...",
                d.clusters, d.weights
            );
            Some(furprt::compress::compress(&t, &d)?)
        }
        Some(_) => {
            eprintln!("furprt view: drawing the plain transfer: [compress] is drawn at the bake's bands, and on the patch without a highlight");
            None
        }
        None => None,
    };
    // Per-shell band counts for the scene's light as placed (the light's turns keep them).
    let e = env.project(&Basis::new(bands), &BakeDesc::from_scene(scene)?.directions);
    let shell_bands = crate::common::shell_bands(scene, &t, &e);
    let surf = surface.surface();
    // On a mesh both forms are drawn as their reconstruction.
    let drawn = TransferArray::for_surface(
        ctx,
        (&t, scene.bake.storage),
        surf,
        compressed.as_ref(),
        shell_bands.as_ref(),
    )?;
    let (mut array, drawn_bands) = (drawn.array, drawn.bands);
    let (drawn_compressed, drawn_shell_bands) = (drawn.compressed, drawn.shell_bands);
    let make = |modes: &[Mode]| {
        SurfaceRenderer::new(
            ctx,
            &SurfaceRendererDesc {
                base: render::ShellRendererDesc {
                    volume: vol,
                    transfer_view: array.view(),
                    bands: drawn_bands,
                    target,
                    modes,
                    // Every level: the L key switches among them without a rebuild.
                    lod_levels: render::lod::MAX_LEVELS,
                    tint: extras.tint.as_ref(),
                    tangents: extras.tangents.as_ref(),
                    compressed: drawn_compressed,
                    fin_slices: surface.fin_slices(),
                    shell_bands: drawn_shell_bands,
                    filter: surface.filter(),
                    filter_every_frame: false,
                    transfer_format: array.format(),
                },
                surface: surf,
                // The viewer's target is resized and multisampled: the exact order (a
                // yardstick for `furprt render`) is drawn sorted here.
                order: match surface.order() {
                    furprt::scene::Order::Exact => furprt::scene::Order::Sorted,
                    o => o,
                },
                exact: furprt::render::mesh::ExactDesc {
                    max_pixels: 1,
                    fragments_per_pixel: 1,
                },
                slices: surface.order_slices(),
            },
        )
    };
    let mut modes = Mode::ALL.to_vec();
    let renderer = match make(&modes) {
        Ok(r) => Ok(r),
        Err(e) if matches!(surface, SurfaceView::Mesh(_)) => {
            eprintln!("furprt view: texture mode is off for this mesh: {e}");
            modes.retain(|m| *m != Mode::Texture);
            make(&modes)
        }
        Err(e) => Err(e),
    };
    let renderer = match renderer {
        Ok(r) => r,
        Err(e) => {
            let _ = array.destroy(ctx);
            return Err(e.into());
        }
    };
    let uploaded = ctx.submit_and_wait("furprt view upload", |cmd| {
        // SAFETY: a fresh command buffer; both objects live until the wait ends.
        unsafe {
            array.record_upload(ctx, cmd)?;
            renderer.record_upload(ctx, cmd)
        }
    });
    let mut gpu = Gpu {
        array,
        renderer,
        modes,
        skin: None,
    };
    if let (Ok(()), SurfaceView::Mesh(m)) = (&uploaded, surface) {
        if let Some(s) = &m.skin {
            let desc = SkinDesc {
                bind: &s.bind,
                joints: &s.rig.joints,
                weights: &s.rig.weights,
                joint_count: s.rig.palette.len(),
            };
            match GpuSkin::new(ctx, &desc) {
                Ok(p) => gpu.skin = Some(p),
                Err(e) => {
                    let _ = gpu.destroy(ctx);
                    return Err(e.into());
                }
            }
        }
    }
    match uploaded {
        Ok(()) => Ok(gpu),
        Err(e) => {
            let _ = gpu.destroy(ctx);
            Err(e.into())
        }
    }
}

/// `surface` with its fur dynamics built, so that D can switch them on (docs/dynamics.md).
fn viewable(mut surface: SurfaceView) -> SurfaceView {
    if let Some(m) = surface.motion_mut() {
        m.built = true;
    }
    surface
}

/// The longest frame the fur's springs step by (s): a stalled frame is not a fling.
const MAX_DYNAMICS_STEP: f64 = 0.1;

impl Content {
    /// `scene` (read from `path`, or the default), baked (or from the cache) on `ctx`'s
    /// device.
    pub fn new(
        ctx: &Context,
        scene: Scene,
        path: Option<&Path>,
        mode: Option<Mode>,
        no_cache: bool,
        target: render::TargetDesc,
    ) -> Result<Content> {
        let dir = scene_dir(path);
        let surface = viewable(SurfaceView::from_scene(&scene, dir.as_deref())?);
        let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
        let vol = DensityVolume::from_scene(&scene);
        let baked = transfer(ctx, &scene, &vol, no_cache)?;
        let bands = baked.bands;
        let extras = VoxelExtras::from_scene(&scene, &vol);
        let gpu = build(
            ctx,
            target,
            (&scene, &env),
            &vol,
            &extras,
            &surface,
            &baked,
            bands,
        )?;
        let mut c = Content {
            mode: mode.unwrap_or(scene.render.mode),
            scene,
            path: path.map(Path::to_path_buf),
            surface,
            vol,
            extras,
            baked,
            bands,
            env,
            light: [0.0, 0.0],
            coeffs: vec![],
            no_cache,
            lod: None,
            target,
            clock: 0.0,
            paused: false,
            gpu,
        };
        c.clock = c.scene.mesh.time;
        if !c.gpu.modes.contains(&c.mode) {
            c.mode = c.gpu.modes[0];
        }
        c.relight()?;
        Ok(c)
    }

    /// The environment's coefficients for the light's turn, at the shown bands.
    fn relight(&mut self) -> Result<()> {
        let desc = BakeDesc::from_scene(&self.scene)?;
        self.coeffs = self
            .env
            .rotated(render::light_turn(self.light[0], self.light[1]))
            .project(&Basis::new(self.bands), &desc.directions);
        Ok(())
    }

    pub fn turn_light(&mut self, d_azimuth: f64, d_elevation: f64) -> Result<()> {
        self.light[0] = (self.light[0] + d_azimuth).rem_euclid(360.0);
        self.light[1] = (self.light[1] + d_elevation).clamp(-180.0, 180.0);
        self.relight()
    }

    /// The next level of detail: the scene's rule, then 0, 1, … up to the last, then the rule.
    pub fn next_lod(&mut self) {
        self.lod = match self.lod {
            None => Some(0),
            Some(l) if l < render::lod::MAX_LEVELS => Some(l + 1),
            Some(_) => None,
        };
    }

    /// The next mode the renderer was built with.
    pub fn next_mode(&mut self) {
        let modes = &self.gpu.modes;
        let i = modes.iter().position(|m| *m == self.mode).unwrap_or(0);
        self.mode = modes[(i + 1) % modes.len()];
    }

    /// Shows `bands` bands: the first bands of the bake, or (more than the bake has) a new
    /// bake at `bands` from the cache or the GPU.
    ///
    /// The device must be idle.
    pub fn set_bands(&mut self, ctx: &Context, bands: usize) -> Result<()> {
        if bands == self.bands {
            return Ok(());
        }
        if bands > self.baked.bands {
            let mut scene = self.scene.clone();
            scene.bake.bands = bands as u32;
            scene.validate("the viewer's band count")?;
            eprintln!(
                "furprt view: {bands} bands is more than the bake's {}: baking",
                self.baked.bands
            );
            let baked = transfer(ctx, &scene, &self.vol, self.no_cache)?;
            let extras = &self.extras;
            let gpu = build(
                ctx,
                self.target,
                (&scene, &self.env),
                &self.vol,
                extras,
                &self.surface,
                &baked,
                bands,
            )?;
            self.replace(ctx, gpu)?;
            self.scene = scene;
            self.baked = baked;
        } else {
            if bands == 0 {
                bail!("0 bands: the fewest is 1");
            }
            let gpu = build(
                ctx,
                self.target,
                (&self.scene, &self.env),
                &self.vol,
                &self.extras,
                &self.surface,
                &self.baked,
                bands,
            )?;
            self.replace(ctx, gpu)?;
        }
        self.bands = bands;
        self.relight()
    }

    fn replace(&mut self, ctx: &Context, gpu: Gpu) -> Result<()> {
        let mut old = std::mem::replace(&mut self.gpu, gpu);
        if !self.gpu.modes.contains(&self.mode) {
            self.mode = self.gpu.modes[0];
        }
        old.destroy(ctx)
    }

    /// The next surface: patch → plane → torus → the scene's file, if it names one.
    /// Returns the new surface's camera.
    ///
    /// The device must be idle.
    pub fn next_mesh(&mut self, ctx: &Context) -> Result<Camera> {
        let mut kinds = vec![
            MeshKind::Patch,
            MeshKind::Plane,
            MeshKind::Torus,
            MeshKind::Creature,
        ];
        if !self.scene.mesh.path.is_empty() {
            kinds.push(MeshKind::File);
        }
        let i = kinds
            .iter()
            .position(|k| *k == self.scene.mesh.kind)
            .unwrap_or(0);
        let mut scene = self.scene.clone();
        scene.mesh.kind = kinds[(i + 1) % kinds.len()];
        let dir = scene_dir(self.path.as_deref());
        let surface = viewable(SurfaceView::from_scene(&scene, dir.as_deref())?);
        let gpu = build(
            ctx,
            self.target,
            (&scene, &self.env),
            &self.vol,
            &self.extras,
            &surface,
            &self.baked,
            self.bands,
        )?;
        self.replace(ctx, gpu)?;
        self.scene = scene;
        self.surface = surface;
        Ok(*self.surface.camera_mut())
    }

    /// Reads the scene file again (the same command-line edits applied by `edit`); bakes only
    /// when the bake's inputs changed, and then from the cache where it can. Returns the new
    /// scene's camera.
    ///
    /// The device must be idle.
    pub fn reload(
        &mut self,
        ctx: &Context,
        edit: &dyn Fn(&mut Scene) -> Result<()>,
    ) -> Result<Camera> {
        let Some(path) = self.path.clone() else {
            bail!("the default scene has no file to reload");
        };
        let mut scene = load_scene(Some(&path))?;
        edit(&mut scene)?;
        let dir = scene_dir(Some(&path));
        let surface = viewable(SurfaceView::from_scene(&scene, dir.as_deref())?);
        let env = Environment::from_desc(&scene.environment, dir.as_deref())?;
        let same_bake = furprt::cache::key(&scene) == furprt::cache::key(&self.scene);
        let (vol, baked) = if same_bake {
            eprintln!("furprt view: reloaded; the bake's inputs are unchanged");
            (self.vol.clone(), self.baked.clone())
        } else {
            let vol = DensityVolume::from_scene(&scene);
            let t = transfer(ctx, &scene, &vol, self.no_cache)?;
            (vol, t)
        };
        let bands = self.bands.min(baked.bands);
        // The extras' fields are the render table's, so a reload reads them even when the bake
        // is the same.
        let extras = VoxelExtras::from_scene(&scene, &vol);
        let gpu = build(
            ctx,
            self.target,
            (&scene, &env),
            &vol,
            &extras,
            &surface,
            &baked,
            bands,
        )?;
        self.replace(ctx, gpu)?;
        self.scene = scene;
        self.surface = surface;
        self.env = env;
        self.vol = vol;
        self.extras = extras;
        self.baked = baked;
        self.bands = bands;
        self.relight()?;
        Ok(*self.surface.camera_mut())
    }

    /// Switches the fur's dynamics on or off (D); switched on, every tip restarts in its
    /// static deflection at the next frame.
    pub fn toggle_dynamics(&mut self) -> Result<()> {
        let Some(m) = self.surface.motion_mut() else {
            bail!("the patch's fur does not move: dynamics need a mesh (G)");
        };
        m.on = !m.on;
        let on = m.on;
        if on {
            self.gpu.renderer.reset_dynamics();
        }
        eprintln!(
            "furprt view: fur dynamics {}",
            if on { "on" } else { "off" }
        );
        Ok(())
    }

    /// The exposure the tone map applies (`render.exposure`).
    pub fn exposure(&self) -> f32 {
        self.scene.render.exposure as f32
    }

    /// Whether an animation plays (a rigged file with `mesh.animation`, `--animation`).
    pub fn animated(&self) -> bool {
        self.gpu.skin.is_some()
    }

    /// Moves the animation's clock on by `dt` seconds, unless paused; past the animation's
    /// end it starts again (the last key's time itself is shown).
    pub fn advance(&mut self, dt: f64) {
        if let Some(m) = self.surface.motion_mut() {
            m.tick(dt.clamp(0.0, MAX_DYNAMICS_STEP) as f32);
        }
        if self.paused || !self.animated() {
            return;
        }
        self.clock += dt;
        if let SurfaceView::Mesh(m) = &self.surface {
            if let Some(s) = &m.skin {
                let end = f64::from(s.rig.animations[s.animation].duration());
                if end > 0.0 && self.clock > end {
                    self.clock = self.clock.rem_euclid(end);
                }
            }
        }
    }

    /// The renderer and this frame's description, seen through `camera`, at `size`, in
    /// uniform slot `slot`, posed at the clock's time when an animation plays.
    pub fn frame(&mut self, camera: Camera, size: [u32; 2], slot: usize) -> Result<ViewFrame<'_>> {
        *self.surface.camera_mut() = camera;
        let skin = match (&mut self.gpu.skin, &self.surface, self.gpu.renderer.mesh()) {
            (Some(pass), SurfaceView::Mesh(m), Some((_, upload))) => {
                let s = m
                    .skin
                    .as_ref()
                    .ok_or_else(|| anyhow::anyhow!("no rig to play"))?;
                Some((pass, s.joints(self.clock as f32), upload.skin_targets()?))
            }
            _ => None,
        };
        let mut f = self
            .surface
            .frame(&self.gpu.renderer, &self.coeffs, self.mode, size, 0.0)?
            .with_slot(slot);
        if let Some(l) = self.lod {
            f = f.with_lod(l);
        }
        // A reverse-Z projection, as a reverse-Z engine's would be.
        if self.target.depth == render::DepthConvention::Reverse {
            f = f.with_clip(render::reverse_z());
        }
        Ok(ViewFrame {
            renderer: &mut self.gpu.renderer,
            frame: f,
            skin,
        })
    }

    pub fn destroy(&mut self, ctx: &Context) -> Result<()> {
        self.gpu.destroy(ctx)
    }
}
