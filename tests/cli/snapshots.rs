//! Snapshots and recordings from the command line: `run --snapshot-at` and `run --restore` give
//! the rest of a run byte for byte; snapshot and recording files that are empty, truncated,
//! changed, of another scene or not ours are refused with the file and the reason, exit 2, never
//! a panic.

use crate::common::{omnibot, scene_path, temp_dir};

fn refused(args: &[&str], says: &str) {
    let o = omnibot(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(says), "{args:?}: {err}");
}

#[test]
fn a_run_restored_from_its_snapshot_writes_the_rest_of_its_telemetry_byte_for_byte() {
    let dir = temp_dir("snapshot-cli");
    let scene = scene_path("payload-change.ron");
    let snap = dir.join("at-9.snap");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let o = omnibot(&[
        "run",
        &s(&scene),
        "--duration",
        "12",
        "--no-render",
        "--out",
        &s(&a),
        "--snapshot-at",
        "9",
        "--snapshot",
        &s(&snap),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Across the payload event at 10 s.
    let o = omnibot(&[
        "run",
        &s(&scene),
        "--restore",
        &s(&snap),
        "--no-render",
        "--out",
        &s(&b),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = std::fs::read_to_string(a.join("telemetry.csv")).unwrap();
    let rest = std::fs::read_to_string(b.join("telemetry.csv")).unwrap();
    let tail: Vec<&str> = rest.lines().skip(1).collect();
    assert!(tail.len() > 500);
    assert!(whole.ends_with(&(tail.join("\n") + "\n")));
    assert_eq!(
        std::fs::read_to_string(a.join("summary.json"))
            .unwrap()
            .lines()
            .filter(|l| !l.contains("wall"))
            .collect::<Vec<_>>(),
        std::fs::read_to_string(b.join("summary.json"))
            .unwrap()
            .lines()
            .filter(|l| !l.contains("wall"))
            .collect::<Vec<_>>()
    );

    let bytes = std::fs::read(&snap).unwrap();
    let file = |name: &str, b: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, b).unwrap();
        s(&p)
    };
    let scene = s(&scene);
    refused(
        &[
            "run",
            &s(&scene_path("paper-ellipse.ron")),
            "--restore",
            &s(&snap),
        ],
        "the snapshot is of scene \"payload-change\" on the analytic plant; this run is of scene \"paper-ellipse\"",
    );
    refused(
        &["run", &scene, "--plant", "rapier", "--restore", &s(&snap)],
        "this run is of scene \"payload-change\" on the rapier plant",
    );
    let cut = file("cut.snap", &bytes[..bytes.len() / 2]);
    refused(
        &["run", &scene, "--restore", &cut],
        &format!("{cut}: the snapshot is truncated"),
    );
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n - 100] ^= 4;
    let flipped = file("flipped.snap", &flipped);
    refused(
        &["run", &scene, "--restore", &flipped],
        "the snapshot is corrupt: its checksum",
    );
    let empty = file("empty.snap", b"");
    refused(
        &["run", &scene, "--restore", &empty],
        "not an omnibot snapshot: it is empty",
    );
    refused(
        &["run", &scene, "--restore", &scene],
        "not an omnibot snapshot: it begins",
    );
    refused(
        &["run", &scene, "--restore", "/nonexistent.snap"],
        "/nonexistent.snap: cannot read the snapshot",
    );
    refused(
        &[
            "run",
            &scene,
            "--snapshot-at",
            "99",
            "--snapshot",
            &s(&dir.join("x.snap")),
        ],
        "--snapshot-at 99 s must be within the run: from 0 s to before its end at 60 s",
    );
}

#[test]
fn replay_refuses_files_that_are_not_whole_recordings_of_this_version() {
    let dir = temp_dir("replay-cli");
    let write = |name: &str, text: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let empty = write("empty.jsonl", b"");
    refused(
        &["replay", &empty],
        &format!("{empty}: not a recording: the file is empty"),
    );
    let csv = write("t.csv", b"t_s,robot\n0,a\n");
    refused(&["replay", &csv], &format!("{csv}:1:2: not a recording"));
    let binary = write("b.bin", &[0xff, 0xfe, 0, 1]);
    refused(&["replay", &binary], "not a recording: not UTF-8 text");
    let header = format!(
        "{{\"omnibot_recording\":1,\"version\":\"{}\",\"plant\":\"scene\",\"duration_s\":100.0,\"scene\":{{\"name\":\"x\",\"duration_s\":5.0,\"robots\":[{{}}]}}}}\n",
        env!("CARGO_PKG_VERSION")
    );
    let entry = "{\"step\":10,\"action\":{\"Schedule\":{\"robot\":null,\"action\":{\"Push\":{\"impulse_n_s\":[1.0,0.0]}}}}}\n";
    let no_end = write("no-end.jsonl", format!("{header}{entry}").as_bytes());
    refused(
        &["replay", &no_end],
        "the recording has no end line after its 1 entries",
    );
    let crc = {
        let mut h = crc32fast::Hasher::new();
        h.update(header.as_bytes());
        h.update(entry.as_bytes());
        format!("{:08x}", h.finalize())
    };
    let whole =
        format!("{header}{entry}{{\"end\":{{\"entries\":1,\"step\":50,\"crc32\":\"{crc}\"}}}}\n");
    let ok = write("ok.jsonl", whole.as_bytes());
    let o = omnibot(&["replay", &ok]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let changed = write(
        "changed.jsonl",
        whole.replace("1.0,0.0", "2.0,0.0").as_bytes(),
    );
    refused(
        &["replay", &changed],
        "the recording is corrupt: its end line (line 3)",
    );
    // A whole recording (its checksum right) whose entry the run refuses: the line says so.
    let nobody = entry.replace("\"robot\":null", "\"robot\":\"nobody\"");
    let crc = {
        let mut h = crc32fast::Hasher::new();
        h.update(header.as_bytes());
        h.update(nobody.as_bytes());
        format!("{:08x}", h.finalize())
    };
    let end = format!("{{\"end\":{{\"entries\":1,\"step\":50,\"crc32\":\"{crc}\"}}}}\n");
    let robot = write("robot.jsonl", format!("{header}{nobody}{end}").as_bytes());
    refused(
        &["replay", &robot],
        &format!("{robot}:2:1: cannot replay this entry: no robot named \"nobody\" in the scene"),
    );
    let scene = write(
        "scene.jsonl",
        whole
            .replace("\"duration_s\":5.0", "\"duration_s\":-5.0")
            .as_bytes(),
    );
    refused(&["replay", &scene], ":1:1:");
    let other = write(
        "other.jsonl",
        whole
            .replace(
                &format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION")),
                "\"version\":\"9.9.9\"",
            )
            .as_bytes(),
    );
    refused(
        &["replay", &other],
        "the recording was written by omnibot 9.9.9",
    );
    refused(
        &["replay", "/nonexistent.jsonl"],
        "/nonexistent.jsonl: cannot read the recording",
    );
}
