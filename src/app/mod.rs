//! `omnibot drive`: the interactive sandbox. A winit window drawn by [`crate::render`]: click the
//! floor to send the robot there (drag to set its heading, shift-click to add waypoints), drive it
//! with the keyboard, drop payloads on it, switch its controller, and watch it adapt.
//!
//! Physics runs at the scene's fixed dt in real time (an accumulator, 0.25×–8×), decoupled from the
//! frame rate. Owns the window, input and camera; the simulation goes through [`Sim`]'s public
//! API only, and drawing through [`Renderer`].

mod camera;
mod panel;

use crate::control::Estimates;
use crate::render::{AdapterChoice, RenderError, Renderer, wgpu, write_png};
use crate::robot::Vec3;
use crate::scene::{ActionSpec, LimitsSpec, PoseSpec, Scene, SceneError};
use crate::sim::{PlantChoice, Sim, SimError};
use crate::snapshot::Snapshot;
use camera::OrbitCamera;
use panel::Panel;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, ModifiersState, PhysicalKey};
use winit::window::{Window, WindowId};

/// Why the sandbox could not run.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(
        "cannot open a window: {0} (a display is needed: on a headless machine run under xvfb-run)"
    )]
    Window(String),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{path}: cannot write: {reason}")]
    Write { path: PathBuf, reason: String },
}

/// How `omnibot drive` starts.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// The scene; `None`: the built-in playground.
    pub scene: Option<Scene>,
    pub plant: PlantChoice,
    pub adapter: AdapterChoice,
    /// Inner window size (px).
    pub size: (u32, u32),
    /// Start in the top view.
    pub top: bool,
    /// Write the sandbox's state here as JSON when it closes.
    pub state_file: Option<PathBuf>,
    /// Where F12 saves screenshots.
    pub screenshot_dir: PathBuf,
}

/// The playground: one robot on Rapier, an ice patch and a few obstacles.
pub const PLAYGROUND: &str = include_str!("../../assets/scenes/playground.ron");

/// The shipped scenes keys 1–9 load.
const SCENES: [(&str, &str); 9] = [
    (
        "paper-stabilize.ron",
        include_str!("../../assets/scenes/paper-stabilize.ron"),
    ),
    (
        "paper-line.ron",
        include_str!("../../assets/scenes/paper-line.ron"),
    ),
    (
        "paper-ellipse.ron",
        include_str!("../../assets/scenes/paper-ellipse.ron"),
    ),
    (
        "figure-eight.ron",
        include_str!("../../assets/scenes/figure-eight.ron"),
    ),
    (
        "payload-change.ron",
        include_str!("../../assets/scenes/payload-change.ron"),
    ),
    (
        "ice-patch.ron",
        include_str!("../../assets/scenes/ice-patch.ron"),
    ),
    (
        "compare.ron",
        include_str!("../../assets/scenes/compare.ron"),
    ),
    ("fleet.ron", include_str!("../../assets/scenes/fleet.ron")),
    ("push.ron", include_str!("../../assets/scenes/push.ron")),
];

/// An interactive session is long; the clock needs an end. It runs in real time, so the limit on
/// run lengths (`Sim::new`) does not apply.
const SESSION_S: f64 = 24.0 * 3600.0;
/// Trail points drawn per robot (60 s at 100 Hz).
const DRAWN_TRAIL: usize = 6000;
/// Keyboard driving: speeds and accelerations.
const DRIVE_SPEED_MPS: f64 = 0.3;
const DRIVE_TURN_RAD_S: f64 = 0.8;
const DRIVE_ACCEL: [f64; 3] = [0.5, 0.5, 1.5];
/// A payload box dropped with P (kg, kg·m²).
const PAYLOAD_KG: f64 = 10.0;
const PAYLOAD_INERTIA: f64 = 0.3;
const SPEEDS: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

