"""Scenes from files and text, and their errors."""

import re

import omnibot
import pytest


def test_a_shipped_scene_loads_with_its_names(scenes):
    s = omnibot.Scene.load(scenes / "fleet.ron")
    assert s.name == "fleet"
    assert len(s.robot_names) > 1
    assert s.duration_s > 0 and s.dt_s > 0
    s2 = omnibot.Scene.load(str(scenes / "paper-ellipse.ron"))
    assert s2.robot_names == ["robot"]
    assert s2.control_rate_hz == 1000.0


def test_text_errors_carry_line_and_column():
    text = "Scene(\n    duration_s: 5.0,\n    robots: [()],\n    bogus: 1,\n)\n"
    with pytest.raises(omnibot.SceneError) as e:
        omnibot.Scene.from_str(text)
    msg = str(e.value)
    assert re.match(r"^4:\d+: ", msg), msg
    assert "bogus" in msg


def test_file_errors_carry_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.ron"
    bad.write_text("Scene(\n    duration_s: -1.0,\n    robots: [()],\n)\n")
    with pytest.raises(omnibot.SceneError) as e:
        omnibot.Scene.load(bad)
    msg = str(e.value)
    assert msg.startswith(f"{bad}:2:"), msg
    assert isinstance(e.value, ValueError)


def test_rules_across_fields_are_located_in_text():
    # Two robots with one name: a rule checked after parsing, still located.
    text = 'Scene(duration_s: 1.0, robots: [(name: "a"), (name: "a")])'
    with pytest.raises(omnibot.SceneError) as e:
        omnibot.Scene.from_str(text)
    assert re.match(r"^1:\d+: ", str(e.value)), str(e.value)


def test_a_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(omnibot.SceneError, match="cannot read"):
        omnibot.Scene.load(tmp_path / "nope.ron")


def test_a_scene_pickles_to_the_same_scene_and_the_same_run(scenes):
    import pickle

    import numpy as np

    s = omnibot.Scene.load(scenes / "fleet.ron")
    back = pickle.loads(pickle.dumps(s))
    assert back.to_json() == s.to_json()
    assert back.name == s.name and back.robot_names == s.robot_names
    runs = []
    for scene in (s, back):
        sim = omnibot.Sim(scene)
        sim.run(0.5)
        runs.append(sim.telemetry())
    for column in runs[0]:
        a, b = runs[0][column], runs[1][column]
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), column
    with pytest.raises(ValueError, match="not a scene"):
        omnibot.Scene._from_json('{"robots": 3}')
