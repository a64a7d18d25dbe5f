//! Recorded sessions without a window: a scripted session — goals, hand driving, a payload, a
//! controller switch, friction patches, a branch back and a scene loaded afresh — written by a
//! `Recorder`, read back and replayed gives its telemetry bit for bit; recordings cut short,
//! changed, of another version or not recordings at all are refused with where and why.

use omnibot::recording::history::History;
use omnibot::recording::replay::{self, HISTORY_EVERY_S, HISTORY_SPAN_S, Replay};
use omnibot::recording::{Recorder, Recording, SessionAction};
use omnibot::scene::{ActionSpec, ControllerSpec, PoseSpec, Scene};
use omnibot::sim::{PlantChoice, Sim};

const SCENE: &str = r#"Scene(
    name: "scripted",
    plant: Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005),
                  zones: [(min_m: (-1.0, -1.0), max_m: (1.0, 1.0), mu: 0.2)]),
    duration_s: 60.0,
    seed: 9,
    robots: [
        (name: "a", sensor: Encoders(), realism: (encoder_noise_counts: 0.4)),
        (name: "b", start: (x: 0.7, y: 0.0, theta: 0.0), controller: Adaptive(estimator: Composite)),
    ],
)"#;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("omnibot-model-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One thing the script does at a tick.
fn script() -> Vec<(u64, SessionAction)> {
    let goal = |x, y| SessionAction::Schedule {
        robot: Some("a".into()),
        action: ActionSpec::NewGoal {
            pose: PoseSpec { x, y, theta: 0.5 },
            limits: Default::default(),
        },
    };
    let mut s = vec![
        (100, goal(0.5, 0.4)),
        (
            400,
            SessionAction::Schedule {
                robot: Some("b".into()),
                action: ActionSpec::AddPayload {
                    mass_kg: 10.0,
                    inertia_kg_m2: 0.3,
                },
            },
        ),
    ];
    for k in 0..30 {
        s.push((
            600 + 10 * k,
            SessionAction::Steer {
                robot: "b".into(),
                v_cmd: [0.0, 0.3, 0.2],
                accel: [0.5, 0.5, 1.5],
                horizon_s: 0.3,
            },
        ));
    }
    s.push((1000, SessionAction::Pause));
    // A second back, after 32 entries (the goal, the payload and 30 steers), then on from there.
    s.push((
        1000,
        SessionAction::Branch {
            to_step: 800,
            entries: 22,
        },
    ));
    s.push((900, SessionAction::SetZones { zones: Vec::new() }));
    s.push((
        1100,
        SessionAction::SetController {
            robot: "a".into(),
            spec: ControllerSpec::Fixed(Default::default()),
            params: Default::default(),
        },
    ));
    s.push((1200, SessionAction::RestoreReference { robot: "b".into() }));
    s
}

#[test]
fn a_scripted_session_replays_from_its_recording_bit_for_bit() {
    let dir = temp_dir("recording");
    let path = dir.join("session.jsonl");
    let scene = Scene::parse(SCENE, "scripted.ron").unwrap();
    let plant = PlantChoice::Scene;
    let length_s = 3600.0;
    let mut sim = Sim::new_unbounded(&scene, plant, Some(length_s)).unwrap();
    let mut history = History::new(&sim, HISTORY_EVERY_S, HISTORY_SPAN_S).unwrap();
    let mut recorder = Recorder::create(&path, &scene, plant, length_s).unwrap();
    let mut live = Vec::new();
    let mut script = script();
    // A second scene half way: the run starts again on it.
    let mut other = scene.clone();
    other.name = Some("other".into());
    other.robots.truncate(1);
    script.push((
        1500,
        SessionAction::Load {
            scene: other.to_json(),
        },
    ));
    script.push((300, goal_b_free()));
    let mut next = 0;
    let end_step = 700;
    let mut loaded = false;
    loop {
        while next < script.len() && script[next].0 == sim.progress().0 {
            let (entry, applied) = replay::apply(
                &mut sim,
                &mut history,
                script[next].1.clone(),
                plant,
                length_s,
            )
            .unwrap();
            recorder.push(&entry).unwrap();
            if matches!(applied, replay::Applied::Loaded(_)) {
                loaded = true;
            }
            next += 1;
        }
        if loaded && next == script.len() && sim.progress().0 == end_step {
            break;
        }
        replay::tick(&mut sim, &mut history, &mut |r| live.push(format!("{r:?}"))).unwrap();
    }
    recorder.finish(end_step).unwrap();
    let recording = Recording::read(&path).unwrap();
    assert_eq!(recording.entries.len(), script.len());
    let mut replayed = Vec::new();
    Replay::new(recording)
        .unwrap()
        .run(&mut |r| replayed.push(format!("{r:?}")))
        .unwrap();
    assert_eq!(replayed.len(), live.len());
    for (i, (a, b)) in live.iter().zip(&replayed).enumerate() {
        assert_eq!(a, b, "row {i}");
    }
}

