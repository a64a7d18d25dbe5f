//! The sandbox's state between frames: the scene and its run, the robot the user acts on, the
//! camera, timing, goals and waypoints; and what acting on it means (goals, driving, payloads,
//! resets; the controllers are `control`'s). Input (`input`) calls it; drawing (`draw`) reads it;
//! what it reports (status, title, state file) is in `readouts`.

use super::input::drag_heading;
use super::*;
use crate::recording::SessionAction;

/// What the sandbox is doing, kept between frames.
/// A scene file the sandbox reloads when it changes.
pub(super) struct Watched {
    pub(super) path: PathBuf,
    pub(super) modified: Option<std::time::SystemTime>,
    pub(super) checked: Instant,
}

pub(super) struct Session {
    pub(super) opts: DriveOptions,
    pub(super) scene: Scene,
    pub(super) sim: Sim,
    pub(super) robot: String,
    pub(super) camera: OrbitCamera,
    /// The keyboard and the mouse: what is held, where, and what is being dragged.
    pub(super) input: super::input_state::Input,
    /// Real time against simulated time: pause, speed, frame times.
    pub(super) clock: super::frame_clock::FrameClock,
    pub(super) robot_frame: bool,
    /// Whether the user drove the robot with the keys since its last goal: only then is its
    /// reference steered to a stop; otherwise it follows the scene's reference and events.
    pub(super) hand_driven: bool,
    /// The scene file and when it was last changed and looked at.
    pub(super) watched: Option<Watched>,
    /// Why the last reload of the scene file failed.
    pub(super) reload_error: Option<String>,
    /// What the window refused to do last (a payload off a robot that has none), and when.
    pub(super) notice: Option<(String, Instant)>,
    /// Whole-window screenshots asked for (shift+F12).
    pub(super) window_shots: usize,
    /// Starts and stops of the window's video asked for (V, the panel's button).
    pub(super) video_toggles: usize,
    /// The video being recorded, as the panel tells it.
    pub(super) video_status: Option<String>,
    /// Videos whose last frames are being encoded, and those written.
    pub(super) finishing: Vec<super::video::Finishing>,
    pub(super) videos: Vec<super::video::Saved>,
    /// The last minute, to pause and look back at.
    pub(super) timeline: super::timeline::Timeline,
    /// Whether the camera follows the selected robot (C).
    pub(super) following: bool,
    /// What each robot runs (scene order), as the panel shows and edits it.
    pub(super) controls: Vec<RobotControl>,
    pub(super) last_goal: Option<[f64; 3]>,
    pub(super) shots: usize,
    pub(super) error: Option<AppError>,
    pub(super) panel: Panel,
    /// Slippery patches taken away with I, to put back.
    pub(super) ice_removed: Vec<crate::plant::Zone>,
    /// K: contact points, their forces and the zones' μ drawn over the view.
    pub(super) show_contacts: bool,
    /// Snapshots of the run and the entries of its line, to go back to (B).
    pub(super) history: crate::recording::history::History,
    /// The recording, telemetry file and playback (`recorded`).
    pub(super) records: super::recorded::Records,
}

impl Session {
    pub(super) fn new(opts: DriveOptions) -> Result<Self, AppError> {
        let scene = match &opts.scene {
            Some(s) => s.clone(),
            None => Scene::parse(PLAYGROUND, "playground.ron")?,
        };
        let sim = Sim::new_unbounded(
            &scene,
            opts.plant,
            Some(super::recorded::session_length_s(&opts)),
        )?;
        let history = super::recorded::history_of(&sim)?;
        let records = super::recorded::Records::open(&opts, &scene, &sim)?;
        let aspect = opts.size.0 as f32 / opts.size.1.max(1) as f32;
        let camera = OrbitCamera::framing(&sim.view(), aspect, opts.top);
        let controls = controls_of(&scene, &sim);
        let mut session = Self {
            robot: first_robot(&sim),
            controls,
            scene,
            sim,
            camera,
            input: Default::default(),
            clock: super::frame_clock::FrameClock::new(),
            robot_frame: false,
            hand_driven: false,
            following: false,
            timeline: Default::default(),
            window_shots: 0,
            video_toggles: 0,
            video_status: None,
            finishing: Vec::new(),
            videos: Vec::new(),
            watched: opts.scene_path.clone().map(|path| Watched {
                modified: std::fs::metadata(&path).and_then(|m| m.modified()).ok(),
                path,
                checked: Instant::now(),
            }),
            reload_error: None,
            notice: None,
            last_goal: None,
            shots: 0,
            error: None,
            panel: Panel::default(),
            ice_removed: Vec::new(),
            show_contacts: false,
            history,
            records,
            opts,
        };
        session.sync_panel();
        Ok(session)
    }