pub const HELP: &str = "\
omnibot drive — keys and mouse
  left click            send the robot to that point (drag before releasing: its heading)
  shift + left click    add a waypoint to a path (release shift to keep adding)
  W A S D, Q E          drive by hand (translate, rotate); F: world / robot frame
  right drag            orbit          middle drag  pan          wheel  zoom
  T                     top view / orbit view
  P                     drop a 10 kg payload on the robot (shift+P: take one off)
  I                     take the ice off the floor / put it back
  Tab                   adaptive / fixed-gain controller
  R                     reset the scene          1–9  load a shipped scene
  Space                 pause          + / -  speed 0.25×–8×
  F12                   save a screenshot PNG
  G                     hide / show the panel
  H                     this help          Esc  quit";

/// What the sandbox is doing, kept between frames.
struct Session {
    opts: DriveOptions,
    scene: Scene,
    sim: Sim,
    robot: String,
    camera: OrbitCamera,
    paused: bool,
    speed_index: usize,
    accumulator_s: f64,
    last_frame: Option<Instant>,
    robot_frame: bool,
    keys: std::collections::HashSet<KeyCode>,
    modifiers: ModifiersState,
    cursor: (f64, f64),
    /// Left button: where it went down on the ground and where the cursor is now.
    goal_drag: Option<([f64; 2], [f64; 2])>,
    waypoints: Vec<[f64; 3]>,
    right_drag: Option<(f64, f64)>,
    middle_drag: Option<(f64, f64)>,
    adaptive: bool,
    last_goal: Option<[f64; 3]>,
    frame_ms: Vec<f64>,
    sim_time_at_start: f64,
    wall_start: Instant,
    shots: usize,
    error: Option<AppError>,
    panel: Panel,
    /// Slippery patches taken away with I, to put back.
    ice_removed: Vec<crate::plant::Zone>,
}

struct Gfx {
    instance: wgpu::Instance,
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    offscreen: Option<Renderer>,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

struct App {
    session: Session,
    gfx: Option<Gfx>,
    display: winit::event_loop::OwnedDisplayHandle,
}

fn first_robot(sim: &Sim) -> String {
    sim.robot_names()
        .first()
        .map_or("robot".into(), |s| s.to_string())
}

impl Session {
    fn new(opts: DriveOptions) -> Result<Self, AppError> {
        let scene = match &opts.scene {
            Some(s) => s.clone(),
            None => Scene::parse(PLAYGROUND, "playground.ron")?,
        };
        let sim = Sim::new_unbounded(&scene, opts.plant, Some(SESSION_S))?;
        let aspect = opts.size.0 as f32 / opts.size.1.max(1) as f32;
        let camera = OrbitCamera::framing(&sim.snapshot(), aspect, opts.top);
        Ok(Self {
            robot: first_robot(&sim),
            scene,
            sim,
            camera,
            paused: false,
            speed_index: 2,
            accumulator_s: 0.0,
            last_frame: None,
            robot_frame: false,
            keys: Default::default(),
            modifiers: ModifiersState::empty(),
            cursor: (0.0, 0.0),
            goal_drag: None,
            waypoints: Vec::new(),
            right_drag: None,
            middle_drag: None,
            adaptive: true,
            last_goal: None,
            frame_ms: Vec::new(),
            sim_time_at_start: 0.0,
            wall_start: Instant::now(),
            shots: 0,
            error: None,
            panel: Panel::default(),
            ice_removed: Vec::new(),
            opts,
        })
    }

    fn load(&mut self, scene: Scene) -> Result<(), AppError> {
        self.sim = Sim::new_unbounded(&scene, self.opts.plant, Some(SESSION_S))?;
        self.robot = first_robot(&self.sim);
        self.scene = scene;
        self.adaptive = true;
        self.waypoints.clear();
        self.last_goal = None;
        self.accumulator_s = 0.0;
        self.panel.clear();
        self.ice_removed.clear();
        let aspect = self.camera.aspect;
        self.camera = OrbitCamera::framing(&self.sim.snapshot(), aspect, self.camera.top);
        Ok(())
    }

