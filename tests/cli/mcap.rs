//! `run --mcap` and `replay --mcap` read back with the `mcap` crate: the channels and their
//! schemas, message counts and timestamps at the record rate, every robot's pose equal to
//! telemetry.csv to the last digit, the scene's entities; runs cut short by a divergence or by
//! Ctrl-C leave a whole, readable file of what was simulated; equal runs give equal bytes.

use crate::common::{omnibot, scene_path, temp_dir};
use foxglove::messages::{FrameTransforms, PosesInFrame, SceneUpdate};
use prost::Message as _;
use std::collections::{BTreeMap, HashMap};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::Command;

/// A message as read: its topic, schema name and log time (ns).
struct Read {
    topic: String,
    schema: String,
    log_time: u64,
    data: Vec<u8>,
}

/// Every message of the file in order, and its summary (which must be there: a whole file).
fn read_mcap(path: &Path) -> (Vec<Read>, mcap::Summary, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("the file has a summary section");
    let messages = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            Read {
                topic: m.channel.topic.clone(),
                schema: m.channel.schema.as_ref().unwrap().name.clone(),
                log_time: m.log_time,
                data: m.data.into_owned(),
            }
        })
        .collect();
    (messages, summary, bytes)
}

/// A protobuf field's value as the wire holds it.
#[derive(Debug, Clone, PartialEq)]
enum Field {
    Double(f64),
    Varint(u64),
    Bytes(Vec<u8>),
}

fn varint(buf: &[u8], at: &mut usize) -> u64 {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = buf[*at];
        *at += 1;
        v |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            break;
        }
    }
    v
}

/// `data` decoded by the message type `schema_name` of the schema's own descriptor set: field
/// names from the file, not from this test.
fn decode_by_schema(schema_data: &[u8], schema_name: &str, data: &[u8]) -> HashMap<String, Field> {
    let set = prost_types::FileDescriptorSet::decode(schema_data).unwrap();
    let (package, name) = schema_name.rsplit_once('.').unwrap();
    let message = set
        .file
        .iter()
        .filter(|f| f.package() == package)
        .flat_map(|f| &f.message_type)
        .find(|m| m.name() == name)
        .expect("the schema describes its message");
    let names: HashMap<i32, String> = message
        .field
        .iter()
        .map(|f| (f.number(), f.name().to_string()))
        .collect();
    let mut out = HashMap::new();
    let mut at = 0;
    while at < data.len() {
        let key = varint(data, &mut at);
        let value = match key & 7 {
            0 => Field::Varint(varint(data, &mut at)),
            1 => {
                let v = f64::from_le_bytes(data[at..at + 8].try_into().unwrap());
                at += 8;
                Field::Double(v)
            }
            2 => {
                let n = varint(data, &mut at) as usize;
                at += n;
                Field::Bytes(data[at - n..at].to_vec())
            }
            w => panic!("wire type {w} in a telemetry row"),
        };
        let name = names
            .get(&((key >> 3) as i32))
            .expect("a field the schema names");
        out.insert(name.clone(), value);
    }
    out
}

fn double(m: &HashMap<String, Field>, name: &str) -> f64 {
    match m.get(name) {
        Some(Field::Double(v)) => *v,
        // proto3 leaves zeros out.
        None => 0.0,
        other => panic!("{name}: {other:?}"),
    }
}

