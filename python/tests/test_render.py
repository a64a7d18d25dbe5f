"""Frames from the renderer as numpy arrays."""

import numpy as np
import omnibot
import pytest
from test_sim import short


def test_render_gives_an_rgba_frame_of_the_scene():
    sim = omnibot.Sim(short())
    before = sim.render(320, 240)
    assert before.shape == (240, 320, 4) and before.dtype == np.uint8
    assert (before[..., 3] == 255).all()
    # Not a blank frame: the ground, the reference and the robot differ in colour.
    assert len(np.unique(before.reshape(-1, 4), axis=0)) > 20
    sim.run(2.0)
    after = sim.render(320, 240)
    assert (after != before).any(axis=-1).mean() > 0.001
    orbit = sim.render(160, 120, camera="orbit")
    assert orbit.shape == (120, 160, 4)


def test_render_refuses_bad_arguments():
    sim = omnibot.Sim(short())
    with pytest.raises(ValueError, match="camera must be"):
        sim.render(64, 64, camera="side")
    with pytest.raises(ValueError, match="at least 1 pixel"):
        sim.render(0, 64)
    with pytest.raises(ValueError):
        sim.render(100_000, 100_000)


def test_render_headless_prints_no_device_select_error():
    # Headless, Mesa's device-select layer once printed "error: XDG_RUNTIME_DIR is invalid or not
    # set" twice on every render from Python (the CLI already kept it quiet).
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("XDG_RUNTIME_DIR", "NODEVICE_SELECT")}
    code = (
        "import omnibot\n"
        "sim = omnibot.Sim(omnibot.Scene.from_str('Scene(duration_s: 1.0, robots: [()])'))\n"
        "assert sim.render(64, 48).shape == (48, 64, 4)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "XDG_RUNTIME_DIR" not in out.stderr, out.stderr