    /// Advances the simulation by the real time since the last frame times the speed.
    fn step_physics(&mut self) -> Result<(), AppError> {
        let now = Instant::now();
        let real_dt = self
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64())
            .min(0.25);
        self.last_frame = Some(now);
        self.steer()?;
        if self.paused {
            return Ok(());
        }
        let dt = self.scene.dt_s;
        self.accumulator_s += real_dt * SPEEDS[self.speed_index];
        // At most a quarter second of simulation per frame, so a slow frame cannot snowball.
        let max_steps = (0.25 * SPEEDS[self.speed_index] / dt).ceil() as usize;
        let mut steps = 0;
        let panel = &mut self.panel;
        while self.accumulator_s >= dt && steps < max_steps && !self.sim.is_done() {
            self.sim.advance(&mut |row| panel.record(row, 0))?;
            self.accumulator_s -= dt;
            steps += 1;
        }
        if steps == max_steps {
            self.accumulator_s = 0.0;
        }
        Ok(())
    }

    /// Keyboard driving: the held keys set a velocity the reference follows.
    fn steer(&mut self) -> Result<(), AppError> {
        let k = |c| self.keys.contains(&c);
        let mut v = Vec3::zeros();
        if k(KeyCode::KeyW) {
            v.y += DRIVE_SPEED_MPS;
        }
        if k(KeyCode::KeyS) {
            v.y -= DRIVE_SPEED_MPS;
        }
        if k(KeyCode::KeyD) {
            v.x += DRIVE_SPEED_MPS;
        }
        if k(KeyCode::KeyA) {
            v.x -= DRIVE_SPEED_MPS;
        }
        if k(KeyCode::KeyQ) {
            v.z += DRIVE_TURN_RAD_S;
        }
        if k(KeyCode::KeyE) {
            v.z -= DRIVE_TURN_RAD_S;
        }
        let driving = v != Vec3::zeros();
        let snap_robot = self.robot_pose();
        if self.robot_frame
            && let Some(p) = snap_robot
        {
            let (s, c) = p[2].sin_cos();
            v = Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z);
        }
        if driving || self.teleop_moving() {
            self.last_goal = None;
            self.sim.steer(
                &self.robot,
                v,
                Vec3::new(DRIVE_ACCEL[0], DRIVE_ACCEL[1], DRIVE_ACCEL[2]),
                0.3,
            )?;
        }
        Ok(())
    }

    /// Whether a hand-driven reference is still moving (it keeps being steered to a stop).
    fn teleop_moving(&self) -> bool {
        self.last_goal.is_none()
            && self
                .sim
                .snapshot_robot(&self.robot)
                .is_some_and(|r| r.reference_speed > 1e-4)
    }

    fn robot_pose(&self) -> Option<[f64; 3]> {
        self.sim.snapshot_robot(&self.robot).map(|r| r.pose)
    }

    fn snapshot(&self) -> Snapshot {
        let mut snap = self.sim.snapshot();
        for r in &mut snap.robots {
            if r.trail.len() > DRAWN_TRAIL {
                r.trail.drain(..r.trail.len() - DRAWN_TRAIL);
            }
            if r.measured_trail.len() > DRAWN_TRAIL {
                r.measured_trail
                    .drain(..r.measured_trail.len() - DRAWN_TRAIL);
            }
        }
        // The goal being placed: an arrow from the press point towards the cursor.
        if let Some((a, b)) = self.goal_drag
            && let Some(r) = snap.robots.iter_mut().find(|r| r.name == self.robot)
        {
            r.goal = Some([a[0], a[1], drag_heading(a, b, r.pose[2])]);
        }
        snap
    }

    fn send_goal(&mut self, pose: [f64; 3]) -> Result<(), AppError> {
        let spec = |p: [f64; 3]| PoseSpec {
            x: p[0],
            y: p[1],
            theta: p[2],
        };
        if self.modifiers.shift_key() {
            self.waypoints.push(pose);
            self.sim.schedule(
                Some(&self.robot),
                ActionSpec::NewPath {
                    poses: self.waypoints.iter().map(|&p| spec(p)).collect(),
                    limits: LimitsSpec::default(),
                },
            )?;
        } else {
            self.waypoints.clear();
            self.sim.schedule(
                Some(&self.robot),
                ActionSpec::NewGoal {
                    pose: spec(pose),
                    limits: LimitsSpec::default(),
                },
            )?;
        }
        self.last_goal = Some(pose);
        Ok(())
    }

    /// Builds the robot's controller from the panel's settings, starting from its estimates now.
    fn apply_controller(&mut self) -> Result<(), AppError> {
        let est = self
            .sim
            .snapshot_robot(&self.robot)
            .and_then(|r| r.estimates)
            .unwrap_or(Estimates {
                m_hat_kg: 35.0,
                j_hat_kg_m2: 10.0,
                k_hat_n: 15.0,
            });
        let mut params = self
            .sim
            .robot_params()
            .into_iter()
            .next()
            .unwrap_or_default();
        params.voltage_limit_v = self.panel.settings.voltage_limit_v;
        let spec = self
            .panel
            .settings
            .controller([est.m_hat_kg, est.j_hat_kg_m2, est.k_hat_n]);
        self.sim
            .set_controller(&self.robot, crate::scene::build_controller(&spec, &params))?;
        self.adaptive = self.panel.settings.adaptive;
        Ok(())
    }

    /// I: takes the slippery patches (μ < 0.3) off the floor, or puts them back.
    fn toggle_ice(&mut self) {
        let mut zones = self.sim.zones();
        if self.ice_removed.is_empty() {
            let (ice, rest): (Vec<_>, Vec<_>) = zones.into_iter().partition(|z| z.mu < 0.3);
            if !ice.is_empty() && self.sim.set_zones(rest) {
                self.ice_removed = ice;
            }
        } else {
            zones.append(&mut self.ice_removed);
            self.sim.set_zones(zones);
        }
    }

    /// Tab: adaptive ⇄ fixed gains, the estimates frozen where they are.
    fn switch_controller(&mut self) -> Result<(), AppError> {
        self.panel.settings.adaptive = !self.adaptive;
        self.apply_controller()
    }

    /// The panel's sensor and wheel model, applied by reloading the scene.
    fn apply_and_reset(&mut self) -> Result<(), AppError> {
        let mut scene = self.scene.clone();
        for r in &mut scene.robots {
            r.sensor = if self.panel.settings.encoders {
                crate::scene::SensorSpec::Encoders {
                    pulses_per_rev: 300,
                    quadrature: true,
                    velocity_window_s: 0.05,
                }
            } else {
                crate::scene::SensorSpec::Truth
            };
        }
        if let crate::scene::PlantSpec::Rapier(r) = &mut scene.plant {
            if self.panel.settings.rollers {
                scene = scene.on_roller_wheels();
            } else {
                r.wheels = crate::scene::WheelSpec::Contact;
            }
        }
        self.load(scene)?;
        self.apply_controller()
    }

    /// The window's width left of the panel (px).
    fn scene_width(&self, width: u32, scale: f64) -> u32 {
        if self.panel.hidden {
            width
        } else {
            let panel = (f64::from(panel::WIDTH_POINTS) * scale).round() as u32;
            width.saturating_sub(panel).max(1)
        }
    }

    /// The panel's first lines: time, speed, frame rate, real-time factor.
    fn status(&self) -> String {
        let recent = &self.frame_ms[self.frame_ms.len().saturating_sub(30)..];
        let ms = recent.iter().sum::<f64>() / recent.len().max(1) as f64;
        let wall = self.wall_start.elapsed().as_secs_f64();
        format!(
            "{} — t = {:.1} s{}\nspeed {}×, {:.0} fps ({:.1} ms), real-time factor {:.2}\n{} frame — H: help",
            self.scene.display_name(),
            self.sim.time_s(),
            if self.paused { " (paused)" } else { "" },
            SPEEDS[self.speed_index],
            1000.0 / ms.max(1e-3),
            ms,
            self.sim.time_s() / wall.max(1e-9),
            if self.robot_frame { "robot" } else { "world" },
        )
    }

    fn title(&self) -> String {
        let fps = self.frame_ms.len().checked_sub(1).map_or(0.0, |_| {
            let recent = &self.frame_ms[self.frame_ms.len().saturating_sub(30)..];
            1000.0 / (recent.iter().sum::<f64>() / recent.len() as f64).max(1e-3)
        });
        format!(
            "omnibot — {} — t = {:.1} s, {}× {}{} — {} — {:.0} fps — H: help",
            self.scene.display_name(),
            self.sim.time_s(),
            SPEEDS[self.speed_index],
            if self.paused { "(paused) " } else { "" },
            if self.robot_frame {
                "robot frame"
            } else {
                "world frame"
            },
            if self.adaptive {
                "adaptive"
            } else {
                "fixed gains"
            },
            fps
        )
    }

    /// The state file: what happened in the session, for scripts and tests.
    fn state_json(&self) -> serde_json::Value {
        let snap = self.sim.snapshot();
        let wall = self.wall_start.elapsed().as_secs_f64();
        let mut ms = self.frame_ms.clone();
        ms.sort_by(f64::total_cmp);
        let median = ms.get(ms.len() / 2).copied();
        serde_json::json!({
            "scene": self.scene.display_name(),
            "t_s": self.sim.time_s(),
            "paused": self.paused,
            "speed": SPEEDS[self.speed_index],
            "controller": if self.adaptive { "adaptive" } else { "fixed" },
            "last_goal": self.last_goal,
            "frames": self.frame_ms.len(),
            "median_frame_ms": median,
            "real_time_factor": (self.sim.time_s() - self.sim_time_at_start) / wall.max(1e-9),
            "robots": snap.robots.iter().map(|r| serde_json::json!({
                "name": r.name,
                "pose": r.pose,
                "goal": r.goal,
                "reference_pose": r.reference_pose,
                "mass_kg": r.mass_kg,
                "payloads": r.payloads.len(),
                "estimates": r.estimates.map(|e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n]),
            })).collect::<Vec<_>>(),
        })
    }

    fn key(&mut self, code: KeyCode, el: &ActiveEventLoop) -> Result<(), AppError> {
        match code {
            KeyCode::Escape => el.exit(),
            KeyCode::Space => self.paused = !self.paused,
            KeyCode::Equal | KeyCode::NumpadAdd => {
                self.speed_index = (self.speed_index + 1).min(SPEEDS.len() - 1)
            }
            KeyCode::Minus | KeyCode::NumpadSubtract => {
                self.speed_index = self.speed_index.saturating_sub(1)
            }
            KeyCode::KeyT => self.camera.top = !self.camera.top,
            KeyCode::KeyF => self.robot_frame = !self.robot_frame,
            KeyCode::KeyH => self.panel.show_help = !self.panel.show_help,
            KeyCode::KeyG => self.panel.hidden = !self.panel.hidden,
            KeyCode::KeyI => self.toggle_ice(),
            KeyCode::KeyP => {
                let sign = if self.modifiers.shift_key() {
                    -1.0
                } else {
                    1.0
                };
                self.sim.schedule(
                    Some(&self.robot),
                    ActionSpec::AddPayload {
                        mass_kg: sign * PAYLOAD_KG,
                        inertia_kg_m2: sign * PAYLOAD_INERTIA,
                    },
                )?;
            }
            KeyCode::Tab => self.switch_controller()?,
            KeyCode::KeyR => {
                let scene = self.scene.clone();
                self.load(scene)?;
            }
            KeyCode::F12 => self.screenshot_pending(),
            _ => {
                let digits = [
                    KeyCode::Digit1,
                    KeyCode::Digit2,
                    KeyCode::Digit3,
                    KeyCode::Digit4,
                    KeyCode::Digit5,
                    KeyCode::Digit6,
                    KeyCode::Digit7,
                    KeyCode::Digit8,
                    KeyCode::Digit9,
                ];
                if let Some(i) = digits.iter().position(|d| *d == code) {
                    let (name, text) = SCENES[i];
                    let scene = Scene::parse(text, name)?;
                    self.load(scene)?;
                }
            }
        }
        Ok(())
    }

    fn screenshot_pending(&mut self) {
        self.shots += 1;
    }
}