    /// Loads `scene` afresh (R: the same one, keeping the camera and the selected robot; 1–9 and
    /// the panel: another, framed anew).
    pub(super) fn load(&mut self, scene: Scene) -> Result<(), AppError> {
        let load = SessionAction::Load {
            scene: scene.to_json(),
        };
        if self.act_on(load)?.is_some() {
            self.after_load(scene);
        }
        Ok(())
    }

    /// The window's own state for a scene just loaded into the run.
    pub(super) fn after_load(&mut self, scene: Scene) {
        let same = scene.display_name() == self.scene.display_name();
        if !(same && self.sim.robot_names().contains(&self.robot.as_str())) {
            self.robot = first_robot(&self.sim);
        }
        self.controls = controls_of(&scene, &self.sim);
        self.scene = scene;
        self.input.waypoints.clear();
        self.hand_driven = false;
        self.clock.recent.clear();
        self.timeline.clear();
        self.last_goal = None;
        self.clock.accumulator_s = 0.0;
        self.panel.clear();
        self.sync_panel();
        self.ice_removed.clear();
        if !same {
            let aspect = self.camera.aspect;
            self.camera = OrbitCamera::framing(&self.sim.view(), aspect, self.camera.top);
        }
    }

    /// Loads shipped scene `i` of `SCENES` (keys 1–9, the panel's list); the file is no longer
    /// watched.
    pub(super) fn load_shipped(&mut self, i: usize) -> Result<(), AppError> {
        if let Some((name, text)) = SCENES.get(i) {
            let scene = Scene::parse(text, name)?;
            self.watched = None;
            self.load(scene)?;
        }
        Ok(())
    }

    /// Reloads the scene's file when it changed on disk (looked at twice a second). A file that
    /// no longer parses keeps the running scene and says why in the panel.
    pub(super) fn reload_if_changed(&mut self) -> Result<(), AppError> {
        let Some(w) = &mut self.watched else {
            return Ok(());
        };
        if w.checked.elapsed() < Duration::from_millis(500) {
            return Ok(());
        }
        w.checked = Instant::now();
        let modified = std::fs::metadata(&w.path).and_then(|m| m.modified()).ok();
        if modified.is_none() || modified == w.modified {
            return Ok(());
        }
        w.modified = modified;
        let path = w.path.clone();
        match Scene::load(&path) {
            Ok(scene) => {
                self.reload_error = None;
                self.load(scene)?;
                eprintln!("drive: reloaded {}", path.display());
            }
            Err(e) => {
                eprintln!("drive: {e}");
                self.reload_error = Some(e.to_string());
            }
        }
        Ok(())
    }

    /// Paused: one step of 10 ms of simulated time (`.`), or forward in the timeline when looking
    /// back.
    pub(super) fn single_step(&mut self) -> Result<(), AppError> {
        if !self.clock.paused {
            self.pause();
            return Ok(());
        }
        if !self.timeline.is_live() {
            self.timeline.forward(1);
            return Ok(());
        }
        let dt = self.scene.dt_s;
        let n = ((STEP_S / dt).round() as usize).max(1);
        let keep_every = ((super::timeline::EVERY_S / dt).round() as u64).max(1);
        for _ in 0..n {
            if self.play_due()? || self.sim.is_done() {
                break;
            }
            if self.sim.progress().0.is_multiple_of(keep_every) {
                self.keep_instant();
            }
            self.tick()?;
        }
        Ok(())
    }

    /// Acts on the next robot of the scene (N), in scene order.
    pub(super) fn select_next(&mut self) {
        let names = self.sim.robot_names();
        let i = names
            .iter()
            .position(|n| *n == self.robot)
            .map_or(0, |i| i + 1);
        if let Some(n) = names.get(i % names.len().max(1)) {
            self.select(n.to_string());
        }
    }

