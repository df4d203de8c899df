//! `furprt view`: an interactive window, and a host of furprt's record-only API as an engine
//! is one. It owns its Vulkan ([`host`]), its swapchain ([`swapchain`]) and its frames
//! ([`present`]); furprt adopts its device and records into its command buffers
//! ([`content`]). The library has no window code. docs/viewer.md lists the controls and how
//! frame time is measured.

mod content;
mod controls;
mod host;
mod libs;
mod present;
mod swapchain;

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use furprt::gpu::Context;
use furprt::render::{Camera, Mode, Orbit};
use furprt::scene::Scene;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

use crate::args::{GpuArgs, ViewArgs};
use crate::common::{check_output, load_scene};
use content::Content;
use controls::{Action, Mouse};
use host::ViewHost;
use present::{Drawn, Presenter};
use swapchain::Present;

pub use controls::HELP;

#[derive(clap::Args, Debug)]
pub struct ViewCmd {
    scene: Option<PathBuf>,
    #[command(flatten)]
    view: ViewArgs,
    /// How frames reach the window; a mode the surface lacks falls back to fifo, with a
    /// message.
    #[arg(long, value_enum, default_value_t = Present::Fifo)]
    present: Present,
    /// Render this many frames and exit.
    #[arg(long)]
    frames: Option<u32>,
    /// With --frames, save the last frame here (PNG); interactively, where P saves.
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// Start with this many bands: the bake's first ones, or (more than it has) a new bake.
    #[arg(long)]
    bands: Option<usize>,
    /// Play a rigged file's animation (by name or index), skinned on the GPU each frame;
    /// Space pauses it. Default: the scene's mesh.animation.
    #[arg(long, value_name = "NAME|INDEX")]
    animation: Option<String>,
    /// Move the animation on by this many seconds a frame (scripted runs: the same frames on
    /// any machine). Default: the time between frames.
    #[arg(long, value_name = "SECONDS")]
    step: Option<f64>,
    /// Orbit the camera by this many degrees every frame.
    #[arg(long, value_name = "DEG_PER_FRAME", allow_negative_numbers = true)]
    orbit: Option<f32>,
    /// At exit, print per-frame GPU ms and present-to-present ms as JSON.
    #[arg(long)]
    json: bool,
    /// Resize the window before frame N to W×H (a scripted resize: `N:WxH`).
    #[arg(long, value_name = "N:WxH", value_parser = parse_resize)]
    resize_at: Option<(u32, [u32; 2])>,
    /// Press keys before given frames (scripted controls: `N:KEY,…`, KEY a character of the
    /// list below or left, right, up, down, escape, f1; e.g. `2:g,4:m,6:],7:up`).
    #[arg(long, value_name = "N:KEY,…", value_parser = parse_keys)]
    keys: Option<Keys>,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// `--keys`: (frame, key) pairs.
#[derive(Clone, Debug)]
struct Keys(Vec<(u32, String)>);

fn parse_keys(s: &str) -> std::result::Result<Keys, String> {
    s.split(',')
        .map(|item| {
            let bad = || format!("`{item}`: expected N:KEY, e.g. 4:m");
            let (n, key) = item.split_once(':').ok_or_else(bad)?;
            let n = n.trim().parse().map_err(|_| bad())?;
            let key = key.trim().to_string();
            if controls::key_action(&controls::key_named(&key)).is_none() {
                return Err(format!(
                    "`{key}`: not a key of the viewer's (--help lists them)"
                ));
            }
            Ok((n, key))
        })
        .collect::<std::result::Result<_, _>>()
        .map(Keys)
}

fn parse_resize(s: &str) -> std::result::Result<(u32, [u32; 2]), String> {
    let bad = || format!("`{s}`: expected N:WxH, e.g. 10:320x240");
    let (n, size) = s.split_once(':').ok_or_else(bad)?;
    let (w, h) = size.split_once(['x', '×']).ok_or_else(bad)?;
    let n = n.trim().parse().map_err(|_| bad())?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(format!("`{s}`: the size must be at least 1×1"));
    }
    Ok((n, [w, h]))
}