/// telemetry.csv as (robot, t_s, column → text) rows.
fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn yaw_of(q: &foxglove::messages::Quaternion) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Checks a finished log against the run's telemetry.csv: every row's pose as a typed message
/// and as the chassis transform, at its log time; the transforms and the scene at every
/// telemetry instant.
fn check_against_csv(mcap: &Path, csv: &Path) -> Vec<Read> {
    let (messages, summary, _) = read_mcap(mcap);
    let rows = csv_rows(csv);
    let robots: Vec<String> = {
        let mut v: Vec<String> = rows.iter().map(|r| r["robot"].clone()).collect();
        v.dedup();
        v.sort();
        v.dedup();
        v
    };
    let schemas: BTreeMap<String, String> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "protobuf");
            assert_eq!(c.message_encoding, "protobuf");
            (c.topic.clone(), schema.name.clone())
        })
        .collect();
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(
            schemas.get(topic).map(String::as_str),
            Some(schema),
            "{schemas:?}"
        );
    }
    for r in &robots {
        for (what, schema) in [
            ("telemetry", "telemetry.Telemetry"),
            ("trail", "foxglove.PosesInFrame"),
            ("reference_path", "foxglove.PosesInFrame"),
        ] {
            let topic = format!("/robots/{r}/{what}");
            assert_eq!(
                schemas.get(&topic).map(String::as_str),
                Some(schema),
                "{schemas:?}"
            );
        }
    }
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count as usize, messages.len());
    let telemetry_schema = summary
        .channels
        .values()
        .find(|c| c.topic.ends_with("/telemetry"))
        .and_then(|c| c.schema.clone())
        .unwrap();
    // Every row, in order, as its robot's typed message at its time.
    let mut telemetry: HashMap<String, Vec<&Read>> = HashMap::new();
    for m in messages
        .iter()
        .filter(|m| m.schema == "telemetry.Telemetry")
    {
        telemetry.entry(m.topic.clone()).or_default().push(m);
    }
    let mut seen: HashMap<String, usize> = HashMap::new();
    for row in &rows {
        let topic = format!("/robots/{}/telemetry", row["robot"]);
        let k = seen.entry(topic.clone()).or_default();
        let m = telemetry[&topic][*k];
        *k += 1;
        let t_s: f64 = row["t_s"].parse().unwrap();
        assert_eq!(m.log_time, (t_s * 1e9).round() as u64, "{topic} row {k}");
        let f = decode_by_schema(&telemetry_schema.data, "telemetry.Telemetry", &m.data);
        for col in ["t_s", "x_m", "y_m", "theta_rad", "e_x_m", "u1_v", "mass_kg"] {
            let want: f64 = row[col].parse().unwrap();
            assert_eq!(double(&f, col), want, "{topic} row {k}: {col}");
        }
        assert_eq!(
            f.get("robot"),
            Some(&Field::Bytes(row["robot"].as_bytes().to_vec()))
        );
        match row["m_hat_kg"].as_str() {
            "" => assert!(!f.contains_key("m_hat_kg")),
            v => assert_eq!(double(&f, "m_hat_kg"), v.parse::<f64>().unwrap()),
        }
    }
    for (topic, list) in &telemetry {
        assert_eq!(
            seen[topic],
            list.len(),
            "{topic}: rows not in telemetry.csv"
        );
    }
    // The transforms at every telemetry instant: each chassis where the row puts it.
    let tf: Vec<&Read> = messages.iter().filter(|m| m.topic == "/tf").collect();
    let scene: Vec<&Read> = messages.iter().filter(|m| m.topic == "/scene").collect();
    let instants: Vec<u64> = {
        let mut v: Vec<u64> = rows
            .iter()
            .map(|r| (r["t_s"].parse::<f64>().unwrap() * 1e9).round() as u64)
            .collect();
        v.dedup();
        v
    };
    assert_eq!(tf.iter().map(|m| m.log_time).collect::<Vec<_>>(), instants);
    assert_eq!(
        scene.iter().map(|m| m.log_time).collect::<Vec<_>>(),
        instants
    );
    let mut by_instant: HashMap<(u64, String), &BTreeMap<String, String>> = HashMap::new();
    for row in &rows {
        let t = (row["t_s"].parse::<f64>().unwrap() * 1e9).round() as u64;
        by_instant.insert((t, row["robot"].clone()), row);
    }
    for m in &tf {
        let msg = FrameTransforms::decode(m.data.as_slice()).unwrap();
        for r in &robots {
            let base = msg
                .transforms
                .iter()
                .find(|t| t.child_frame_id == format!("{r}/base_link"))
                .expect("each chassis has a transform");
            assert_eq!(base.parent_frame_id, "world");
            let wheels = msg
                .transforms
                .iter()
                .filter(|t| t.parent_frame_id == format!("{r}/base_link"))
                .count();
            assert_eq!(wheels, 3, "chassis → wheel_1..3");
            let row = by_instant[&(m.log_time, r.clone())];
            let p = base.translation.unwrap();
            assert_eq!(p.x, row["x_m"].parse::<f64>().unwrap());
            assert_eq!(p.y, row["y_m"].parse::<f64>().unwrap());
            let theta: f64 = row["theta_rad"].parse().unwrap();
            assert!(wrap(yaw_of(&base.rotation.unwrap()) - theta).abs() < 1e-12);
            let stamp = base.timestamp.unwrap();
            assert_eq!(
                u64::from(stamp.sec()) * 1_000_000_000 + u64::from(stamp.nsec()),
                m.log_time
            );
        }
    }
    let first = SceneUpdate::decode(scene[0].data.as_slice()).unwrap();
    assert_eq!(
        first.deletions.len(),
        1,
        "each update replaces the one before"
    );
    for r in &robots {
        for part in ["chassis", "wheel_1", "wheel_2", "wheel_3"] {
            let id = format!("{r}/{part}");
            let e = first
                .entities
                .iter()
                .find(|e| e.id == id)
                .unwrap_or_else(|| panic!("no entity {id}"));
            assert!(e.frame_locked, "{id} rides its frame");
        }
        // Trails at most 10 Hz, the last at the end, each the whole trail so far.
        let trail: Vec<&Read> = messages
            .iter()
            .filter(|m| m.topic == format!("/robots/{r}/trail"))
            .collect();
        assert!(!trail.is_empty());
        // (the last, at the end, may follow the one before sooner)
        for w in trail[..trail.len() - 1].windows(2) {
            assert!(
                w[1].log_time - w[0].log_time >= 99_999_999,
                "{r}: trail too often"
            );
        }
        assert_eq!(trail.last().unwrap().log_time, *instants.last().unwrap());
        let last = PosesInFrame::decode(trail.last().unwrap().data.as_slice()).unwrap();
        let end = rows.iter().rfind(|row| &row["robot"] == r).unwrap();
        let tip = last.poses.last().unwrap().position.unwrap();
        assert_eq!(tip.x, end["x_m"].parse::<f64>().unwrap());
        assert!(last.poses.len() <= omnibot::mcap_log::TRAIL_POSES + 1);
    }
    messages
}