    /// Makes `name` the robot clicks, keys and the panel act on.
    pub(super) fn select(&mut self, name: String) {
        if name != self.robot {
            // A robot driven by hand stops where it was left (its reference brakes to rest).
            if self.hand_driven {
                let brake = SessionAction::Steer {
                    robot: self.robot.clone(),
                    v_cmd: [0.0; 3],
                    accel: DRIVE_ACCEL,
                    horizon_s: STEER_PERIOD_S,
                };
                if let Err(e) = self.act_on(brake) {
                    self.notice = Some((e.to_string(), Instant::now()));
                }
            }
            self.robot = name;
            // Its own history, kept all along, shows at once.
            let selected = self.selected();
            self.panel.select(selected);
            self.sync_panel();
            self.input.waypoints.clear();
            self.hand_driven = false;
            self.last_goal = None;
            self.input.keys.clear();
        }
    }

    /// The robot whose chassis covers ground point `p`, if any.
    pub(super) fn robot_at(&self, p: [f64; 2]) -> Option<String> {
        let snap = self.sim.view();
        snap.robots
            .iter()
            .filter(|r| (r.pose[0] - p[0]).hypot(r.pose[1] - p[1]) < r.base_radius_m)
            .min_by(|a, b| {
                let d =
                    |r: &crate::snapshot::RobotSnapshot| (r.pose[0] - p[0]).hypot(r.pose[1] - p[1]);
                d(a).total_cmp(&d(b))
            })
            .map(|r| r.name.clone())
    }

    /// Follow camera (C): the view's centre moves with the selected robot.
    pub(super) fn follow(&mut self) {
        if self.following
            && let Some(p) = self.robot_pose()
        {
            self.camera.target = crate::render::glam::Vec3::new(p[0] as f32, p[1] as f32, 0.0);
        }
    }

