//! What the session tells about itself: the panel's status lines, the window title, the state
//! file written on exit, screenshot names. Reads the session; changes nothing but the
//! pace record and the screenshots asked for.

use super::session::Session;
use super::*;

/// "robot estimates: m 35.2 kg (true 35.0), J 10.06 kg·m² (10.00), k 0.1 N, f_W 4.9 N, f_T 5.1 N":
/// the selected robot's estimates against the truth, on a line of their own (the panel's font has
/// no combining circumflex for m̂, k̂, f̂).
fn estimates_line(name: &str, v: &crate::sim::RobotView) -> String {
    let Some(e) = v.estimates else {
        return String::new();
    };
    let friction = v.friction_hat_n.map_or(String::new(), |[fw, ft]| {
        format!(", f_W {fw:.1} N, f_T {ft:.1} N")
    });
    format!(
        "\n{name} estimates: m {:.1} kg (true {:.1}), J {:.2} kg·m² ({:.2}), k {:.1} N{friction}",
        e.m_hat_kg, v.mass_kg, e.j_hat_kg_m2, v.inertia_kg_m2, e.k_hat_n
    )
}

impl Session {
    /// The panel's first lines: time, speed, frame rate, real-time factor.
    pub(super) fn status(&self) -> String {
        let recent = &self.clock.frame_ms[self.clock.frame_ms.len().saturating_sub(30)..];
        let ms = recent.iter().sum::<f64>() / recent.len().max(1) as f64;
        let rtf = self.recent_real_time_factor();
        let asked = if self.clock.paused {
            0.0
        } else {
            SPEEDS[self.clock.speed_index]
        };
        let lag = match rtf {
            Some(f) if asked > 0.0 && f < 0.9 * asked => {
                format!(" — cannot keep up: {f:.2}× of the {asked}× asked")
            }
            _ => String::new(),
        };
        let lag = if self.timeline.is_live() {
            lag
        } else {
            format!(
                "{lag}\nlooking back {:.1} s (of {:.0} s kept): , and . move, Space resumes",
                self.timeline.back_s(),
                self.timeline.span_s()
            )
        };
        let lag = match &self.reload_error {
            Some(e) => format!("{lag}\nreload failed: {e}"),
            None => lag,
        };
        let lag = match &self.notice {
            Some((n, at)) if at.elapsed() < NOTICE_SHOWN => format!("{lag}\n{n}"),
            _ => lag,
        };
        let est = self
            .sim
            .robot_index(&self.robot)
            .and_then(|i| self.sim.robot_view(i))
            .map_or(String::new(), |v| estimates_line(&self.robot, &v));
        format!(
            "{} — t = {:.1} s{}{est}\nspeed {}×, {:.0} fps ({:.1} ms of work a frame), real-time factor {} (last {PACE_WINDOW_S:.0} s){lag}\n{} frame — H: help",
            self.scene.display_name(),
            self.sim.time_s(),
            if self.clock.paused { " (paused)" } else { "" },
            SPEEDS[self.clock.speed_index],
            // Frames shown per second (vsync, the browser's pace), not what the work would allow.
            self.recent_fps().unwrap_or(1000.0 / ms.max(1e-3)),
            ms,
            rtf.map_or("—".into(), |f| format!("{f:.2}")),
            if self.robot_frame { "robot" } else { "world" },
        )
    }

    /// Notes this frame's wall and simulated time; keeps the last PACE_WINDOW_S of them.
    pub(super) fn note_pace(&mut self) {
        let now = Instant::now();
        self.clock.recent.push_back((now, self.sim.time_s()));
        while self
            .clock
            .recent
            .front()
            .is_some_and(|(t, _)| now.duration_since(*t).as_secs_f64() > PACE_WINDOW_S)
        {
            self.clock.recent.pop_front();
        }
        // The frame times feed the frame rate and the state file's median: a bounded record.
        if self.clock.frame_ms.len() > MAX_FRAME_RECORD {
            self.clock.frame_ms.drain(..MAX_FRAME_RECORD / 2);
        }
    }