/// Two robots on Rapier, one with encoders, a friction patch, a crate, and a payload put on at 2 s.
const SCENE: &str = r#"Scene(
    name: "mcap-payload",
    plant: Rapier(wheels: Contact, zones: [(min_m: (-1.0, -1.0), max_m: (0.0, 1.0), mu: 0.3)]),
    obstacles: [Box(center_m: (1.5, 0.0), size_m: (0.2, 0.6, 0.3), yaw_rad: 0.3)],
    duration_s: 4.0,
    robots: [
        (name: "a"),
        (name: "b", start: (x: 0.7, y: 0.0, theta: 0.0), sensor: Encoders()),
    ],
    events: [(at_s: 2.0, action: AddPayload(mass_kg: 10.0, inertia_kg_m2: 0.3))],
)"#;

#[test]
fn an_mcap_log_holds_every_telemetry_tick_with_poses_equal_to_telemetry_csv() {
    let dir = temp_dir("mcap-run");
    let log = dir.join("run.mcap");
    let scene = dir.join("payload.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let o = omnibot(&[
        "run",
        &s(&scene),
        "--no-render",
        "--out",
        &s(&dir.join("out")),
        "--mcap",
        &s(&log),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(&format!("{} (", log.display())), "{stdout}");
    assert!(!omnibot::files::partial_path(&log).exists());
    let messages = check_against_csv(&log, &dir.join("out/telemetry.csv"));
    // 100 Hz for 4 s, the final row included: 401 instants.
    assert_eq!(messages.iter().filter(|m| m.topic == "/tf").count(), 401);
    // The payload put on at 2 s rides its own frame from then on.
    let tf_at = |t_s: f64| {
        let m = messages
            .iter()
            .find(|m| m.topic == "/tf" && m.log_time == (t_s * 1e9) as u64)
            .unwrap();
        FrameTransforms::decode(m.data.as_slice()).unwrap()
    };
    let payload = |msg: &FrameTransforms| {
        msg.transforms
            .iter()
            .any(|t| t.child_frame_id.contains("/payload_"))
    };
    assert!(!payload(&tf_at(0.5)));
    assert!(
        payload(&tf_at(3.5)),
        "a payload frame after the payload is added"
    );
    let scene_at = |t_s: f64| {
        let m = messages
            .iter()
            .find(|m| m.topic == "/scene" && m.log_time == (t_s * 1e9) as u64)
            .unwrap();
        SceneUpdate::decode(m.data.as_slice()).unwrap()
    };
    let ids = |u: SceneUpdate| -> Vec<String> { u.entities.into_iter().map(|e| e.id).collect() };
    let late = ids(scene_at(3.5));
    for id in [
        "obstacle_1",
        "zone_1",
        "a/payload_1",
        "b/payload_1",
        "b/wheel_3",
    ] {
        assert!(late.contains(&id.to_string()), "{id} in {late:?}");
    }
    assert!(!ids(scene_at(0.5)).iter().any(|id| id.contains("payload")));
    // Encoders make b's measured pose its own: a measured trail of its own.
    assert!(
        messages
            .iter()
            .any(|m| m.topic == "/robots/b/measured_trail")
    );
    assert!(
        !messages
            .iter()
            .any(|m| m.topic == "/robots/a/measured_trail")
    );
    let (_, summary, bytes) = read_mcap(&log);
    let attachment = summary
        .attachment_indexes
        .iter()
        .find(|a| a.name == "scene.json")
        .expect("the scene is attached");
    let scene = mcap::read::attachment(&bytes, attachment).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&scene.data).unwrap();
    assert_eq!(json["name"], "mcap-payload");
}