/// What a run measured (`--json`).
#[derive(serde::Serialize)]
struct Report {
    device: String,
    present_mode: String,
    frames: u32,
    extent: [u32; 2],
    swapchain_recreations: u32,
    median_gpu_ms: Option<f64>,
    median_present_ms: Option<f64>,
    gpu_ms: Vec<f64>,
    present_ms: Vec<f64>,
}

fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (!s.is_empty()).then(|| s[s.len() / 2])
}

pub fn run(cmd: ViewCmd) -> Result<()> {
    let has = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    if !has("DISPLAY") {
        bail!(
            "no X11 display: set DISPLAY, or run under Xvfb (xvfb-run -a furprt view …; Wayland \
             desktops: through XWayland)"
        );
    }
    if cmd.frames == Some(0) {
        bail!("--frames = 0 is out of range; allowed: 1 or more");
    }
    if let Some(p) = &cmd.screenshot {
        check_output(p)?;
        if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            bail!("{}: the screenshot must end in .png", p.display());
        }
    }
    let mut scene = load_scene(cmd.scene.as_deref())?;
    if let Some(a) = &cmd.animation {
        scene.mesh.animation = a.clone();
    }
    if let Some(s) = cmd.step {
        if !(s.is_finite() && (0.0..=3600.0).contains(&s)) {
            bail!("--step = {s} is out of range; allowed: 0 ..= 3600 seconds");
        }
    }
    cmd.view.apply(&mut scene)?;
    let size = [
        cmd.view.width.unwrap_or(scene.render.width),
        cmd.view.height.unwrap_or(scene.render.height),
    ];
    if let Some(missing) = libs::first_missing(libs::WINDOW_LIBRARIES) {
        bail!("opening the display: {missing}");
    }
    let event_loop = EventLoop::new().map_err(|e| anyhow!("opening the display: {e}"))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        cmd,
        scene: Some(scene),
        size,
        viewer: None,
        error: None,
    };
    let ran = event_loop.run_app(&mut app);
    let finished = app.viewer.take().map(Viewer::finish);
    if let Some(e) = app.error {
        if let Some(Err(f)) = finished {
            eprintln!("furprt view: also at teardown: {f:#}");
        }
        return Err(e);
    }
    ran.map_err(|e| anyhow!("the window's event loop: {e}"))?;
    let Some(finished) = finished else {
        bail!("the window was never shown");
    };
    let (report, shot) = finished?;
    if let (Some(img), Some(path)) = (shot, &app.cmd.screenshot) {
        furprt::output::sheet::write_sheet(path, &img)?;
        eprintln!("view: wrote {}", path.display());
    }
    if app.cmd.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    eprintln!(
        "view: {} frames on {}; median {:.1} ms GPU, {:.1} ms present to present",
        report.frames,
        report.device,
        report.median_gpu_ms.unwrap_or(f64::NAN),
        report.median_present_ms.unwrap_or(f64::NAN)
    );
    Ok(())
}

