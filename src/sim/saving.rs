//! Snapshots of a run: every piece of state that decides its future — each lane's plant (a
//! Rapier world in Rapier's serde form, the analytic bodies), the controllers with their
//! estimators, references and their clocks, sensors and realism with their seeded streams, the
//! figures so far, pending events, the clock — written as one self-contained, versioned value.
//! A run restored from it goes on bit for bit as the run it was taken from.
//!
//! On disk: a line `omnibot snapshot`, then a header (format, the omnibot version, scene, plant,
//! tick, the body's length) and the body (the scene's JSON and the run), both in postcard, serde's
//! compact binary form, which keeps every float to the bit, and a CRC-32 of all of it. A snapshot is read
//! back only by the version and format that wrote it; anything else, a truncated or corrupted file,
//! or a snapshot of another scene restored onto a run is refused with the reason.

use super::*;
use serde::{Deserialize, Serialize};

/// The layout of snapshots; bumped whenever what a run holds changes shape.
pub const SNAPSHOT_FORMAT: u32 = 1;
/// What every snapshot begins with.
const MAGIC: &[u8] = b"omnibot snapshot\n";
/// The largest snapshot read (bytes): beyond it, a file is not one of ours.
const MAX_SNAPSHOT_BYTES: u64 = 1 << 32;

/// Why a snapshot could not be taken, read or restored.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The bytes do not begin as a snapshot does.
    #[error("not an omnibot snapshot: {0}")]
    NotASnapshot(String),
    /// Written by another version of omnibot or in another format: its layout is not this one's.
    #[error(
        "the snapshot was written by omnibot {version} (snapshot format {format}); this is omnibot {} (format {}), which reads only its own",
        env!("CARGO_PKG_VERSION"),
        SNAPSHOT_FORMAT
    )]
    OtherVersion {
        /// The version that wrote it.
        version: String,
        /// Its snapshot format.
        format: u32,
    },
    /// Fewer bytes than the header says.
    #[error("the snapshot is truncated: {have} bytes of {need}")]
    Truncated {
        /// Bytes there are.
        have: u64,
        /// Bytes the header says there are.
        need: u64,
    },
    /// The bytes are not what was written (a checksum that does not match, a body that does not
    /// decode).
    #[error("the snapshot is corrupt: {0}")]
    Corrupt(String),
    /// Restored onto a run of another scene or plant.
    #[error(
        "the snapshot is of scene \"{snapshot}\" on the {snapshot_plant} plant; this run is of scene \"{run}\" on the {run_plant} plant"
    )]
    OtherScene {
        /// The snapshot's scene name.
        snapshot: String,
        /// Its plant.
        snapshot_plant: String,
        /// This run's scene name.
        run: String,
        /// This run's plant.
        run_plant: String,
    },
    /// A robot's controller has no saved form (a user's law set from code).
    #[error(
        "robot \"{robot}\" is driven by a \"{kind}\" controller set from code, which a snapshot cannot hold"
    )]
    Unsavable {
        /// The robot.
        robot: String,
        /// Its controller's kind.
        kind: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: String,
        /// What went wrong, or why its content was refused.
        reason: String,
    },
}

/// What a snapshot says of itself before its body.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Header {
    format: u32,
    version: String,
    scene_name: String,
    plant: String,
    step: u64,
    time_s: f64,
    body_bytes: u64,
}

/// The CRC-32 that ends a snapshot, of every byte before it (little-endian).
const CRC_BYTES: usize = 4;

/// A run at one tick, as bytes: from [`Sim::snapshot`], for [`Sim::from_snapshot`] and
/// [`Sim::restore`]. Read from bytes only through [`SimSnapshot::from_bytes`], which checks it.
#[derive(Debug, Clone)]
pub struct SimSnapshot {
    header: Header,
    bytes: Vec<u8>,
}