#[test]
fn mcap_logs_of_a_fleet_are_byte_identical_run_to_run() {
    let dir = temp_dir("mcap-equal");
    let run = |name: &str| {
        let log = dir.join(name);
        let o = omnibot(&[
            "run",
            &s(&scene_path("fleet.ron")),
            "--duration",
            "2",
            "--no-render",
            "--out",
            &s(&dir.join(format!("{name}-out"))),
            "--mcap",
            &s(&log),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        log
    };
    let (a, b) = (run("a.mcap"), run("b.mcap"));
    check_against_csv(&a, &dir.join("a.mcap-out/telemetry.csv"));
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap());
}

#[test]
fn a_run_that_diverges_leaves_a_whole_mcap_of_what_it_simulated() {
    let dir = temp_dir("mcap-diverge");
    let log = dir.join("d.mcap");
    let o = omnibot(&[
        "run",
        &s(&scene_path("paper-line-faithful.ron")),
        "--plant",
        "rapier",
        "--no-render",
        "--out",
        &s(&dir.join("out")),
        "--mcap",
        &s(&log),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains(&format!(
            "; the MCAP log of what was simulated is {} (",
            log.display()
        )),
        "{stderr}"
    );
    let messages = check_against_csv(&log, &dir.join("out/telemetry.csv.partial"));
    assert!(messages.len() > 10);
}

#[test]
fn ctrl_c_ends_a_run_with_a_whole_mcap_and_the_telemetry_so_far() {
    let dir = temp_dir("mcap-interrupt");
    let log = dir.join("i.mcap");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_omnibot"))
        .args([
            "run",
            &s(&scene_path("paper-ellipse.ron")),
            "--duration",
            "100000",
            "--allow-long",
            "--no-render",
            "--out",
            &s(&dir.join("out")),
            "--mcap",
            &s(&log),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Well into the run: its telemetry has rows.
    let partial = dir.join("out/telemetry.csv.partial");
    let start = std::time::Instant::now();
    while std::fs::metadata(&partial).map_or(0, |m| m.len()) < 100_000 {
        assert!(start.elapsed().as_secs() < 120, "the run never got going");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SAFETY: signalling a child this test started and still owns.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("error: interrupted at t = "), "{stderr}");
    assert!(
        stderr.contains("; telemetry up to here is kept in "),
        "{stderr}"
    );
    assert!(!omnibot::files::partial_path(&log).exists());
    check_against_csv(&log, &partial);
}

#[test]
fn a_replayed_session_logs_on_in_time_across_a_scene_loaded_afresh() {
    use omnibot::recording::{Entry, Recorder, SessionAction};
    use omnibot::scene::{ActionSpec, PoseSpec, Scene};
    let dir = temp_dir("mcap-replay");
    let rec = dir.join("s.jsonl");
    let scene = Scene::load(&scene_path("paper-stabilize.ron")).unwrap();
    let mut r = Recorder::create(&rec, &scene, omnibot::sim::PlantChoice::Scene, 100.0).unwrap();
    r.push(&Entry {
        step: 200,
        action: SessionAction::Schedule {
            robot: None,
            action: ActionSpec::NewGoal {
                pose: PoseSpec {
                    x: 0.3,
                    y: 0.2,
                    theta: 0.4,
                },
                limits: Default::default(),
            },
        },
    })
    .unwrap();
    r.push(&Entry {
        step: 700,
        action: SessionAction::Load {
            scene: scene.to_json(),
        },
    })
    .unwrap();
    r.finish(500).unwrap();
    let log = dir.join("replay.mcap");
    let o = omnibot(&[
        "replay",
        &s(&rec),
        "--no-render",
        "--out",
        &s(&dir.join("out")),
        "--mcap",
        &s(&log),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (messages, summary, _) = read_mcap(&log);
    let attached: Vec<&str> = summary
        .attachment_indexes
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    assert_eq!(
        attached,
        ["scene.json", "scene-2.json"],
        "the scene loaded at 0.7 s too"
    );
    let tf: Vec<u64> = messages
        .iter()
        .filter(|m| m.topic == "/tf")
        .map(|m| m.log_time)
        .collect();
    assert!(
        tf.windows(2).all(|w| w[1] > w[0]),
        "time goes on across the load"
    );
    let rows = csv_rows(&dir.join("out/telemetry.csv"));
    let telemetry = messages
        .iter()
        .filter(|m| m.schema == "telemetry.Telemetry")
        .count();
    assert_eq!(telemetry, rows.len());
    let robots: std::collections::BTreeSet<&str> =
        rows.iter().map(|r| r["robot"].as_str()).collect();
    assert_eq!(
        tf.len() * robots.len(),
        rows.len(),
        "one instant per row of each robot"
    );
}

#[test]
fn an_mcap_log_writes_through_a_link_and_leaves_devices_pipes_and_folders_alone() {
    let dir = temp_dir("mcap-targets");
    let scene = s(&scene_path("paper-ellipse.ron"));
    let run = |log: &Path| omnibot(&["run", &scene, "--duration", "1", "--mcap", &s(log)]);
    // A link to a file yet to be made: the file is made, the link stays a link.
    let link = dir.join("link.mcap");
    std::os::unix::fs::symlink(dir.join("real.mcap"), &link).unwrap();
    let o = run(&link);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    read_mcap(&dir.join("real.mcap"));
    let fifo = dir.join("pipe");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    for target in [
        fifo.clone(),
        dir.clone(),
        std::path::PathBuf::from("/dev/null"),
    ] {
        let o = run(&target);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!(
                "{}: cannot write the MCAP log: not a regular file (a device, a pipe or a folder)",
                target.display()
            )),
            "{err}"
        );
    }
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_long_runs_reference_path_is_written_once_a_second_not_at_every_tick() {
    // Past 90 s the drawn reference is a window about now: it differs at every tick.
    let dir = temp_dir("mcap-long");
    let log = dir.join("long.mcap");
    let o = omnibot(&[
        "run",
        &s(&scene_path("paper-ellipse.ron")),
        "--duration",
        "100",
        "--mcap",
        &s(&log),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (messages, _, _) = read_mcap(&log);
    let reference = messages
        .iter()
        .filter(|m| m.topic == "/robots/robot/reference_path")
        .count();
    assert!(
        (100..=102).contains(&reference),
        "{reference} reference paths in 100 s"
    );
    assert_eq!(messages.iter().filter(|m| m.topic == "/tf").count(), 10_001);
}
