"""`omnibot run --mcap` read back with the `mcap` and `mcap-protobuf-support` packages, as
Foxglove's and Rerun's users would: the channels and their schemas, one message per telemetry
tick on each, timestamps in simulated time, and every pose equal to telemetry.csv to the last
digit written."""

import csv
import math
import pathlib
import subprocess

import pytest

mcap_reader = pytest.importorskip("mcap.reader")
decoder = pytest.importorskip("mcap_protobuf.decoder")


def run_with_log(cli: str, scene: pathlib.Path, tmp: pathlib.Path, *extra: str):
    log = tmp / "run.mcap"
    out = tmp / "out"
    subprocess.run(
        [cli, "run", str(scene), "--no-render", "--out", str(out), "--mcap", str(log), *extra],
        check=True,
        capture_output=True,
    )
    with open(out / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return log, rows


def read_log(path: pathlib.Path):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        summary = reader.get_summary()
        messages = [
            (channel.topic, schema.name, message.log_time, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages()
        ]
    return summary, messages


def yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


@pytest.mark.parametrize(
    "scene, extra",
    [("paper-ellipse.ron", ["--duration", "3"]), ("playground.ron", ["--duration", "3"])],
)
def test_an_mcap_log_holds_the_run_as_telemetry_csv_has_it(cli, scenes, tmp_path, scene, extra):
    log, rows = run_with_log(cli, scenes / scene, tmp_path, *extra)
    summary, messages = read_log(log)
    robots = sorted({r["robot"] for r in rows})
    schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    expected = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate"}
    for r in robots:
        expected[f"/robots/{r}/telemetry"] = "telemetry.Telemetry"
        expected[f"/robots/{r}/trail"] = "foxglove.PosesInFrame"
        expected[f"/robots/{r}/reference_path"] = "foxglove.PosesInFrame"
    for topic, name in expected.items():
        assert schemas.get(topic) == name, schemas
    counts = {c.topic: summary.statistics.channel_message_counts[c.id] for c in summary.channels.values()}
    instants = sorted({round(float(r["t_s"]) * 1e9) for r in rows})
    assert counts["/tf"] == counts["/scene"] == len(instants)
    for r in robots:
        assert counts[f"/robots/{r}/telemetry"] == sum(1 for row in rows if row["robot"] == r)

    # Each row as its robot's typed message at its own time, the pose to the last digit.
    by_topic: dict[str, list] = {}
    for topic, name, t, msg in messages:
        by_topic.setdefault(topic, []).append((t, msg))
    seen: dict[str, int] = {}
    for row in rows:
        topic = f"/robots/{row['robot']}/telemetry"
        k = seen.get(topic, 0)
        seen[topic] = k + 1
        t, msg = by_topic[topic][k]
        assert t == round(float(row["t_s"]) * 1e9)
        for col in ("t_s", "x_m", "y_m", "theta_rad", "e_x_m", "e_y_m", "u1_v", "mass_kg"):
            assert getattr(msg, col) == float(row[col]), (topic, k, col)
        assert msg.robot == row["robot"]

    # The chassis transforms at every instant, where the rows put the robots.
    pose_at = {(round(float(r["t_s"]) * 1e9), r["robot"]): r for r in rows}
    assert [t for t, _ in by_topic["/tf"]] == instants
    for t, tf in by_topic["/tf"]:
        frames = {x.child_frame_id: x for x in tf.transforms}
        for r in robots:
            base = frames[f"{r}/base_link"]
            assert base.parent_frame_id == "world"
            row = pose_at[(t, r)]
            assert base.translation.x == float(row["x_m"])
            assert base.translation.y == float(row["y_m"])
            d = yaw(base.rotation) - float(row["theta_rad"])
            assert abs(math.remainder(d, math.tau)) < 1e-12
            assert {f"{r}/wheel_{i}" for i in (1, 2, 3)} <= frames.keys()
            assert frames[f"{r}/wheel_1"].parent_frame_id == f"{r}/base_link"

    # The scene: every robot's body, and whatever the scene file stands on the floor.
    _, first = by_topic["/scene"][0]
    ids = {e.id for e in first.entities}
    for r in robots:
        assert {f"{r}/chassis", f"{r}/wheel_1", f"{r}/wheel_2", f"{r}/wheel_3"} <= ids
    if scene == "playground.ron":
        assert {"obstacle_1", "obstacle_2", "obstacle_3", "zone_1", "zone_2"} <= ids

    # Trails: at most ten a second, the last one at the end, reaching the robot's last pose.
    for r in robots:
        trail = by_topic[f"/robots/{r}/trail"]
        times = [t for t, _ in trail]
        assert all(b - a >= 99_999_999 for a, b in zip(times[:-2], times[1:-1]))
        assert times[-1] == instants[-1]
        last_row = [row for row in rows if row["robot"] == r][-1]
        tip = trail[-1][1].poses[-1].position
        assert (tip.x, tip.y) == (float(last_row["x_m"]), float(last_row["y_m"]))
        _, ref = by_topic[f"/robots/{r}/reference_path"][0]
        assert ref.frame_id == "world" and len(ref.poses) > 100