/// The heading of a goal dragged from `a` to `b`: towards `b`, or the robot's own when the drag
/// is shorter than 2 cm.
fn drag_heading(a: [f64; 2], b: [f64; 2], current: f64) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    if dx.hypot(dy) < 0.02 {
        current
    } else {
        dy.atan2(dx)
    }
}

impl App {
    fn init_gfx(&mut self, el: &ActiveEventLoop) -> Result<(), AppError> {
        let (w, h) = self.session.opts.size;
        let attrs = Window::default_attributes()
            .with_title("omnibot")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            el.create_window(attrs)
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
        let mut found = Vec::new();
        let mut chosen = None;
        for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                ..wgpu::InstanceDescriptor::new_with_display_handle(Box::new(self.display.clone()))
            });
            let Ok(surface) = instance.create_surface(window.clone()) else {
                continue;
            };
            let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
            crate::render::gpu::sort_adapters(&mut adapters);
            found.extend(adapters.iter().map(crate::render::gpu::describe));
            if let Some(a) = adapters.into_iter().find(|a| {
                a.is_surface_supported(&surface)
                    && crate::render::gpu::matches(&self.session.opts.adapter, a)
            }) {
                chosen = Some((instance, surface, a));
                break;
            }
        }
        let Some((instance, surface, adapter)) = chosen else {
            return Err(crate::render::gpu::no_adapter(&self.session.opts.adapter, &found).into());
        };
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| AppError::Window("the adapter cannot present to this window".into()))?;
        // Colours are sRGB-encoded already: prefer a plain UNORM format.
        let caps = surface.get_capabilities(&adapter);
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        let renderer = Renderer::for_window(&adapter, config.format)?;
        surface.configure(renderer.device(), &config);
        eprintln!(
            "drive: adapter {}, surface {:?}, {}× MSAA",
            crate::render::gpu::describe(&adapter),
            config.format,
            renderer.sample_count()
        );
        self.session.camera.aspect =
            self.session
                .scene_width(config.width, window.scale_factor()) as f32
                / config.height.max(1) as f32;
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(renderer.max_dimension() as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(
            renderer.device(),
            config.format,
            egui_wgpu::RendererOptions::default(),
        );
        self.gfx = Some(Gfx {
            instance,
            window,
            surface,
            config,
            renderer,
            offscreen: None,
            egui_ctx,
            egui_state,
            egui_renderer,
        });
        Ok(())
    }

    fn resize(&mut self, w: u32, h: u32) {
        if let Some(g) = &mut self.gfx
            && w > 0
            && h > 0
        {
            g.config.width = w;
            g.config.height = h;
            g.surface.configure(g.renderer.device(), &g.config);
            self.session.camera.aspect =
                self.session.scene_width(w, g.window.scale_factor()) as f32 / h as f32;
        }
    }

    fn redraw(&mut self) -> Result<(), AppError> {
        let start = Instant::now();
        self.session.step_physics()?;
        let snap = self.session.snapshot();
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        let (w, h) = (g.config.width, g.config.height);
        if w == 0 || h == 0 {
            return Ok(());
        }
        self.session.camera.aspect =
            self.session.scene_width(w, g.window.scale_factor()) as f32 / h as f32;
        let view_proj = self.session.camera.view_proj();
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated => {
                g.surface.configure(g.renderer.device(), &g.config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                // The surface is gone (the compositor restarted, say): make a new one.
                g.surface = g
                    .instance
                    .create_surface(g.window.clone())
                    .map_err(|e| AppError::Window(format!("the window's surface was lost: {e}")))?;
                g.surface.configure(g.renderer.device(), &g.config);
                return Ok(());
            }
            // Minimised, occluded or slow: skip this frame.
            _ => return Ok(()),
        };
        let view = frame.texture.create_view(&Default::default());
        let scene_w = self.session.scene_width(w, g.window.scale_factor());
        g.renderer
            .draw_into(&snap, view_proj, &view, (w, h), scene_w)?;
        // The panel on top of the scene.
        let status = self.session.status();
        let raw = g.egui_state.take_egui_input(&g.window);
        let mut requests = panel::Requests::default();
        let panel = &mut self.session.panel;
        let mut out = g
            .egui_ctx
            .run_ui(raw, |ui| requests = panel.ui(ui, &status, HELP));
        // egui insists that every texture change is applied (it checks when they are dropped).
        let texture_sets: Vec<_> = out.textures_delta.set.drain().collect();
        let texture_frees: Vec<_> = out.textures_delta.free.drain().collect();
        g.egui_state
            .handle_platform_output(&g.window, out.platform_output);
        let jobs = g.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: out.pixels_per_point,
        };
        for (id, deltas) in &texture_sets {
            for delta in deltas {
                g.egui_renderer
                    .update_texture(g.renderer.device(), g.renderer.queue(), *id, delta);
            }
        }
        let mut encoder = g
            .renderer
            .device()
            .create_command_encoder(&Default::default());
        let extra = g.egui_renderer.update_buffers(
            g.renderer.device(),
            g.renderer.queue(),
            &mut encoder,
            &jobs,
            &screen,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            g.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        g.renderer
            .queue()
            .submit(extra.into_iter().chain([encoder.finish()]));
        for id in &texture_frees {
            g.egui_renderer.free_texture(id);
        }
        g.renderer.queue().present(frame);
        if requests.apply_controller {
            self.session.apply_controller()?;
        }
        if requests.apply_and_reset {
            self.session.apply_and_reset()?;
        }
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        if self.session.shots > 0 {
            self.session.shots -= 1;
            let off = match &mut g.offscreen {
                Some(r) => r,
                None => g.offscreen.insert(Renderer::new(&AdapterChoice::Named(
                    g.renderer.adapter().name.clone(),
                ))?),
            };
            // The scene part of the window, as the user sees it.
            let sw = self.session.scene_width(w, g.window.scale_factor());
            let img = off.render_with(&snap, view_proj, sw, h)?;
            std::fs::create_dir_all(&self.session.opts.screenshot_dir).map_err(|e| {
                AppError::Write {
                    path: self.session.opts.screenshot_dir.clone(),
                    reason: e.to_string(),
                }
            })?;
            let path = self
                .session
                .opts
                .screenshot_dir
                .join(format!("omnibot-{:06.1}s.png", self.session.sim.time_s()));
            write_png(&img, &path)?;
            println!("saved {}", path.display());
        }
        self.session
            .frame_ms
            .push(start.elapsed().as_secs_f64() * 1e3);
        if self.session.frame_ms.len() % 15 == 1 {
            g.window.set_title(&self.session.title());
        }
        Ok(())
    }

    fn ground_point(&self, x: f64, y: f64) -> Option<[f64; 2]> {
        let g = self.gfx.as_ref()?;
        let sw = self
            .session
            .scene_width(g.config.width, g.window.scale_factor());
        if x >= f64::from(sw) {
            return None;
        }
        self.session.camera.pick_ground(x, y, sw, g.config.height)
    }

    fn handle(&mut self, el: &ActiveEventLoop, event: WindowEvent) -> Result<(), AppError> {
        // The panel gets the event first; what it uses (a click on a slider) goes no further.
        if let Some(g) = &mut self.gfx {
            let used = g.egui_state.on_window_event(&g.window, &event).consumed;
            let always = matches!(
                event,
                WindowEvent::CloseRequested
                    | WindowEvent::Resized(_)
                    | WindowEvent::RedrawRequested
                    | WindowEvent::ModifiersChanged(_)
            );
            let releases = matches!(
                event,
                WindowEvent::KeyboardInput { ref event, .. } if event.state == ElementState::Released
            ) || matches!(
                event,
                WindowEvent::MouseInput {
                    state: ElementState::Released,
                    ..
                }
            );
            if used && !always && !releases {
                return Ok(());
            }
        }
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(s) => self.resize(s.width, s.height),
            WindowEvent::RedrawRequested => self.redraw()?,
            WindowEvent::ModifiersChanged(m) => self.session.modifiers = m.state(),
            WindowEvent::KeyboardInput {
                event,
                is_synthetic,
                ..
            } => {
                // Synthetic presses (keys already down when the window gains focus) are not
                // the user's: acting on them would repeat the last command.
                if let PhysicalKey::Code(code) = event.physical_key
                    && !(is_synthetic && event.state == ElementState::Pressed)
                {
                    match event.state {
                        ElementState::Pressed => {
                            let driving = matches!(
                                code,
                                KeyCode::KeyW
                                    | KeyCode::KeyA
                                    | KeyCode::KeyS
                                    | KeyCode::KeyD
                                    | KeyCode::KeyQ
                                    | KeyCode::KeyE
                            );
                            if driving {
                                self.session.keys.insert(code);
                            } else if !event.repeat {
                                self.session.key(code, el)?;
                            }
                        }
                        ElementState::Released => {
                            self.session.keys.remove(&code);
                        }
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                let (px, py) = self.session.cursor;
                self.session.cursor = (x, y);
                if self.session.right_drag.is_some() {
                    self.session.camera.orbit(x - px, y - py);
                }
                if self.session.middle_drag.is_some()
                    && let Some(g) = &self.gfx
                {
                    self.session.camera.pan(x - px, y - py, g.config.height);
                }
                if let Some((a, _)) = self.session.goal_drag
                    && let Some(b) = self.ground_point(x, y)
                {
                    self.session.goal_drag = Some((a, b));
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let (x, y) = self.session.cursor;
                match (button, state) {
                    (MouseButton::Left, ElementState::Pressed) => {
                        if let Some(p) = self.ground_point(x, y) {
                            self.session.goal_drag = Some((p, p));
                        }
                    }
                    (MouseButton::Left, ElementState::Released) => {
                        if let Some((a, b)) = self.session.goal_drag.take() {
                            let current = self.session.robot_pose().map_or(0.0, |p| p[2]);
                            self.session
                                .send_goal([a[0], a[1], drag_heading(a, b, current)])?;
                        }
                    }
                    (MouseButton::Right, ElementState::Pressed) => {
                        self.session.right_drag = Some((x, y))
                    }
                    (MouseButton::Right, ElementState::Released) => self.session.right_drag = None,
                    (MouseButton::Middle, ElementState::Pressed) => {
                        self.session.middle_drag = Some((x, y))
                    }
                    (MouseButton::Middle, ElementState::Released) => {
                        self.session.middle_drag = None
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.session.camera.zoom(lines);
            }
            _ => {}
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.gfx.is_none()
            && let Err(e) = self.init_gfx(el)
        {
            self.session.error = Some(e);
            el.exit();
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let Err(e) = self.handle(el, event) {
            self.session.error = Some(e);
            el.exit();
        }
    }

    fn about_to_wait(&mut self, _el: &ActiveEventLoop) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }
}

/// Opens the window and runs until it is closed; writes the state file if asked.
pub fn drive(opts: DriveOptions) -> Result<(), AppError> {
    let session = Session::new(opts)?;
    let event_loop = EventLoop::new().map_err(|e| AppError::Window(e.to_string()))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        session,
        gfx: None,
        display: event_loop.owned_display_handle(),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| AppError::Window(e.to_string()))?;
    // Let the GPU finish before the state is read and the window goes.
    std::thread::sleep(Duration::from_millis(10));
    if let Some(e) = app.session.error.take() {
        return Err(e);
    }
    let state = app.session.state_json();
    if let Some(path) = &app.session.opts.state_file {
        let text = serde_json::to_string_pretty(&state).unwrap_or_default();
        let err = |e: std::io::Error| AppError::Write {
            path: path.clone(),
            reason: e.to_string(),
        };
        let tmp = crate::render::partial_path(path);
        std::fs::write(&tmp, text + "\n").map_err(err)?;
        std::fs::rename(&tmp, path).map_err(err)?;
    }
    println!(
        "drive: {} frames, median {:.1} ms per frame, {:.2}× real time",
        state["frames"],
        state["median_frame_ms"].as_f64().unwrap_or(f64::NAN),
        state["real_time_factor"].as_f64().unwrap_or(f64::NAN)
    );
    Ok(())
}
