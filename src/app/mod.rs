//! `omnibot drive`: the interactive sandbox. A winit window drawn by [`crate::render`]: click the
//! floor to send the robot there (drag to set its heading, shift-click to add waypoints), drive it
//! with the keyboard, drop payloads on it, switch its controller, and watch it adapt.
//!
//! Physics runs at the scene's fixed dt in real time (an accumulator, 0.25×–8×), decoupled from the
//! frame rate. Owns the window, input and camera; the simulation goes through [`Sim`]'s public
//! API only, and drawing through [`Renderer`]. On wasm32 the same session runs in a web page's
//! canvas (`web`, the page's side is `web/` at the repository's root).

mod camera;
mod control;
mod draw;
mod frame_clock;
mod input;
mod input_state;
mod layers;
mod marks;
mod panel;
mod readouts;
mod recorded;
mod session;
mod settings;
mod timeline;
mod video;
#[cfg(target_arch = "wasm32")]
pub mod web;

use crate::render::{AdapterChoice, RenderError, Renderer, wgpu, write_png};
use crate::robot::Vec3;
use crate::scene::{ActionSpec, AdaptiveSpec, ControllerSpec, PoseSpec, Scene, SceneError};
use crate::sim::{PlantChoice, Sim, SimError};
use crate::snapshot::Snapshot;
use camera::OrbitCamera;
use control::{RobotControl, controls_of};
use draw::Gfx;
use panel::{Law, Panel, Settings};
use session::Session;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use web_time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// Why the sandbox could not run.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// A window or its surface could not be made, or was lost (no display, say).
    #[error(
        "cannot open a window: {0} (a display is needed: on a headless machine run under xvfb-run)"
    )]
    Window(String),
    /// The web page's canvas could not be drawn in (no WebGL2).
    #[error("cannot draw in this page: {0}")]
    Web(String),
    /// The renderer failed (no adapter, a device error).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The scene could not be read or is not valid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The simulation could not start or go on.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A recording could not be written or played.
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    /// The run could not go back to an instant of its history.
    #[error("cannot go on from that instant: {0}")]
    Branch(String),
    /// The state file or a screenshot could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        reason: String,
    },
}

/// How `omnibot drive` starts.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// The scene; `None`: the built-in playground.
    pub scene: Option<Scene>,
    /// The scene's file, reloaded when it changes on disk.
    pub scene_path: Option<PathBuf>,
    /// Which plant to run the scene on (`--plant`).
    pub plant: PlantChoice,
    /// Which GPU adapter draws the window (`--adapter`).
    pub adapter: AdapterChoice,
    /// Inner window size (px).
    pub size: (u32, u32),
    /// Start in the top view.
    pub top: bool,
    /// Write the sandbox's state here as JSON when it closes.
    pub state_file: Option<PathBuf>,
    /// Where F12 saves screenshots.
    pub screenshot_dir: PathBuf,
    /// Close after this many wall seconds (as Esc would).
    pub quit_after_s: Option<f64>,
    /// Record the session into this file (`--record`; F9 starts and stops one too).
    pub record: Option<PathBuf>,
    /// Write the session's telemetry here, as `run` writes telemetry.csv (`--telemetry`).
    pub telemetry: Option<PathBuf>,
    /// Play this recording back in the window (`omnibot replay --window`): its scene, plant and
    /// actions; B takes over from the instant shown.
    pub playback: Option<crate::recording::Recording>,
}

/// The playground: one robot on Rapier, an ice patch and a few obstacles.
pub const PLAYGROUND: &str = include_str!("../../assets/scenes/playground.ron");

/// Every shipped scene, for the panel's list; keys 1–9 load the first nine.
const SCENES: [(&str, &str); 17] = [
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
    (
        "adaptation.ron",
        include_str!("../../assets/scenes/adaptation.ron"),
    ),
    ("push.ron", include_str!("../../assets/scenes/push.ron")),
    ("playground.ron", PLAYGROUND),
    (
        "rapier-ellipse.ron",
        include_str!("../../assets/scenes/rapier-ellipse.ron"),
    ),
    (
        "paper-ellipse-rollers.ron",
        include_str!("../../assets/scenes/paper-ellipse-rollers.ron"),
    ),
    (
        "paper-stabilize-faithful.ron",
        include_str!("../../assets/scenes/paper-stabilize-faithful.ron"),
    ),
    (
        "paper-line-faithful.ron",
        include_str!("../../assets/scenes/paper-line-faithful.ron"),
    ),
    (
        "paper-ellipse-faithful.ron",
        include_str!("../../assets/scenes/paper-ellipse-faithful.ron"),
    ),
    (
        "kiwi-env.ron",
        include_str!("../../assets/scenes/kiwi-env.ron"),
    ),
];

/// An interactive session is long; the clock needs an end. It runs in real time, so the limit on
/// run lengths (`Sim::new`) does not apply.
const SESSION_S: f64 = 24.0 * 3600.0;
/// Trail points drawn per robot (60 s at 100 Hz).
const DRAWN_TRAIL: usize = 6000;
/// Stiffness of the ctrl+drag spring (N/m): about three times what the motors push at 24 V, so a
/// drag wins against the controller.
const SPRING_N_PER_M: f64 = 300.0;
/// A single step while paused (simulated s).
const STEP_S: f64 = 0.01;
/// How often the keys re-plan the driven reference (simulated s).
const STEER_PERIOD_S: f64 = 0.01;
/// Keyboard driving: speeds and accelerations.
const DRIVE_SPEED_MPS: f64 = 0.3;
const DRIVE_TURN_RAD_S: f64 = 0.8;
const DRIVE_ACCEL: [f64; 3] = [0.5, 0.5, 1.5];
/// A payload box dropped with P (kg, kg·m²).
const PAYLOAD_KG: f64 = 10.0;
const PAYLOAD_INERTIA: f64 = 0.3;
/// How long the panel shows what the window refused.
const NOTICE_SHOWN: Duration = Duration::from_secs(6);
const SPEEDS: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
/// The real-time factor shown is over this many wall seconds.
const PACE_WINDOW_S: f64 = 3.0;
/// Frame times kept (an hour at 60 fps is 216000).
const MAX_FRAME_RECORD: usize = 100_000;