fn goal_b_free() -> SessionAction {
    SessionAction::Schedule {
        robot: None,
        action: ActionSpec::Push {
            impulse_n_s: (2.0, -1.0),
        },
    }
}

/// A short recording's text.
fn recording_text() -> String {
    let dir = temp_dir("recording-text");
    let path = dir.join("r.jsonl");
    let scene = Scene::parse(SCENE, "scripted.ron").unwrap();
    let mut r = Recorder::create(&path, &scene, PlantChoice::Scene, 100.0).unwrap();
    for (step, action) in script().into_iter().take(3) {
        r.push(&omnibot::recording::Entry { step, action }).unwrap();
    }
    r.finish(900).unwrap();
    std::fs::read_to_string(&path).unwrap()
}

fn refusal(text: &str) -> String {
    Recording::parse(text, "r.jsonl").unwrap_err().to_string()
}

#[test]
fn recordings_cut_short_changed_foreign_or_not_recordings_are_refused_with_where_and_why() {
    let text = recording_text();
    assert!(Recording::parse(&text, "r.jsonl").is_ok());
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(refusal(""), "r.jsonl: not a recording: the file is empty");
    assert_eq!(
        refusal("t_s,robot\n1,2\n"),
        "r.jsonl:1:2: not a recording (its first line is not JSON): expected ident"
    );
    assert_eq!(
        refusal("{\"name\": \"x\"}\n"),
        "r.jsonl:1:1: not a recording: its first line has no \"omnibot_recording\" format and \"version\""
    );
    // Cut at a line break: no end line.
    let cut: String = lines[..3].iter().map(|l| format!("{l}\n")).collect();
    assert_eq!(
        refusal(&cut),
        "r.jsonl: the recording has no end line after its 2 entries: the session was cut off or the file truncated"
    );
    // Cut inside a line.
    let mid = &text[..text.len() - 20];
    assert!(
        refusal(mid).contains("the line stops short (no line break): the recording is truncated"),
        "{}",
        refusal(mid)
    );
    // A number changed: the checksum says so.
    let changed = text.replacen("\"step\":100", "\"step\":101", 1);
    assert!(
        refusal(&changed).starts_with(
            "r.jsonl: the recording is corrupt: its end line (line 5) counts 3 entries with CRC-32"
        ),
        "{}",
        refusal(&changed)
    );
    // An entry that is not one, at its line and column.
    let bad = text.replacen("{\"step\":400", "{\"step\":400,\"extra\":1", 1);
    assert!(refusal(&bad).starts_with("r.jsonl:3:"), "{}", refusal(&bad));
    // Another version.
    let other = text.replacen(
        &format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION")),
        "\"version\":\"0.0.1\"",
        1,
    );
    assert_eq!(
        refusal(&other),
        format!(
            "r.jsonl: the recording was written by omnibot 0.0.1 (recording format 1); this is omnibot {} (format 1), which plays only its own",
            env!("CARGO_PKG_VERSION")
        )
    );
}