    /// Advances the simulation by the real time since the last frame times the speed.
    pub(super) fn step_physics(&mut self) -> Result<(), AppError> {
        self.reload_if_changed()?;
        let now = Instant::now();
        let real_dt = self
            .clock
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64())
            .min(0.25);
        self.clock.last_frame = Some(now);
        if self.clock.paused {
            self.steer()?;
        } else {
            self.advance_by(real_dt * SPEEDS[self.clock.speed_index])?;
        }
        self.flush_recording()
    }

    /// Advances the simulation by `span_s` of simulated time (what a frame of real time is worth
    /// at the chosen speed), steering and recording on simulated time only.
    pub(super) fn advance_by(&mut self, span_s: f64) -> Result<(), AppError> {
        let dt = self.scene.dt_s;
        self.clock.accumulator_s += span_s;
        // At most a quarter second of simulation per frame, so a slow frame cannot snowball.
        let max_steps = (0.25 * SPEEDS[self.clock.speed_index] / dt).ceil() as usize;
        // The keys steer every 10 ms of simulated time, not once a frame: at 8× a frame spans
        // 8× more simulation, and a reference re-planned that seldom (in the robot frame, from a
        // heading 8× staler) is not the one the robot gets at 1×. Speed changes no physics.
        let steer_every = ((STEER_PERIOD_S / dt).round() as usize).max(1);
        let keep_every = ((super::timeline::EVERY_S / dt).round() as u64).max(1);
        let mut steps = 0;
        while self.clock.accumulator_s >= dt && steps < max_steps && !self.sim.is_done() {
            if self.play_due()? {
                // The recording ends here: the run stays where the session closed.
                self.pause();
                self.clock.accumulator_s = 0.0;
                self.notice = Some(("the recording ends here".to_string(), Instant::now()));
                return Ok(());
            }
            if self.sim.progress().0.is_multiple_of(steer_every as u64) {
                self.steer()?;
                self.pull(steer_every as f64 * dt)?;
            }
            if self.sim.progress().0.is_multiple_of(keep_every) {
                self.keep_instant();
            }
            self.tick()?;
            self.clock.accumulator_s -= dt;
            steps += 1;
        }
        if steps == max_steps {
            self.clock.accumulator_s = 0.0;
        }
        Ok(())
    }

    /// Ctrl+drag: a damped spring from the anchor to the robot's centre, as an impulse over the
    /// next `span_s` of simulated time.
    pub(super) fn pull(&mut self, span_s: f64) -> Result<(), AppError> {
        let Some((name, anchor)) = self.input.spring.clone() else {
            return Ok(());
        };
        let Some(r) = self.sim.snapshot_robot(&name) else {
            self.input.spring = None;
            return Ok(());
        };
        let m = r.mass_kg;
        let (k, c) = (SPRING_N_PER_M, 2.0 * (SPRING_N_PER_M * m).sqrt());
        let f = [0, 1].map(|i| k * (anchor[i] - r.pose[i]) - c * r.twist[i]);
        self.act_on(SessionAction::Schedule {
            robot: Some(name),
            action: ActionSpec::Push {
                impulse_n_s: (f[0] * span_s, f[1] * span_s),
            },
        })?;
        Ok(())
    }

    /// Keyboard driving: the held keys set a velocity the reference follows.
    pub(super) fn steer(&mut self) -> Result<(), AppError> {
        let k = |c| self.input.keys.contains(&c);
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
            // In the robot's frame W drives along its heading mark (its +x), D to its right.
            let (fwd, left) = (v.y, -v.x);
            let (s, c) = p[2].sin_cos();
            v = Vec3::new(c * fwd - s * left, s * fwd + c * left, v.z);
        }
        if driving {
            self.hand_driven = true;
        }
        if driving || (self.hand_driven && self.teleop_moving()) {
            self.last_goal = None;
            // Keys held: reach the asked velocity within 0.3 s. Let go: brake at the full
            // deceleration, so that the robot stops where it was let go (with 0.3 s it crept on:
            // 0.37 rad more in 3 s after Q was released).
            let horizon_s = if driving { 0.3 } else { STEER_PERIOD_S };
            self.act_on(SessionAction::Steer {
                robot: self.robot.clone(),
                v_cmd: [v.x, v.y, v.z],
                accel: DRIVE_ACCEL,
                horizon_s,
            })?;
        }
        Ok(())
    }

    /// Whether a hand-driven reference is still moving (it keeps being steered to a stop).
    pub(super) fn teleop_moving(&self) -> bool {
        self.last_goal.is_none()
            && self
                .sim
                .snapshot_robot(&self.robot)
                .is_some_and(|r| r.reference_speed > 1e-4)
    }

    /// The contacts to draw: now's, or none while looking back (the timeline keeps no contacts).
    pub(super) fn contacts(&self) -> Vec<crate::plant::ContactMark> {
        if self.timeline.back_s() > 0.0 {
            Vec::new()
        } else {
            self.sim.contacts()
        }
    }

    pub(super) fn robot_pose(&self) -> Option<[f64; 3]> {
        self.sim.snapshot_robot(&self.robot).map(|r| r.pose)
    }

    pub(super) fn view(&self) -> Snapshot {
        let mut snap = self.sim.view();
        // Paused and looking back: that instant, not the present.
        if let Some(past) = self.timeline.viewed(&snap) {
            return past;
        }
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
        if let Some((a, b)) = self.input.goal_drag
            && let Some(r) = snap.robots.iter_mut().find(|r| r.name == self.robot)
        {
            r.goal = Some([a[0], a[1], drag_heading(a, b, r.pose[2])]);
        }
        snap
    }

    pub(super) fn send_goal(&mut self, pose: [f64; 3]) -> Result<(), AppError> {
        let spec = |p: [f64; 3]| PoseSpec {
            x: p[0],
            y: p[1],
            theta: p[2],
        };
        self.hand_driven = false;
        if self.input.modifiers.shift_key() {
            // A finished path (the reference at rest on its last waypoint) is not extended: the
            // next one starts from where the robot is.
            if let (Some(last), Some(r)) = (
                self.input.waypoints.last(),
                self.sim.snapshot_robot(&self.robot),
            ) && r.reference_speed < 1e-4
                && (r.reference_pose[0] - last[0]).hypot(r.reference_pose[1] - last[1]) < 1e-3
            {
                self.input.waypoints.clear();
            }
            self.input.waypoints.push(pose);
            // At what the motors can do: the scene's default limits are for any direction and
            // turn, and crawl.
            let poses: Vec<Vec3> = self
                .input
                .waypoints
                .iter()
                .map(|&p| Vec3::from(p))
                .collect();
            let limits = self.sim.reachable_limits(&self.robot, &poses)?;
            self.act(ActionSpec::NewPath {
                poses: self.input.waypoints.iter().map(|&p| spec(p)).collect(),
                limits,
            })?;
        } else {
            self.input.waypoints.clear();
            let limits = self
                .sim
                .reachable_limits(&self.robot, &[Vec3::from(pose)])?;
            self.act(ActionSpec::NewGoal {
                pose: spec(pose),
                limits,
            })?;
        }
        self.last_goal = Some(pose);
        Ok(())
    }

    /// Asks `action` of the selected robot; one the simulation refuses (it would leave the robot
    /// impossible) is said in the panel, and the session goes on.
    pub(super) fn act(&mut self, action: ActionSpec) -> Result<(), AppError> {
        self.act_on(SessionAction::Schedule {
            robot: Some(self.robot.clone()),
            action,
        })?;
        Ok(())
    }

    /// Keeps the instant now in the timeline, with where the run's line is.
    fn keep_instant(&mut self) {
        let at = (self.sim.progress().0, self.history.entries());
        self.timeline.record(self.sim.view_light(), at);
    }

    /// I: takes the slippery patches (μ < 0.3) off the floor, or puts them back.
    pub(super) fn toggle_ice(&mut self) {
        let mut zones = self.sim.zones();
        if self.ice_removed.is_empty() {
            let (ice, rest): (Vec<_>, Vec<_>) = zones.into_iter().partition(|z| z.mu < 0.3);
            if !ice.is_empty()
                && self
                    .act_on(SessionAction::SetZones { zones: rest })
                    .is_ok_and(|a| a.is_some())
            {
                self.ice_removed = ice;
            }
        } else {
            zones.extend(self.ice_removed.iter().copied());
            if self
                .act_on(SessionAction::SetZones { zones })
                .is_ok_and(|a| a.is_some())
            {
                self.ice_removed.clear();
            }
        }
    }

    /// The window's width left of the panel (px).
    pub(super) fn scene_width(&self, width: u32, scale: f64) -> u32 {
        if self.panel.hidden {
            width
        } else {
            let panel = (f64::from(panel::WIDTH_POINTS) * scale).round() as u32;
            width.saturating_sub(panel).max(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session(scene: &str) -> Session {
        let scene = Scene::parse(scene, "test.ron").unwrap();
        Session::new(DriveOptions {
            scene: Some(scene),
            scene_path: None,
            plant: PlantChoice::Scene,
            adapter: AdapterChoice::Auto,
            size: (1280, 720),
            top: false,
            state_file: None,
            screenshot_dir: std::env::temp_dir(),
            quit_after_s: None,
            record: None,
            telemetry: None,
            playback: None,
        })
        .unwrap()
    }

    /// Holds W and Q in the robot frame for `total_s` of simulated time in frames of 1/60 s at
    /// `speed`; returns the selected robot's pose after every frame.
    fn drive(scene: &str, speed: f64, total_s: f64) -> Vec<(f64, [f64; 3])> {
        let mut s = session(scene);
        s.robot_frame = true;
        s.input.keys.insert(KeyCode::KeyW);
        s.input.keys.insert(KeyCode::KeyQ);
        let frame_s = speed / 60.0;
        let mut rows = Vec::new();
        while s.sim.time_s() < total_s {
            let before = s.sim.progress().0;
            s.advance_by(frame_s).unwrap();
            assert!(s.sim.progress().0 > before);
            let snap = s.sim.snapshot_robot(&s.robot).unwrap();
            rows.push((s.sim.time_s(), snap.pose));
        }
        rows
    }

    const ELLIPSE: &str = include_str!("../../assets/scenes/paper-ellipse.ron");

    #[test]
    fn speed_up_changes_no_physics_while_driving_by_hand() {
        let slow = drive(ELLIPSE, 1.0, 8.0);
        let fast = drive(ELLIPSE, 8.0, 8.0);
        // Frames end at different instants; wherever both have one, the poses agree bit for bit.
        let mut common = 0;
        for (t, pose) in &fast {
            if let Some((_, p)) = slow.iter().find(|(ts, _)| ts == t) {
                assert_eq!(p, pose, "at t = {t}");
                common += 1;
            }
        }
        assert!(common >= 5, "{common} instants in common");
    }
}