impl SimSnapshot {
    /// The snapshot's bytes, as written to disk.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Checks `bytes` as a snapshot: the magic line, the version and format, the length and the
    /// checksum. The body is decoded when restored.
    pub fn from_bytes(bytes: Vec<u8>) -> Result<SimSnapshot, SnapshotError> {
        let Some(rest) = bytes.strip_prefix(MAGIC) else {
            let shown = String::from_utf8_lossy(&bytes[..bytes.len().min(MAGIC.len())]);
            return Err(SnapshotError::NotASnapshot(if bytes.is_empty() {
                "it is empty".to_string()
            } else {
                format!("it begins {shown:?}, not \"omnibot snapshot\"")
            }));
        };
        // The format and version come first, so that any other layout is named as such.
        let header_error = |e: postcard::Error| match e {
            postcard::Error::DeserializeUnexpectedEnd => SnapshotError::Corrupt(format!(
                "it ends inside its header, after {} bytes: truncated",
                bytes.len()
            )),
            e => SnapshotError::Corrupt(format!("its header does not decode: {e}")),
        };
        let (format, after) = postcard::take_from_bytes::<u32>(rest).map_err(header_error)?;
        let (version, _) = postcard::take_from_bytes::<String>(after).map_err(header_error)?;
        if format != SNAPSHOT_FORMAT || version != env!("CARGO_PKG_VERSION") {
            return Err(SnapshotError::OtherVersion { version, format });
        }
        let (header, rest) = postcard::take_from_bytes::<Header>(rest).map_err(header_error)?;
        // The body and the checksum after it.
        let want = header.body_bytes.saturating_add(CRC_BYTES as u64);
        if (rest.len() as u64) < want {
            return Err(SnapshotError::Truncated {
                have: bytes.len() as u64,
                need: ((bytes.len() - rest.len()) as u64).saturating_add(want),
            });
        }
        if (rest.len() as u64) > want {
            return Err(SnapshotError::Corrupt(format!(
                "{} bytes follow its end",
                rest.len() as u64 - want
            )));
        }
        let (signed, sum) = bytes.split_at(bytes.len() - CRC_BYTES);
        let written = u32::from_le_bytes([sum[0], sum[1], sum[2], sum[3]]);
        let crc = crc32fast::hash(signed);
        if crc != written {
            return Err(SnapshotError::Corrupt(format!(
                "its checksum is {crc:08x}, not the {written:08x} written: bytes were changed"
            )));
        }
        Ok(SimSnapshot { header, bytes })
    }

    /// Reads and checks the snapshot in `path`.
    pub fn read(path: &std::path::Path) -> Result<SimSnapshot, SnapshotError> {
        let file = |reason: String| SnapshotError::File {
            path: path.display().to_string(),
            reason,
        };
        let size = std::fs::metadata(path)
            .map_err(|e| file(format!("cannot read the snapshot: {e}")))?
            .len();
        if size > MAX_SNAPSHOT_BYTES {
            return Err(file(format!(
                "not an omnibot snapshot: {size} bytes, over the {MAX_SNAPSHOT_BYTES} a snapshot may have"
            )));
        }
        let bytes =
            std::fs::read(path).map_err(|e| file(format!("cannot read the snapshot: {e}")))?;
        SimSnapshot::from_bytes(bytes).map_err(|e| file(e.to_string()))
    }

    /// Writes the snapshot to `path`, whole or not at all (through a temporary file beside it).
    pub fn write(&self, path: &std::path::Path) -> Result<(), SnapshotError> {
        crate::files::write_whole(path, &self.bytes).map_err(|e| SnapshotError::File {
            path: path.display().to_string(),
            reason: format!("cannot write the snapshot: {e}"),
        })
    }

    /// The tick it was taken at (plant steps since the start).
    pub fn step(&self) -> u64 {
        self.header.step
    }

    /// The simulated time it was taken at (s).
    pub fn time_s(&self) -> f64 {
        self.header.time_s
    }

    /// Its scene's name.
    pub fn scene_name(&self) -> &str {
        &self.header.scene_name
    }

    /// Its plant, in words.
    pub fn plant(&self) -> &str {
        &self.header.plant
    }

    /// The size of the snapshot (bytes).
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Never: a snapshot holds at least its header.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// The body: the scene's JSON and the run.
    fn body(&self) -> Result<(String, Sim), SnapshotError> {
        let end = self.bytes.len() - CRC_BYTES;
        let body = &self.bytes[end - self.header.body_bytes as usize..end];
        let (body, rest): (Body, _) = postcard::take_from_bytes(body)
            .map_err(|e| SnapshotError::Corrupt(format!("its body does not decode: {e}")))?;
        if !rest.is_empty() {
            return Err(SnapshotError::Corrupt(format!(
                "{} bytes of its body are left over",
                rest.len()
            )));
        }
        Ok((body.scene_json, body.sim))
    }

    /// The scene the snapshot's run is of.
    pub fn scene(&self) -> Result<Scene, SnapshotError> {
        let (json, _) = self.body()?;
        Scene::from_json(&json, "the snapshot's scene")
            .map_err(|e| SnapshotError::Corrupt(e.to_string()))
    }
}

#[derive(Serialize)]
struct BodyRef<'a> {
    scene_json: &'a str,
    sim: &'a Sim,
}

#[derive(Deserialize)]
struct Body {
    scene_json: String,
    sim: Sim,
}

