//! A run as one MCAP file of Foxglove's well-known messages, for Foxglove (its 3D and plot
//! panels) and the Rerun viewer, written through the `foxglove` crate's file writer.
//!
//! At every telemetry tick: `/tf` (`foxglove.FrameTransforms`: world → each chassis, chassis →
//! each wheel with its spin, world → each payload box), `/scene` (`foxglove.SceneUpdate`: chassis,
//! wheels, payload boxes, obstacles, ground zones, goals), `/robots/NAME/trail` and
//! `/robots/NAME/reference_path` (`foxglove.PosesInFrame`; `/robots/NAME/measured_trail` too where
//! encoders make the measured pose differ) and `/robots/NAME/telemetry` (the row of
//! telemetry.csv as a typed message, [`Telemetry`]), each stamped with simulated time from the
//! epoch. The scene's JSON is attached as `scene.json` (scenes a replayed session loads later as
//! `scene-2.json`, … at the time they begin).
//!
//! This room reads [`Snapshot`]s and [`Row`]s, never the simulation itself; it owns the file.
//! The file is written as `FILE.partial` and renamed when finished, so a run cut short by an
//! error or Ctrl-C that finishes the log leaves a whole, readable MCAP of what was simulated, and
//! a process killed outright never leaves a torn file under the final name.

pub mod messages;

