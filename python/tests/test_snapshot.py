"""Snapshots from Python: bytes that go on bit for bit, a Sim that pickles to a worker process,
and bytes that are not a snapshot refused with the reason."""

import multiprocessing
import pickle

import omnibot
from conftest import same_column
import pytest

SCENE = """
Scene(
    name: "two-on-rapier",
    plant: Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    duration_s: 1.0, seed: 3,
    robots: [
        (name: "a", sensor: Encoders(), realism: (encoder_noise_counts: 0.5),
         reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966))),
        (name: "b", start: (x: 0.6, y: 0.0, theta: 0.0),
         controller: Adaptive(estimator: Composite),
         reference: Goal(pose: (x: 0.9, y: 0.3, theta: 1.0))),
    ],
    events: [(at_s: 0.4, robot: Some("a"), action: AddPayload(mass_kg: 5.0))],
)
"""


def fresh():
    return omnibot.Sim(omnibot.Scene.from_str(SCENE))


def rest_of(sim):
    sim.run()
    return sim.telemetry()


def test_a_restored_run_goes_on_bit_for_bit():
    whole = fresh()
    whole.step(300)
    data = whole.snapshot()
    assert isinstance(data, bytes)
    restored = omnibot.Sim.restore(data)
    assert restored.t_s == pytest.approx(0.3)
    a, b = rest_of(whole), rest_of(restored)
    # `whole` kept its first 0.3 s of rows; the restored run has only what followed.
    n = len(b["t_s"])
    assert n > 10
    for col in omnibot.TELEMETRY_COLUMNS:
        assert same_column(a[col][-n:], b[col]), col


def _finish(sim):
    sim.run()
    return sim.telemetry()


def test_a_sim_pickles_and_goes_on_in_a_worker_process_as_here():
    sim = fresh()
    sim.step(250)
    copy = pickle.loads(pickle.dumps(sim))
    assert copy.t_s == sim.t_s
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        there = pool.apply(_finish, (sim,))
    here = _finish(copy)
    for col in omnibot.TELEMETRY_COLUMNS:
        assert same_column(here[col], there[col]), col


def test_bytes_that_are_not_a_snapshot_are_refused_with_the_reason():
    sim = fresh()
    sim.step(10)
    data = sim.snapshot()
    with pytest.raises(omnibot.SimError, match="not an omnibot snapshot: it is empty"):
        omnibot.Sim.restore(b"")
    with pytest.raises(omnibot.SimError, match="truncated"):
        omnibot.Sim.restore(data[:-5])
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 1
    with pytest.raises(omnibot.SimError, match="corrupt: its checksum"):
        omnibot.Sim.restore(bytes(flipped))


def test_a_run_with_a_python_controller_cannot_be_snapshotted():
    sim = fresh()
    sim.set_controller("a", lambda obs: [0.0, 0.0, 0.0])
    with pytest.raises(omnibot.SimError, match='robot "a" is driven by a .* controller set from code'):
        sim.snapshot()