    /// Simulated seconds per wall second over the last few seconds (None until there are two
    /// frames half a second apart).
    pub(super) fn recent_real_time_factor(&self) -> Option<f64> {
        let (t0, s0) = *self.clock.recent.front()?;
        let (t1, s1) = *self.clock.recent.back()?;
        let wall = t1.duration_since(t0).as_secs_f64();
        (wall > 0.5).then(|| (s1 - s0) / wall)
    }

    pub(super) fn title(&self) -> String {
        let fps = self.clock.frame_ms.len().checked_sub(1).map_or(0.0, |_| {
            let recent = &self.clock.frame_ms[self.clock.frame_ms.len().saturating_sub(30)..];
            1000.0 / (recent.iter().sum::<f64>() / recent.len() as f64).max(1e-3)
        });
        format!(
            "omnibot — {} — t = {:.1} s, {}× {}{} — {} — {:.0} fps — H: help",
            self.scene.display_name(),
            self.sim.time_s(),
            SPEEDS[self.clock.speed_index],
            if self.clock.paused { "(paused) " } else { "" },
            if self.robot_frame {
                "robot frame"
            } else {
                "world frame"
            },
            match self.control().map(|c| &c.spec) {
                Some(ControllerSpec::Adaptive(_)) | None => "adaptive",
                Some(ControllerSpec::Fixed(_)) => "fixed gains",
                Some(ControllerSpec::VoltageScript(_)) => "voltage script",
            },
            fps
        )
    }