use crate::files::CheckedFile;
use crate::sim::Row;
use crate::snapshot::Snapshot;
use foxglove::messages::{FrameTransforms, PosesInFrame, SceneUpdate};
use foxglove::{Channel, Context, McapCompression, McapWriteOptions, McapWriterHandle};
pub use messages::Telemetry;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Why an MCAP log could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The file could not be created, written or renamed.
    #[error("{}: cannot write the MCAP log: {reason}", path.display())]
    Write {
        /// The file asked for.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// What a finished log holds.
#[derive(Debug, Clone, PartialEq)]
pub struct McapStats {
    /// Messages written, all channels together.
    pub messages: u64,
    /// The file's size (bytes).
    pub bytes: u64,
    /// Simulated seconds from the first message to the last.
    pub span_s: f64,
}

/// A trail the log keeps itself from the telemetry rows (the run's own trails would have to be
/// copied whole at every tick): evenly thinned under [`TRAIL_POSES`], the latest point always
/// last.
#[derive(Default)]
struct Trail {
    points: Vec<[f64; 2]>,
    keep: Option<crate::thin::Keep>,
    last: Option<[f64; 2]>,
}

impl Trail {
    fn push(&mut self, p: [f64; 2]) {
        let keep = self
            .keep
            .get_or_insert_with(|| crate::thin::Keep::new(TRAIL_POSES));
        if keep.take() {
            self.points.push(p);
            if keep.full(self.points.len()) {
                crate::thin::halve(&mut self.points);
            }
        }
        self.last = Some(p);
    }

    fn message(&self, t_s: f64) -> PosesInFrame {
        let mut points = self.points.clone();
        if let Some(p) = self.last
            && points.last() != Some(&p)
        {
            points.push(p);
        }
        messages::path(t_s, &points, PATH_Z_M)
    }
}

/// One robot's channels and what the log keeps of it, made when its name first appears.
struct RobotLog {
    telemetry: Channel<Telemetry>,
    trail_channel: Channel<PosesInFrame>,
    measured_channel: Channel<PosesInFrame>,
    reference_channel: Channel<PosesInFrame>,
    trail: Trail,
    measured: Trail,
    /// Whether the measured pose ever differed from the truth (encoders).
    measured_differs: bool,
    /// The goal of the reference path last written, and when (log time, s).
    reference: Option<(Option<[f64; 3]>, f64)>,
}

/// An MCAP log being written: [`McapLog::record`] at each telemetry tick, then
/// [`McapLog::finish`].
pub struct McapLog {
    /// Its own context, so that logs written at once (tests, threads) never mix.
    ctx: Arc<Context>,
    writer: Option<McapWriterHandle<CheckedFile>>,
    error: Arc<Mutex<Option<String>>>,
    path: PathBuf,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    robots: BTreeMap<String, RobotLog>,
    messages: u64,
    first_t_s: Option<f64>,
    last_t_s: f64,
    /// Added to the run's time to stamp messages: a run that began again (a replay loading
    /// another scene) goes on after what was logged instead of back over it.
    offset_s: f64,
    /// The last gap between telemetry instants (s).
    period_s: f64,
    /// When the trails were last written (log time, s).
    trails_at_s: Option<f64>,
    /// Scenes loaded after the first (a replayed session's resets and loads).
    loads: u32,
}

/// Height of the paths (m): on the ground (a zero costs nothing in protobuf).
const PATH_Z_M: f64 = 0.0;
/// The most poses a trail message holds: each one is the whole trail so far.
pub const TRAIL_POSES: usize = 500;
/// Trails are written at most this often (Hz); the transforms carry every tick's motion.
pub const TRAIL_RATE_HZ: f64 = 10.0;
/// A reference path is written again after this long (s), so that a viewer that seeks finds it
/// near, and a long run's path (sampled ±90 s about now) follows the clock.
const REFERENCE_REFRESH_S: f64 = 1.0;

impl McapLog {
    /// Starts a log at `path` (written as `path.partial` until finished), with `scene_json`
    /// attached and the scene's name, the plant and omnibot's version as metadata.
    pub fn create(
        path: &Path,
        scene_name: &str,
        plant: &str,
        scene_json: &str,
    ) -> Result<Self, McapError> {
        let fail = |reason: String| McapError::Write {
            path: path.to_path_buf(),
            reason,
        };
        let path = &crate::files::write_target(path).map_err(|e| fail(e.to_string()))?;
        let tmp = crate::files::partial_path(path);
        let file = std::fs::File::create(&tmp).map_err(|e| fail(e.to_string()))?;
        // The `foxglove` writer logs and drops write errors: they are kept and reported at
        // `finish` instead.
        let out = CheckedFile::new(file);
        let error = out.error();
        let ctx = Context::new();
        let options = McapWriteOptions::default()
            .compression(Some(McapCompression::Zstd))
            // One worker beside the run: the same bytes on every machine, whatever its cores.
            .compression_threads(1);
        let writer = ctx
            .mcap_writer_with_options(options)
            .create(out)
            .map_err(|e| fail(e.to_string()))?;
        let meta = BTreeMap::from([
            ("scene".to_string(), scene_name.to_string()),
            ("plant".to_string(), plant.to_string()),
            ("omnibot".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ]);
        writer
            .write_metadata("omnibot", meta)
            .map_err(|e| fail(e.to_string()))?;
        writer
            .attach(&foxglove::McapAttachment {
                log_time: 0,
                create_time: 0,
                name: "scene.json".into(),
                media_type: "application/json".into(),
                data: std::borrow::Cow::Borrowed(scene_json.as_bytes()),
            })
            .map_err(|e| fail(e.to_string()))?;
        let tf = ctx.channel_builder("/tf").build();
        let scene = ctx.channel_builder("/scene").build();
        Ok(Self {
            ctx,
            writer: Some(writer),
            error,
            path: path.to_path_buf(),
            tf,
            scene,
            robots: BTreeMap::new(),
            messages: 0,
            first_t_s: None,
            last_t_s: 0.0,
            offset_s: 0.0,
            period_s: 0.0,
            trails_at_s: None,
            loads: 0,
        })
    }

    /// Another scene was loaded (a replayed session's reset or load): it is attached as
    /// `scene-N.json` at the log's time now, with a metadata record `omnibot-scene-N` (its name,
    /// plant, and the log time it begins at), N from 2.
    pub fn scene_loaded(
        &mut self,
        scene_name: &str,
        plant: &str,
        scene_json: &str,
    ) -> Result<(), McapError> {
        self.loads += 1;
        let n = self.loads + 1;
        let fail = |reason: String| McapError::Write {
            path: self.path.clone(),
            reason,
        };
        let writer = self
            .writer
            .as_ref()
            .ok_or_else(|| fail("finished".into()))?;
        let at_ns = messages::nanos(self.last_t_s + self.period_s.max(1e-3));
        let meta = BTreeMap::from([
            ("scene".to_string(), scene_name.to_string()),
            ("plant".to_string(), plant.to_string()),
            ("log_time_ns".to_string(), at_ns.to_string()),
        ]);
        writer
            .write_metadata(&format!("omnibot-scene-{n}"), meta)
            .map_err(|e| fail(e.to_string()))?;
        writer
            .attach(&foxglove::McapAttachment {
                log_time: at_ns,
                create_time: 0,
                name: format!("scene-{n}.json"),
                media_type: "application/json".into(),
                data: std::borrow::Cow::Borrowed(scene_json.as_bytes()),
            })
            .map_err(|e| fail(e.to_string()))
    }

    /// The file the log becomes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn robot(&mut self, name: &str) -> &mut RobotLog {
        let ctx = &self.ctx;
        let topic = |what: &str| format!("/robots/{name}/{what}");
        self.robots
            .entry(name.to_string())
            .or_insert_with(|| RobotLog {
                telemetry: ctx.channel_builder(topic("telemetry")).build(),
                trail_channel: ctx.channel_builder(topic("trail")).build(),
                measured_channel: ctx.channel_builder(topic("measured_trail")).build(),
                reference_channel: ctx.channel_builder(topic("reference_path")).build(),
                trail: Trail::default(),
                measured: Trail::default(),
                measured_differs: false,
                reference: None,
            })
    }

    /// One telemetry instant `t_s` (the run's time): the `rows` recorded then, and the scene as
    /// `view` shows it, taken as close to it as the caller can (each chassis stands where its row
    /// puts it; wheels, payloads and goals are the view's). The view's trails are not read: the
    /// log keeps its own from the rows, and a view without them is cheap at every tick however
    /// long the run ([`crate::sim::Sim::view_without_trails`]); a view without reference paths
    /// ([`crate::sim::Sim::view_light`]) leaves them as last written. Messages are stamped with the run's
    /// time; a run that began again (its time went back) is stamped on from where the log was,
    /// its trails begun anew.
    pub fn record(&mut self, run_t_s: f64, view: &Snapshot, rows: &[Row]) {
        // Each chassis where its row puts it (the view may be a tick later).
        let mut poses: Vec<Option<[f64; 3]>> = vec![None; view.robots.len()];
        for row in rows {
            if let Some(p) = poses.get_mut(row.robot) {
                *p = Some(row.state.pose.into());
            }
        }
        let mut t_s = run_t_s + self.offset_s;
        match self.first_t_s {
            None => self.first_t_s = Some(t_s),
            Some(_) if t_s <= self.last_t_s => {
                self.offset_s = self.last_t_s + self.period_s.max(1e-3) - run_t_s;
                t_s = run_t_s + self.offset_s;
                for r in self.robots.values_mut() {
                    r.trail = Trail::default();
                    r.measured = Trail::default();
                    r.measured_differs = false;
                    r.reference = None;
                }
            }
            Some(_) => self.period_s = t_s - self.last_t_s,
        }
        self.last_t_s = t_s;
        let t_ns = messages::nanos(t_s);
        self.tf
            .log_with_time(&messages::transforms(view, &poses, t_s), t_ns);
        self.scene.log_with_time(&messages::scene(view, t_s), t_ns);
        self.messages += 2;
        for row in rows {
            let Some(name) = view.robots.get(row.robot).map(|r| r.name.as_str()) else {
                continue;
            };
            let msg = Telemetry::of(row, name);
            let row_ns = messages::nanos(row.t_s + self.offset_s);
            let r = self.robot(name);
            r.telemetry.log_with_time(&msg, row_ns);
            let (p, m) = (row.state.pose, row.measured.pose);
            r.trail.push([p.x, p.y]);
            r.measured.push([m.x, m.y]);
            r.measured_differs |= (m.x, m.y) != (p.x, p.y);
            self.messages += 1;
        }
        for rv in &view.robots {
            // An empty path: a light view, the reference not sampled this tick.
            if rv.reference_path.is_empty() {
                continue;
            }
            let r = self.robot(&rv.name);
            // Written again when the robot has another goal (a new pose goal or path, or its
            // own reference back), else once a second: the path of a long run is sampled in a
            // window that moves with the clock, and would otherwise differ at every tick.
            let due = match &r.reference {
                Some((goal, at_s)) => *goal != rv.goal || t_s - at_s >= REFERENCE_REFRESH_S - 1e-9,
                None => true,
            };
            if due {
                let msg = messages::path(t_s, &rv.reference_path, PATH_Z_M);
                r.reference_channel.log_with_time(&msg, t_ns);
                r.reference = Some((rv.goal, t_s));
                self.messages += 1;
            }
        }
        let due = self
            .trails_at_s
            .is_none_or(|at| t_s - at >= 1.0 / TRAIL_RATE_HZ - 1e-9);
        if due {
            self.write_trails(t_s);
        }
    }

    fn write_trails(&mut self, t_s: f64) {
        let t_ns = messages::nanos(t_s);
        for r in self.robots.values() {
            if r.trail.last.is_none() {
                continue;
            }
            r.trail_channel.log_with_time(&r.trail.message(t_s), t_ns);
            self.messages += 1;
            if r.measured_differs {
                r.measured_channel
                    .log_with_time(&r.measured.message(t_s), t_ns);
                self.messages += 1;
            }
        }
        self.trails_at_s = Some(t_s);
    }

    /// Writes the summary and footer, and renames the file into place.
    pub fn finish(mut self) -> Result<McapStats, McapError> {
        // The trails as they end.
        if self.first_t_s.is_some() && self.trails_at_s != Some(self.last_t_s) {
            self.write_trails(self.last_t_s);
        }
        let fail = |reason: String| McapError::Write {
            path: self.path.clone(),
            reason,
        };
        let writer = self
            .writer
            .take()
            .ok_or_else(|| fail("already finished".into()))?;
        let out = writer.close().map_err(|e| fail(e.to_string()))?;
        let file = out.into_file();
        if let Some(e) = self.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(fail(e));
        }
        let file = file.map_err(|e| fail(e.to_string()))?;
        file.sync_all().map_err(|e| fail(e.to_string()))?;
        let bytes = file.metadata().map_err(|e| fail(e.to_string()))?.len();
        drop(file);
        let tmp = crate::files::partial_path(&self.path);
        std::fs::rename(&tmp, &self.path).map_err(|e| fail(e.to_string()))?;
        Ok(McapStats {
            messages: self.messages,
            bytes,
            span_s: self.last_t_s - self.first_t_s.unwrap_or(0.0),
        })
    }
}
