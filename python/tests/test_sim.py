"""Runs from Python: stepping, summaries, state, telemetry equal to the CLI's."""

import csv
import json
import math
import subprocess

import numpy as np
import omnibot
from conftest import same_column
import pytest

SHORT = """
Scene(
    name: "short-ellipse",
    plant: Analytic(friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    dt_s: 0.001, control_rate_hz: 1000.0, duration_s: 3.0, record_rate_hz: 100.0,
    robots: [(
        name: "robot",
        start: (x: 0.2, y: 0.0, theta: 1.5707963267948966),
        controller: Adaptive(),
        reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966)),
    )],
)
"""


def short():
    return omnibot.Scene.from_str(SHORT)


def test_step_advances_time_and_stops_at_the_end():
    sim = omnibot.Sim(short())
    assert sim.t_s == 0.0 and sim.robot_names == ["robot"]
    sim.step()
    sim.step(99)
    assert math.isclose(sim.t_s, 0.1)
    with pytest.raises(omnibot.SimError, match="past the end"):
        sim.step(10_000)
    sim.step(2900)
    assert sim.done


def test_run_returns_the_summary_and_the_robot_converges():
    sim = omnibot.Sim(short())
    s = sim.run()
    assert s["scene"] == "short-ellipse" and s["plant"] == "analytic"
    assert s["steps"] == 3000 and math.isclose(s["sim_time_s"], 3.0)
    r = s["robots"][0]
    assert r["name"] == "robot" and r["controller"] == "adaptive"
    assert r["rms_position_error_last_half_m"] < 0.01
    st = sim.state("robot")
    for k in ("pose", "twist", "reference", "voltages", "estimates"):
        assert st[k].shape == (3,), k
    assert all(isinstance(v, np.ndarray) for v in st.values())
    assert list(st["mass"]) == [35.0, 10.0]
    assert np.all(np.abs(st["voltages"]) <= 24.0)
    assert np.hypot(*(st["pose"][:2] - st["reference"][:2])) < 0.01
    assert st["estimates"][0] > 0  # m_hat moves from its start


def test_run_for_a_while_then_to_the_end():
    sim = omnibot.Sim(short())
    sim.run(1.0)
    assert math.isclose(sim.t_s, 1.0)
    sim.run()
    assert sim.done


def test_telemetry_equals_the_cli_csv(cli, tmp_path):
    scene = tmp_path / "short.ron"
    scene.write_text(SHORT)
    out = tmp_path / "out"
    subprocess.run([cli, "run", str(scene), "--out", str(out), "--no-render"], check=True)
    sim = omnibot.Sim(omnibot.Scene.load(scene))
    summary = sim.run()
    tel = sim.telemetry()
    assert list(tel) == omnibot.TELEMETRY_COLUMNS
    with open(out / "telemetry.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(tel["t_s"])
    for col in omnibot.TELEMETRY_COLUMNS:
        if col == "robot":
            assert list(tel[col]) == [r[col] for r in rows]
            continue
        want = np.array([float(r[col]) if r[col] != "" else math.nan for r in rows])
        got = tel[col].astype(np.float64)
        assert np.array_equal(got, want, equal_nan=True), col
    cli_summary = json.loads((out / "summary.json").read_text())
    cli_summary.pop("wall_time_s")
    summary.pop("wall_time_s")
    assert summary == cli_summary


def test_the_same_scene_gives_the_same_telemetry_bit_for_bit():
    a, b = omnibot.Sim(short()), omnibot.Sim(short())
    a.run()
    b.run()
    ta, tb = a.telemetry(), b.telemetry()
    for col in omnibot.TELEMETRY_COLUMNS:
        assert same_column(ta[col], tb[col]), col


def test_the_rapier_plant_runs_from_python(scenes):
    sim = omnibot.Sim(omnibot.Scene.load(scenes / "rapier-ellipse.ron"), duration_s=0.5)
    s = sim.run()
    assert s["plant"] == "rapier"
    assert np.all(np.isfinite(sim.state("robot")["pose"]))
    sim2 = omnibot.Sim(short(), plant="rapier", duration_s=0.2)
    assert sim2.run()["plant"] == "rapier"


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="plant must be"):
        omnibot.Sim(short(), plant="mujoco")
    with pytest.raises(omnibot.SimError, match='no robot named "ghost"'):
        omnibot.Sim(short()).state("ghost")
    with pytest.raises(omnibot.SimError, match="duration must be"):
        omnibot.Sim(short(), duration_s=float("nan"))
    with pytest.raises(TypeError, match="omnibot.Scene or a path"):
        omnibot.Sim(42)
    with pytest.raises(omnibot.SimError, match="plant steps"):
        omnibot.Sim(short(), duration_s=1e7)
    # Telemetry kept in memory is bounded up front, not when the machine runs out.
    with pytest.raises(omnibot.SimError, match="record=False"):
        omnibot.Sim(short(), duration_s=1e5, allow_long=True)
    assert omnibot.Sim(short(), duration_s=1e5, allow_long=True, record=False).t_s == 0.0