impl Sim {
    /// Everything that decides the run's future, as a [`SimSnapshot`]: [`Sim::from_snapshot`]
    /// goes on from it bit for bit. Refused for a robot driven by a controller set from code
    /// (a user's law has no saved form).
    pub fn snapshot(&self) -> Result<SimSnapshot, SnapshotError> {
        if let Some(r) = self.robots().find(|r| r.drive.controller.saved().is_none()) {
            return Err(SnapshotError::Unsavable {
                robot: r.name.clone(),
                kind: r.drive.controller.kind().to_string(),
            });
        }
        let body = postcard::to_stdvec(&BodyRef {
            scene_json: &self.scene_json,
            sim: self,
        })
        .map_err(|e| SnapshotError::Corrupt(format!("the run cannot be written: {e}")))?;
        let header = Header {
            format: SNAPSHOT_FORMAT,
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene_name: self.scene_name.clone(),
            plant: self.plant_name().to_string(),
            step: self.clock.step,
            time_s: self.time_s(),
            body_bytes: body.len() as u64,
        };
        let mut bytes = MAGIC.to_vec();
        bytes.extend(
            postcard::to_stdvec(&header).map_err(|e| {
                SnapshotError::Corrupt(format!("the header cannot be written: {e}"))
            })?,
        );
        bytes.extend(body);
        let crc = crc32fast::hash(&bytes);
        bytes.extend(crc.to_le_bytes());
        Ok(SimSnapshot { header, bytes })
    }

    /// The run a snapshot holds, going on from its tick.
    pub fn from_snapshot(snapshot: &SimSnapshot) -> Result<Sim, SnapshotError> {
        let (_, mut sim) = snapshot.body()?;
        sim.locate();
        Ok(sim)
    }

    /// Puts this run back to the snapshot's tick and state. Refused, leaving the run as it was,
    /// for a snapshot of another scene or plant.
    pub fn restore(&mut self, snapshot: &SimSnapshot) -> Result<(), SnapshotError> {
        let (json, sim) = snapshot.body()?;
        if json != self.scene_json || sim.plant_name() != self.plant_name() {
            return Err(SnapshotError::OtherScene {
                snapshot: snapshot.scene_name().to_string(),
                snapshot_plant: snapshot.plant().to_string(),
                run: self.scene_name.clone(),
                run_plant: self.plant_name().to_string(),
            });
        }
        // A run on the calling thread (a user's law, one of many) stays there.
        let threads = self.threads;
        *self = sim;
        self.threads = threads;
        self.locate();
        Ok(())
    }

    /// The scene this run is of, as JSON (what snapshots and recordings carry).
    pub fn scene_json(&self) -> &str {
        &self.scene_json
    }
}

thread_local! {
    /// Set while a snapshot for [`Sim::snapshot_sharing_trails`] is written.
    static WITHOUT_TRAILS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// `serde(serialize_with)` of a robot's trails: written whole, or empty in a snapshot whose
/// trails are taken from the live run on restoring.
pub(super) fn trail<S: serde::Serializer>(t: &Vec<[f64; 2]>, s: S) -> Result<S::Ok, S::Error> {
    if WITHOUT_TRAILS.get() {
        s.collect_seq(std::iter::empty::<[f64; 2]>())
    } else {
        t.serialize(s)
    }
}

/// How long a robot's trails were when a snapshot without them was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrailMark {
    trail: usize,
    measured: usize,
    every: u64,
}

impl Sim {
    /// A snapshot without the robots' trails (the points drawn behind them), and how long they
    /// were: a session's history keeps many, and a trail is the run's largest part (16 bytes per
    /// robot per telemetry row, twice). [`Sim::adopt_trails`] gives a run restored from it the
    /// trails of the run it was taken from, as they were.
    pub fn snapshot_sharing_trails(&self) -> Result<(SimSnapshot, Vec<TrailMark>), SnapshotError> {
        let marks = self
            .robots()
            .map(|r| TrailMark {
                trail: r.log.trail.len(),
                measured: r.log.measured_trail.len(),
                every: r.log.trail_keep.every(),
            })
            .collect();
        let before = WITHOUT_TRAILS.replace(true);
        let snap = self.snapshot();
        WITHOUT_TRAILS.set(before);
        Ok((snap?, marks))
    }

    /// Gives this run (restored from [`Sim::snapshot_sharing_trails`]) the trails `later` has, up
    /// to the marks: what they were at the snapshot, when `later` is the same run gone on. Points
    /// thinned out of `later` since (runs over a million telemetry rows) stay out.
    pub fn adopt_trails(&mut self, later: &Sim, marks: &[TrailMark]) {
        for (i, m) in marks.iter().enumerate().take(self.at.len()) {
            if i >= later.at.len() {
                break;
            }
            let source = &later.robot(i).log;
            let halvings = (source.trail_keep.every() / m.every.max(1)).max(1).ilog2();
            let keep = |n: usize| n.div_ceil(1 << halvings);
            let trail = source.trail[..keep(m.trail).min(source.trail.len())].to_vec();
            let measured =
                source.measured_trail[..keep(m.measured).min(source.measured_trail.len())].to_vec();
            let (robot, ..) = self.robot_mut(i);
            robot.log.trail = trail;
            robot.log.measured_trail = measured;
        }
    }
}
