"""omnibot: a Kiwi-drive (three omni wheels, 120 degrees apart) robot simulator.

The adaptive backstepping controller of Huang & Tsai on an analytic model and on Rapier rigid-body
physics, driven from Python:

* ``Scene.load(path)`` / ``Scene.from_str(text)``: scenes (RON), errors as ``SceneError`` with
  ``file:line:column``;
* ``Sim(scene, plant=None)``: a run; ``step``, ``run``, ``state``, ``telemetry``, ``render``;
  ``set_controller(name, fn)`` for a Python law, ``set_voltages`` for open loop;
* ``gymnasium.make("omnibot/Kiwi-v0")`` and ``gymnasium.make_vec(..., vectorization_mode=
  "vector_entry_point")``: a learning environment whose vector form steps in Rust on all cores;
* ``sweep(scene, params, executor=None)``: parameter sweeps, on any ``concurrent.futures``
  executor (Dask, Ray through ``RayExecutor``, a process pool) or on all local cores.
"""

import os as _os

# Headless (no XDG_RUNTIME_DIR), Mesa's Vulkan device-select layer probes Wayland and prints
# "error: XDG_RUNTIME_DIR is invalid or not set" on every renderer made; omnibot picks its adapter
# itself, so the layer has nothing to add (the CLI does the same). Set before the native module
# loads, from Python, so no thread reads the environment meanwhile.
if "XDG_RUNTIME_DIR" not in _os.environ:
    _os.environ.setdefault("NODEVICE_SELECT", "1")

from ._native import (  # noqa: F401, E402
    OBS_DIM,
    PD,
    TELEMETRY_COLUMNS,
    Scene,
    SceneError,
    Sim,
    SimError,
    __version__,
)
from ._ray import RayExecutor  # noqa: F401, E402
from ._sweep import SweepError, sweep  # noqa: F401
from .env import EnvOptions, KiwiEnv, KiwiVectorEnv, register_envs  # noqa: F401

register_envs()

__all__ = [
    "EnvOptions",
    "KiwiEnv",
    "KiwiVectorEnv",
    "OBS_DIM",
    "PD",
    "RayExecutor",
    "Scene",
    "SceneError",
    "Sim",
    "SimError",
    "SweepError",
    "TELEMETRY_COLUMNS",
    "sweep",
    "__version__",
]
