"""Python controllers: equal to the Rust law bit for bit, limited, and stopped cleanly by errors."""

import math

import numpy as np
import omnibot
from conftest import same_column
import pytest
from test_sim import short

SIN_60 = 0.8660254037844386


def wrap(a):
    # robot::wrap_angle, operation for operation.
    if -math.pi < a <= math.pi:
        return a
    w = a - math.tau * round(a / math.tau)
    if w <= -math.pi:
        return w + math.tau
    if w > math.pi:
        return w - math.tau
    return w


def python_pd(k_p, k_d):
    def law(t_s, pose, twist, ref_pose, ref_vel, ref_acc):
        e = [ref_pose[0] - pose[0], ref_pose[1] - pose[1], wrap(ref_pose[2] - pose[2])]
        ed = [ref_vel[0] - twist[0], ref_vel[1] - twist[1], ref_vel[2] - twist[2]]
        g = [k_p[i] * e[i] + k_d[i] * ed[i] for i in range(3)]
        th = pose[2]
        s, c = math.sin(th), math.cos(th)
        bx = c * g[0] + s * g[1]
        by = c * g[1] - s * g[0]
        return [by + g[2], -SIN_60 * bx - 0.5 * by + g[2], SIN_60 * bx - 0.5 * by + g[2]]

    return law


@pytest.mark.parametrize("plant", [None, "rapier"])
def test_a_python_pd_equals_the_rust_pd_bit_for_bit(plant):
    k_p, k_d = (150.0, 150.0, 50.0), (45.0, 45.0, 9.0)
    duration = 3.0 if plant is None else 0.5
    runs = []
    for law in (omnibot.PD(k_p, k_d), python_pd(k_p, k_d)):
        sim = omnibot.Sim(short(), plant=plant, duration_s=duration)
        sim.set_controller("robot", law)
        runs.append((sim.run(), sim.telemetry()))
    (sa, ta), (sb, tb) = runs
    assert len(ta["t_s"]) > 10
    for col in omnibot.TELEMETRY_COLUMNS:
        assert same_column(ta[col], tb[col]), col
    ra, rb = sa["robots"][0], sb["robots"][0]
    assert ra["controller"] == "pd" and rb["controller"] == "python"
    ra.pop("controller"), rb.pop("controller")
    assert ra == rb


def test_the_pd_tracks_the_ellipse():
    sim = omnibot.Sim(short())
    sim.set_controller("robot", omnibot.PD())
    r = sim.run()["robots"][0]
    assert r["rms_position_error_last_half_m"] < 0.05


def test_requests_beyond_the_supply_are_scaled_into_it():
    sim = omnibot.Sim(short(), duration_s=0.1)
    sim.set_controller("robot", lambda *a: [100.0, -50.0, 0.0])
    sim.run()
    t = sim.telemetry()
    assert np.allclose(t["u1_req_v"][1:], 100.0)
    assert np.allclose(t["u1_v"][1:], 24.0) and np.allclose(t["u2_v"][1:], -12.0)
    assert t["over_limit"][1:].all()


def test_an_exception_stops_the_run_with_its_traceback_and_nothing_half_written():
    calls = []

    def flaky(t_s, pose, twist, ref_pose, ref_vel, ref_acc):
        calls.append(t_s)
        if t_s >= 0.5:
            raise ZeroDivisionError("the law divided by zero")
        return [0.0, 0.0, 0.0]

    sim = omnibot.Sim(short())
    sim.set_controller("robot", flaky)
    with pytest.raises(ZeroDivisionError, match="divided by zero") as e:
        sim.run()
    # The traceback reaches into the user's function.
    assert any(f.name == "flaky" for f in e.traceback)
    t = sim.telemetry()
    assert t["t_s"].max() < 0.5
    assert np.all(np.diff(t["t_s"]) > 0)
    with pytest.raises(omnibot.SimError, match="stopped"):
        sim.step()
    n = len(calls)
    with pytest.raises(omnibot.SimError):
        sim.run()
    assert len(calls) == n


def test_a_controller_returning_the_wrong_thing_is_named():
    sim = omnibot.Sim(short())
    sim.set_controller("robot", lambda *a: [1.0, 2.0])
    with pytest.raises(ValueError, match='robot "robot".*3 finite volts'):
        sim.step(5)
    sim = omnibot.Sim(short())
    sim.set_controller("robot", lambda *a: "volts")
    with pytest.raises((TypeError, ValueError), match='robot "robot"'):
        sim.step(5)
    sim = omnibot.Sim(short())
    sim.set_controller("robot", lambda *a: [math.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        sim.step(5)


FRICTIONLESS = """
Scene(plant: Analytic(friction: None), dt_s: 0.001, duration_s: 1.0, robots: [()])
"""


def test_set_voltages_drives_open_loop():
    sim = omnibot.Sim(omnibot.Scene.from_str(FRICTIONLESS))
    # Wheels 2 and 3 in opposition push the body along its x axis (heading 0: world +x); the
    # motor model (2) then drives it towards alpha*U/beta per wheel of rim speed.
    sim.set_voltages("robot", [0.0, -12.0, 12.0])
    sim.step(500)
    p = sim.state("robot")["pose"]
    assert p[0] > 0.03 and abs(p[1]) < 1e-9 and abs(p[2]) < 1e-9
    sim.set_voltages("robot", [0.0, 0.0, 0.0])
    sim.step(499)
    assert np.allclose(sim.state("robot")["voltages"], 0.0)
    with pytest.raises(ValueError, match="3 finite"):
        sim.set_voltages("robot", [1.0])
    with pytest.raises(omnibot.SimError, match="no robot"):
        sim.set_voltages("ghost", [0.0, 0.0, 0.0])
    with pytest.raises(TypeError, match="callable"):
        sim.set_controller("robot", 3)