/// The keys and mouse of `omnibot drive`: printed when it starts and shown in the panel's help.
pub const HELP: &str = "\
omnibot drive — keys and mouse
  left click            send the robot to that point (drag before releasing: its heading)
  shift + left click    add a waypoint to a path (release shift to keep adding)
  W A S D, Q E          drive by hand (translate, rotate; as fast as the motors allow with
                        headroom to correct); F: world / robot frame (W: up
                        the screen / along the heading mark)
  right drag            orbit          middle drag  pan          wheel  zoom
  T                     top view / orbit view (same zoom)     C  follow the robot
  N                     act on the next robot (or click a robot)
  ctrl + left drag      pull a robot with a spring
  P                     drop a 10 kg payload on the robot (shift+P: the last one off)
  I                     take the ice off the floor / put it back
  K                     contacts: dot ∝ load, arrow = force along the ground (1 cm per N);
                        each friction zone's μ
  Tab                   adaptive / fixed-gain controller
  O                     back to the scene's own reference (after a goal or driving)
  Space                 pause; paused: . steps 10 ms, , looks 0.1 s back (. forward again)
  B                     looking back: go on from the instant shown (the user in control)
  F9                    start / stop recording the session (replay it: omnibot replay FILE)
  R                     reset the scene          1–9  load a shipped scene
  + / -                 speed 0.25×–8× (the physics is the same at every speed)
  F12                   save a screenshot PNG (shift+F12: the whole window, panel too)
  V                     start / stop a video of the window (a GIF beside the screenshots)
  G                     hide / show the panel
  H                     this help          Esc  quit";

/// The help as the panel shows it: in a web page without what only the native window has (Esc,
/// files); made once.
fn help_text() -> &'static str {
    if cfg!(not(target_arch = "wasm32")) {
        return HELP;
    }
    static WEB_HELP: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        HELP.lines()
            .map(|l| match l {
                l if l.starts_with("omnibot drive") => {
                    "omnibot in a web page — keys and mouse".to_string()
                }
                l if l.contains("Esc  quit") => l.replace("Esc  quit", "").trim_end().to_string(),
                l if ["F9 ", "F12 ", "V  "]
                    .iter()
                    .any(|k| l.trim_start().starts_with(k)) =>
                {
                    format!("{l} (omnibot drive only)")
                }
                l => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    });
    &WEB_HELP
}

struct App {
    session: Session,
    gfx: Option<Gfx>,
    /// The display the native window's GPU instance presents to (a page has its canvas).
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    display: winit::event_loop::OwnedDisplayHandle,
}
fn first_robot(sim: &Sim) -> String {
    sim.robot_names()
        .first()
        .map_or("robot".into(), |s| s.to_string())
}
impl ApplicationHandler for App {
    /// Natively the window and its GPU are made at once; a page makes them in `web`.
    #[cfg_attr(target_arch = "wasm32", allow(unused_variables))]
    fn resumed(&mut self, el: &ActiveEventLoop) {
        #[cfg(not(target_arch = "wasm32"))]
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

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if let Some(limit) = self.session.opts.quit_after_s
            && self.session.clock.wall_start.elapsed().as_secs_f64() >= limit
        {
            el.exit();
            return;
        }
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }
}

/// Opens the window and runs until it is closed; writes the state file if asked.
#[cfg(not(target_arch = "wasm32"))]
pub fn drive(opts: DriveOptions) -> Result<(), AppError> {
    // The display first: without one nothing is opened or written.
    let event_loop = EventLoop::new().map_err(|e| AppError::Window(e.to_string()))?;
    let session = Session::new(opts)?;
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
    // The recording, telemetry and video are finished whatever ended the session.
    let closed = app.session.close_records();
    if let Some(g) = app.gfx.as_mut()
        && let Some(v) = g.video.take()
    {
        app.session.finishing.push(v.stop(
            g.renderer.device(),
            g.renderer.queue(),
            "the session ended",
        ));
    }
    app.session.video_status = None;
    app.session.finish_videos(true);
    if let Some(e) = app.session.error.take() {
        return Err(e);
    }
    closed?;
    let mut state = app.session.state_json();
    if let Some(g) = &app.gfx {
        let c = g.panel_cache.counts;
        state["panel_frames"] = serde_json::json!({
            "drawn": c.drawn,
            "copied": c.copied,
            "blended": c.blended,
        });
    }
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
        "drive: {} frames, median {:.1} ms per frame, {:.1} frames/s, {:.2}× real time",
        state["frames"],
        state["median_frame_ms"].as_f64().unwrap_or(f64::NAN),
        1e3 / state["mean_frame_ms"].as_f64().unwrap_or(f64::NAN),
        state["real_time_factor"].as_f64().unwrap_or(f64::NAN)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_scene_file_is_in_the_panels_list() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
        for e in std::fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            if name.ends_with(".ron") {
                assert!(
                    super::SCENES.iter().any(|(n, _)| *n == name),
                    "{name} is not in SCENES"
                );
            }
        }
    }
}
