"""Sweeps from Python: the CLI's runs, locally, on a thread pool and on a real Dask cluster."""

import json
import subprocess
from concurrent.futures import ThreadPoolExecutor

import omnibot
import pytest

SCENE = """
Scene(
    name: "sweep-base",
    dt_s: 0.001, control_rate_hz: 1000.0, duration_s: 2.0,
    robots: [(
        start: (x: 0.2, y: 0.0, theta: 1.5707963267948966),
        controller: Adaptive(k_hat0: 2.0),
        reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.6, heading: Fixed(1.5707963267948966)),
    )],
)
"""
PARAMS = {"mass": [30.0, 45.0, 60.0], "robots.0.controller.Adaptive.lambda_m": [5.0, 10.0]}


def base():
    return omnibot.Scene.from_str(SCENE)


def test_runs_come_in_grid_order_with_their_values():
    out = omnibot.sweep(base(), PARAMS)
    assert len(out) == 6
    # The last parameter varies fastest: runs 0, 1 have mass 30; their true mass is 30 kg.
    masses = [r["robots"][0]["mass_kg"] for r in out]
    assert masses == [30.0, 30.0, 45.0, 45.0, 60.0, 60.0]
    assert all("wall_time_s" not in r for r in out)
    assert out[0] != out[1]


def test_results_equal_the_cli_sweep(cli, tmp_path):
    scene = tmp_path / "base.ron"
    scene.write_text(SCENE)
    out = tmp_path / "sweep"
    subprocess.run(
        [cli, "sweep", str(scene), "--param", "mass=30..60:3", "--param",
         "robots.0.controller.Adaptive.lambda_m=5..10:2", "--out", str(out), "--jobs", "2"],
        check=True,
    )
    lines = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    lines.sort(key=lambda v: v["run"])
    assert [v["summary"] for v in lines] == omnibot.sweep(omnibot.Scene.load(scene), PARAMS)


def test_any_executor_gives_the_same_runs():
    local = omnibot.sweep(base(), PARAMS)
    with ThreadPoolExecutor(2) as pool:
        assert omnibot.sweep(base(), PARAMS, executor=pool) == local


def test_on_a_dask_cluster():
    distributed = pytest.importorskip("distributed")
    local = omnibot.sweep(base(), PARAMS, runs_per_point=2, seed=4)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as client:
        remote = omnibot.sweep(base(), PARAMS, executor=client.get_executor(), runs_per_point=2,
                               seed=4)
        # The runs ran in the workers' processes, not here.
        pids = client.run(lambda: __import__("os").getpid())
        assert len(pids) == 2
    assert remote == local
    assert len(local) == 12


def test_bad_sweeps_are_clear_errors():
    with pytest.raises(omnibot.SceneError, match="no field `bogus`"):
        omnibot.sweep(base(), {"robots.0.bogus": [1.0]})
    with pytest.raises(ValueError, match="no values"):
        omnibot.sweep(base(), {"mass": []})
    with pytest.raises(omnibot.SweepError, match="run 0 \\(mass=-5.0"):
        omnibot.sweep(base(), {"mass": [-5.0]})
    assert omnibot.sweep(base(), {"mass": [-5.0, 40.0]}, errors="none")[0] is None


@pytest.fixture(scope="session")
def ray_cluster():
    """One local Ray cluster on 127.0.0.1 for the test session."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1",
             log_to_driver=False)
    yield ray
    ray.shutdown()


def test_on_a_ray_cluster(ray_cluster):
    import os

    local = omnibot.sweep(base(), PARAMS, runs_per_point=2, seed=4)
    executor = omnibot.RayExecutor()
    remote = omnibot.sweep(base(), PARAMS, executor=executor, runs_per_point=2, seed=4)
    assert remote == local
    assert len(local) == 12
    # The runs ran in Ray's worker processes, not here.
    pid = ray_cluster.remote(lambda: os.getpid())
    assert ray_cluster.get(pid.remote()) != os.getpid()


def test_what_a_sweep_sends_to_its_workers_is_plain_data():
    sent = []

    class Recording(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            sent.append((fn, args, kwargs))
            return super().submit(fn, *args, **kwargs)

    with Recording(2) as pool:
        omnibot.sweep(base(), PARAMS, executor=pool)

    def plain(v):
        if isinstance(v, (list, tuple)):
            return all(plain(x) for x in v)
        return v is None or isinstance(v, (str, int, float, bool))

    assert len(sent) == 6
    for fn, args, kwargs in sent:
        assert fn.__module__ == "omnibot._sweep" and fn.__name__ == "run_task"
        assert plain(args) and not kwargs, args