    /// The state file: what happened in the session, for scripts and tests.
    pub(super) fn state_json(&self) -> serde_json::Value {
        let snap = self.sim.view();
        let wall = self.clock.wall_start.elapsed().as_secs_f64();
        // The page polls this: the median by selection, not a sort of up to 100 000 frame times.
        let mut ms = self.clock.frame_ms.clone();
        let mid = ms.len() / 2;
        let median = (!ms.is_empty()).then(|| *ms.select_nth_unstable_by(mid, f64::total_cmp).1);
        serde_json::json!({
            "scene": self.scene.display_name(),
            "t_s": self.sim.time_s(),
            "paused": self.clock.paused,
            "looking_back_s": self.timeline.back_s(),
            "speed": SPEEDS[self.clock.speed_index],
            "controller": match self.control().map(|c| &c.spec) {
                Some(ControllerSpec::Adaptive(_)) | None => "adaptive",
                Some(ControllerSpec::Fixed(_)) => "fixed",
                Some(ControllerSpec::VoltageScript(_)) => "script",
            },
            // The panel: the selected robot's settings as shown, and as read from it.
            "panel": {"settings": self.panel.settings, "loaded": self.panel.loaded},
            "last_goal": self.last_goal,
            "notice": self.notice.as_ref().map(|(n, _)| n),
            "selected": self.robot,
            "spring": self.input.spring.as_ref().map(|(n, a)| serde_json::json!({"robot": n, "anchor": a})),
            "following": self.following,
            "show_contacts": self.show_contacts,
            "contacts": self.contacts().iter().map(|c| serde_json::json!({"point_m": c.point_m, "force_n": c.force_n})).collect::<Vec<_>>(),
            "camera": {
                "top": self.camera.top,
                "distance_m": self.camera.distance,
                "top_half_height_m": self.camera.top_half_height,
                "target": [self.camera.target.x, self.camera.target.y],
            },
            "waypoints": self.input.waypoints.len(),
            "frames": self.clock.frame_ms.len(),
            "median_frame_ms": median,
            "mean_frame_ms": self.clock.frame_ms.iter().sum::<f64>() / self.clock.frame_ms.len().max(1) as f64,
            "real_time_factor": (self.sim.time_s() - self.clock.sim_time_at_start) / wall.max(1e-9),
            "recent_real_time_factor": self.recent_real_time_factor(),
            "history": {
                "snapshots": self.history.kept().0,
                "oldest_t_s": self.history.kept().1 as f64 * self.sim.dt_s(),
                "bytes": self.history.kept_bytes(),
                "last_branch_ms": self.records.last_branch_ms,
            },
            "recording": self.recording_to(),
            "video": self.video_status,
            "videos": self.videos,
            "robots": snap.robots.iter().enumerate().map(|(i, r)| serde_json::json!({
                "name": r.name,
                "pose": r.pose,
                "goal": r.goal,
                "reference_pose": r.reference_pose,
                "mass_kg": r.mass_kg,
                "payloads": r.payloads.len(),
                "estimates": r.estimates.map(|e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n]),
                "controller": self.controls.get(i).map(|c| serde_json::json!({
                    "spec": c.spec,
                    "voltage_limit_v": c.voltage_limit_v,
                })),
            })).collect::<Vec<_>>(),
        })
    }

    /// Where a screenshot goes: `omnibot-TTTT.Ts.png` (the 3D view) or `omnibot-window-…` (the
    /// whole window), in the screenshot folder, which is made if needed; a name taken already
    /// gets `-2`, `-3`, ….
    pub(super) fn shot_path(&self, kind: &str) -> Result<PathBuf, AppError> {
        self.shot_path_as(kind, "png")
    }

    /// [`Session::shot_path`] of a file with extension `ext` (a video: `omnibot-video-…s.gif`).
    pub(super) fn shot_path_as(&self, kind: &str, ext: &str) -> Result<PathBuf, AppError> {
        let dir = &self.opts.screenshot_dir;
        std::fs::create_dir_all(dir).map_err(|e| AppError::Write {
            path: dir.clone(),
            reason: e.to_string(),
        })?;
        let kind = if kind.is_empty() {
            String::new()
        } else {
            format!("{kind}-")
        };
        // Paused, two shots of one instant: the second is `…-2.png`, never over the first.
        let stem = format!("omnibot-{kind}{:06.1}s", self.sim.time_s());
        let mut path = dir.join(format!("{stem}.{ext}"));
        let mut n = 2;
        while path.exists() {
            path = dir.join(format!("{stem}-{n}.{ext}"));
            n += 1;
        }
        Ok(path)
    }

    pub(super) fn screenshot_pending(&mut self) {
        self.shots += 1;
    }

    /// The window's frames per second over the last few seconds (None until there are two
    /// frames half a second apart).
    pub(super) fn recent_fps(&self) -> Option<f64> {
        let (t0, _) = *self.clock.recent.front()?;
        let (t1, _) = *self.clock.recent.back()?;
        let wall = t1.duration_since(t0).as_secs_f64();
        (wall > 0.5).then(|| (self.clock.recent.len() - 1) as f64 / wall)
    }

    /// Tells of the videos whose files are written; with `wait`, waits for all of them (the
    /// session ends).
    pub(super) fn finish_videos(&mut self, wait: bool) {
        let (done, going): (Vec<_>, Vec<_>) = std::mem::take(&mut self.finishing)
            .into_iter()
            .partition(|f| wait || f.is_done());
        self.finishing = going;
        for f in done {
            let told = match f.wait() {
                Ok(v) => {
                    let why = match v.ended_by {
                        "stopped" => String::new(),
                        why => format!("; {why}"),
                    };
                    let told = format!(
                        "saved video {} ({} frames, {:.1} s{why})",
                        v.path.display(),
                        v.frames,
                        v.seconds
                    );
                    self.videos.push(v);
                    told
                }
                Err(e) => format!("the video could not be written: {e}"),
            };
            println!("{told}");
            self.notice = Some((told, Instant::now()));
        }
    }
}

/// What the panel says when a key or button asks for a file.
const NO_FILES: &str = "the web page writes no files: screenshots, videos and recordings need \
                        `omnibot drive` (the browser's own screenshot works)";

impl Session {
    /// Files cannot be written from a page: what asked for one since the last frame (F12,
    /// shift+F12, V, the panel's video button) is dropped, and the panel says why.
    #[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
    pub(super) fn refuse_files(&mut self) {
        if self.shots + self.window_shots + self.video_toggles > 0 {
            self.shots = 0;
            self.window_shots = 0;
            self.video_toggles = 0;
            self.notice = Some((NO_FILES.to_string(), Instant::now()));
        }
    }

    /// F9 and the panel's record button in a page.
    pub(super) fn refuse_recording(&mut self) {
        self.notice = Some((NO_FILES.to_string(), Instant::now()));
    }
}