struct App {
    cmd: ViewCmd,
    /// The scene until the window opens.
    scene: Option<Scene>,
    size: [u32; 2],
    viewer: Option<Viewer>,
    error: Option<anyhow::Error>,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        let Some(scene) = self.scene.take() else {
            return;
        };
        match Viewer::new(el, &self.cmd, scene, self.size) {
            Ok(v) => self.viewer = Some(v),
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(v) = &mut self.viewer else {
            return;
        };
        match v.event(&self.cmd, event) {
            Ok(true) => {}
            Ok(false) => el.exit(),
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn about_to_wait(&mut self, _el: &ActiveEventLoop) {
        if let Some(v) = &self.viewer {
            v.window.request_redraw();
        }
    }
}

/// The open window and everything drawn into it.
struct Viewer {
    host: ViewHost,
    ctx: Context,
    presenter: Presenter,
    content: Content,
    camera: Camera,
    orbit: Orbit,
    mouse: Mouse,
    /// The swapchain must be recreated before the next frame.
    stale: bool,
    resized: bool,
    /// The last frame whose `--keys` were pressed (a frame may be tried again when the
    /// swapchain was out of date).
    keyed: Option<u32>,
    frames: u32,
    shot: bool,
    shots: u32,
    last_shot: Option<image::RgbImage>,
    title_at: Instant,
    title_frames: u32,
    /// When the last frame's pose was taken (the animation's clock follows it).
    played_at: Instant,
    /// Dropped last: the surface is destroyed before the window.
    window: Window,
}

impl Viewer {
    fn new(el: &ActiveEventLoop, cmd: &ViewCmd, scene: Scene, size: [u32; 2]) -> Result<Viewer> {
        let window = el
            .create_window(
                Window::default_attributes()
                    .with_title("furprt view")
                    .with_inner_size(PhysicalSize::new(size[0], size[1])),
            )
            .map_err(|e| anyhow!("opening the window: {e}"))?;
        let host = ViewHost::new(&window, cmd.gpu.validate, cmd.gpu.name.as_deref())?;
        // SAFETY: the context is dropped in `finish` (or below), before the host.
        let ctx = match unsafe { host.adopt() } {
            Ok(c) => c,
            Err(e) => {
                let _ = host.destroy();
                return Err(e);
            }
        };
        let mode = cmd.view.mode.map(Mode::from);
        let (path, target) = (cmd.scene.as_deref(), cmd.view.target());
        // A target the device cannot draw is one line before any bake.
        let content = target
            .check(&ctx)
            .map_err(anyhow::Error::from)
            .and_then(|()| Content::new(&ctx, scene, path, mode, cmd.view.no_cache, target));
        let mut content = match content {
            Ok(c) => c,
            Err(e) => {
                drop(ctx);
                let _ = host.destroy();
                return Err(e);
            }
        };
        if let Some(b) = cmd.bands {
            if let Err(e) = content.set_bands(&ctx, b) {
                let _ = content.destroy(&ctx);
                drop(ctx);
                let _ = host.destroy();
                return Err(e);
            }
        }
        let inner = window.inner_size();
        let presenter = Presenter::new(
            &host,
            &ctx,
            [inner.width, inner.height],
            cmd.present.mode(),
            target,
        );
        let presenter = match presenter {
            Ok(p) => p,
            Err(e) => {
                let _ = content.destroy(&ctx);
                drop(ctx);
                let _ = host.destroy();
                return Err(e);
            }
        };
        if let Some(m) = &presenter.present_message {
            eprintln!("furprt view: {m}");
        }
        let camera = *content.surface.camera_mut();
        eprintln!("furprt view on {}; H lists the controls", host.device_name);
        Ok(Viewer {
            host,
            ctx,
            presenter,
            content,
            camera,
            orbit: Orbit::from_camera(&camera),
            mouse: Mouse::default(),
            stale: false,
            resized: false,
            keyed: None,
            frames: 0,
            shot: false,
            shots: 0,
            last_shot: None,
            title_at: Instant::now(),
            title_frames: 0,
            played_at: Instant::now(),
            window,
        })
    }

    /// Handles one window event; `false`: the viewer is done.
    fn event(&mut self, cmd: &ViewCmd, event: WindowEvent) -> Result<bool> {
        match event {
            WindowEvent::CloseRequested => return Ok(false),
            WindowEvent::Resized(_) => self.stale = true,
            WindowEvent::RedrawRequested => return self.redraw(cmd),
            WindowEvent::ModifiersChanged(m) => self.mouse.shift = m.state().shift_key(),
            WindowEvent::MouseInput { state, button, .. } => self.mouse.button(button, state),
            WindowEvent::CursorMoved { position, .. } => {
                let h = self.window.inner_size().height;
                if let Some(a) = self.mouse.moved(position.x, position.y, h) {
                    return self.act(cmd, a);
                }
            }
            WindowEvent::MouseWheel { delta, .. } => return self.act(cmd, controls::wheel(delta)),
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                if let Some(a) = controls::key_action(&event.logical_key) {
                    return self.act(cmd, a);
                }
            }
            _ => {}
        }
        Ok(true)
    }

    /// Applies an action; a refused change (a band count the mesh cannot draw, a scene file
    /// with an error) prints one line and leaves the view as it was.
    fn act(&mut self, cmd: &ViewCmd, action: Action) -> Result<bool> {
        let moved = |v: &mut Viewer| v.camera = v.orbit.camera();
        let changed: Result<()> = match action {
            Action::Orbit(a, e) => {
                self.orbit.orbit(a, e);
                moved(self);
                Ok(())
            }
            Action::Pan(x, y) => {
                self.orbit.pan(x, y);
                moved(self);
                Ok(())
            }
            Action::Zoom(f) => {
                self.orbit.zoom(f);
                moved(self);
                Ok(())
            }
            Action::TurnLight(a, e) => self.content.turn_light(a, e),
            Action::NextMode => {
                self.content.next_mode();
                Ok(())
            }
            Action::NextLod => {
                self.content.next_lod();
                Ok(())
            }
            Action::Bands(d) => self.idle().and_then(|()| {
                let b = (self.content.bands as i64 + d as i64).max(0) as usize;
                self.content.set_bands(&self.ctx, b)
            }),
            Action::NextMesh => self.idle().and_then(|()| {
                let c = self.content.next_mesh(&self.ctx)?;
                self.reset_camera(c);
                Ok(())
            }),
            Action::Reload => self.idle().and_then(|()| {
                let c = self.content.reload(&self.ctx, &|s| cmd.view.apply(s))?;
                self.reset_camera(c);
                Ok(())
            }),
            Action::ResetCamera => {
                let c = *self.content.surface.camera_mut();
                self.reset_camera(c);
                Ok(())
            }
            Action::Pause => {
                self.content.paused = !self.content.paused;
                if !self.content.animated() {
                    eprintln!("furprt view: nothing to pause: no animation plays (--animation)");
                }
                Ok(())
            }
            Action::Dynamics => self.idle().and_then(|()| self.content.toggle_dynamics()),
            Action::Screenshot => {
                self.shot = true;
                Ok(())
            }
            Action::Help => {
                eprintln!("{HELP}");
                Ok(())
            }
            Action::Quit => return Ok(false),
        };
        if let Err(e) = changed {
            eprintln!("furprt view: {e:#}");
        }
        Ok(true)
    }

    fn reset_camera(&mut self, camera: Camera) {
        self.camera = camera;
        self.orbit = Orbit::from_camera(&camera);
    }

    fn idle(&self) -> Result<()> {
        // SAFETY: waiting has no precondition.
        unsafe { self.host.device.device_wait_idle() }.map_err(|e| anyhow!("vkDeviceWaitIdle: {e}"))
    }

    /// Draws one frame; `false` once `--frames` are drawn.
    fn redraw(&mut self, cmd: &ViewCmd) -> Result<bool> {
        if let Some((n, [w, h])) = cmd.resize_at {
            if self.frames == n && !self.resized {
                let _ = self.window.request_inner_size(PhysicalSize::new(w, h));
                self.resized = true;
            }
        }
        let frame = self.frames;
        if self.keyed != Some(frame) {
            self.keyed = Some(frame);
            for (_, key) in cmd
                .keys
                .iter()
                .flat_map(|k| &k.0)
                .filter(|(n, _)| *n == frame)
            {
                if let Some(a) = controls::key_action(&controls::key_named(key)) {
                    if !self.act(cmd, a)? {
                        return Ok(false);
                    }
                }
            }
        }
        if self.stale || self.presenter.swapchain.is_none() {
            let s = self.window.inner_size();
            let msg = self.presenter.recreate(
                &self.host,
                &self.ctx,
                [s.width, s.height],
                cmd.present.mode(),
            )?;
            if let Some(m) = msg {
                eprintln!("furprt view: {m}");
            }
            self.stale = false;
            if self.presenter.swapchain.is_none() {
                // Minimised: nothing to draw into until the window has an area again.
                std::thread::sleep(std::time::Duration::from_millis(20));
                return Ok(true);
            }
        }
        if self.frames > 0 {
            if let Some(deg) = cmd.orbit {
                self.orbit.orbit(deg.to_radians(), 0.0);
                self.camera = self.orbit.camera();
            }
        }
        if self.frames > 0 {
            let dt = cmd
                .step
                .unwrap_or_else(|| self.played_at.elapsed().as_secs_f64());
            self.content.advance(dt);
        }
        self.played_at = Instant::now();
        let last = cmd.frames.is_some_and(|n| self.frames + 1 >= n);
        let want_shot = self.shot || (last && cmd.screenshot.is_some());
        let (drawn, img) = self.presenter.draw(
            &self.host,
            &self.ctx,
            &mut self.content,
            self.camera,
            want_shot,
        )?;
        match drawn {
            Drawn::Skipped => {
                self.stale = true;
                return Ok(true);
            }
            Drawn::Stale => self.stale = true,
            Drawn::Presented => {}
        }
        self.frames += 1;
        if let Some(img) = img {
            if last && cmd.frames.is_some() {
                self.last_shot = Some(img);
            } else {
                self.shot = false;
                self.shots += 1;
                let path = cmd
                    .screenshot
                    .clone()
                    .unwrap_or_else(|| PathBuf::from(format!("furprt-view-{}.png", self.shots)));
                match furprt::output::sheet::write_sheet(&path, &img) {
                    Ok(()) => eprintln!("furprt view: wrote {}", path.display()),
                    Err(e) => eprintln!("furprt view: {e}"),
                }
            }
        }
        self.title(cmd);
        Ok(!last)
    }

    /// The title: mode, bands, GPU ms, FPS and device, twice a second.
    fn title(&mut self, _cmd: &ViewCmd) {
        self.title_frames += 1;
        let dt = self.title_at.elapsed().as_secs_f64();
        if dt < 0.5 {
            return;
        }
        let gpu = self.presenter.gpu_ms.last().copied().unwrap_or(f64::NAN);
        let mode = format!("{:?}", self.content.mode).to_lowercase();
        let lod = self
            .content
            .lod
            .map_or("scene's lod".into(), |l| format!("lod {l}"));
        let clock = match (self.content.animated(), self.content.paused) {
            (false, _) => String::new(),
            (true, false) => format!(" · t {:.2} s", self.content.clock),
            (true, true) => format!(" · t {:.2} s, paused", self.content.clock),
        };
        self.window.set_title(&format!(
            "furprt view — {mode} · {} bands · {lod}{clock} · GPU {gpu:.1} ms · {:.1} FPS · {}",
            self.content.bands,
            self.title_frames as f64 / dt,
            self.host.device_name
        ));
        self.title_at = Instant::now();
        self.title_frames = 0;
    }

    /// Tears everything down in order and checks it: no allocation left in furprt's context
    /// or the viewer's allocator, no validation message. Returns the report and the last
    /// frame's screenshot.
    fn finish(self) -> Result<(Report, Option<image::RgbImage>)> {
        let Viewer {
            host,
            ctx,
            mut presenter,
            mut content,
            frames,
            last_shot,
            window,
            ..
        } = self;
        let settled = presenter.settle(&host);
        let report = Report {
            device: host.device_name.clone(),
            present_mode: presenter
                .swapchain
                .as_ref()
                .map(|s| format!("{:?}", s.present_mode))
                .unwrap_or_default(),
            frames,
            extent: presenter.extent(),
            swapchain_recreations: presenter.recreations,
            median_gpu_ms: median(&presenter.gpu_ms),
            median_present_ms: median(&presenter.present_ms),
            gpu_ms: presenter.gpu_ms.clone(),
            present_ms: presenter.present_ms.clone(),
        };
        presenter.destroy(&host, &ctx);
        let destroyed = content.destroy(&ctx);
        let live = ctx.live_allocations();
        drop(ctx);
        let torn = host.destroy();
        drop(window);
        settled?;
        destroyed?;
        torn?;
        if !live.is_empty() {
            bail!("furprt left allocations behind: {live:?}");
        }
        let n = host::MESSAGES.load(Ordering::SeqCst);
        if n > 0 {
            bail!("validation reported {n} message(s)");
        }
        Ok((report, last_shot))
    }
}
