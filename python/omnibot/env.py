"""The Gymnasium environment ``omnibot/Kiwi-v0`` and its vector form, both over Rust.

An episode: the robot starts near the scene's start (heading drawn too) and must reach a goal
pose drawn at each reset (``task="goal"``), or follow the scene's own reference
(``task="track"``), by its three wheel voltages, one control tick per step.

* Action: wheel voltages ``Box(-U, U, (3,))``, U the robot's supply (24 V for the paper's robot);
  a request beyond it is scaled back, keeping its direction.
* Observation (12, float64), in the robot's body frame (x forward, y left): the pose error
  Z - Z_r (x, y, heading wrapped), the twist, the reference velocity and acceleration.
* Reward: ``1 - tanh(|e_xy| / 0.1 m) - 0.1 tanh(|e_theta| / 0.2 rad) - w mean((U_i/U)^2)``, at
  most 1 on the reference and never below ``-0.1 - w``, so ending early never pays.
* ``terminated``: the robot left the arena (``|x|, |y| > arena_half_m``) or the plant diverged.
  ``truncated``: the scene's ``duration_s`` is up (10 s, 10,000 steps, by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

ENV_ID = "omnibot/Kiwi-v0"


@dataclass(frozen=True)
class EnvOptions:
    """What a Kiwi environment is, for ``KiwiEnv`` and ``KiwiVectorEnv`` alike (their keyword
    arguments): the scene and plant, the task and its draws, the reward's voltage weight, and how
    ``render()`` draws. An unknown keyword is a ``TypeError`` naming it."""

    scene: _native.Scene | str | PathLike[str] | None = None
    plant: str | None = None
    task: str = "goal"
    render_mode: str | None = None
    start_range_m: float = 0.5
    heading_range_rad: float = math.pi
    goal_range_m: float = 1.0
    arena_half_m: float = 3.0
    voltage_weight: float = 0.01
    width: int = 640
    height: int = 480
    camera: str = "top"

    def __post_init__(self) -> None:
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(
                f'render_mode must be None or "rgb_array", not {self.render_mode!r}'
            )

    def config(self) -> _native._EnvConfig:
        """The Rust side's configuration (it checks the numbers)."""
        return _native._EnvConfig(
            self.scene,
            self.plant,
            self.task,
            self.start_range_m,
            self.heading_range_rad,
            self.goal_range_m,
            self.arena_half_m,
            self.voltage_weight,
        )

    @property
    def size(self) -> tuple[int, int, str]:
        return (int(self.width), int(self.height), self.camera)


def _spaces(voltage_limit_v: float) -> tuple[spaces.Box, spaces.Box]:
    u = float(voltage_limit_v)
    action = spaces.Box(-u, u, shape=(3,), dtype=np.float64)
    obs = spaces.Box(-np.inf, np.inf, shape=(_native.OBS_DIM,), dtype=np.float64)
    return action, obs


class KiwiEnv(gym.Env):
    """One Kiwi-drive robot driven by its wheel voltages (see the module's docstring).

    ``scene``: an ``omnibot.Scene``, a path, or None for the built-in scene (the paper's robot on
    the analytic plant, 1 kHz control, 10 s episodes). ``plant``: None (the scene's),
    ``"analytic"`` or ``"rapier"``. The other keywords are ``EnvOptions``' fields.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scene: _native.Scene | str | PathLike[str] | None = None,
        plant: str | None = None,
        task: str = "goal",
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        self.options = EnvOptions(scene, plant, task, render_mode, **options)
        self._env = _native._KiwiEnv(self.options.config())
        self.action_space, self.observation_space = _spaces(self._env.voltage_limit_v)
        self.render_mode = render_mode
        self._size = self.options.size

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**63))
        obs = self._env.reset(episode_seed)
        pose, goal = self._env.pose()
        return obs, {"pose": pose, "reference": goal}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(3)
        _check_finite(a)
        obs, reward, terminated, truncated = self._env.step(a[0], a[1], a[2])
        return obs, reward, terminated, truncated, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        w, h, camera = self._size
        return self._env.render(w, h, camera)[..., :3]

    @property
    def t_s(self) -> float:
        """Simulated time of the episode (s)."""
        return self._env.t_s


class KiwiVectorEnv(VectorEnv):
    """``num_envs`` Kiwi environments stepped together in Rust on all cores (no Python loop per
    environment), with Gymnasium's next-step autoreset: the step after an episode's end returns
    the first observation of a new one, with zero reward and neither flag set.

    ``reset(seed=s)`` seeds environment i with ``s + i``; ``reset(seed=[s0, s1, ...])`` gives each
    its own (the same seed twice: the same episode, e.g. to compare policies on equal terms).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 30,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        scene: _native.Scene | str | PathLike[str] | None = None,
        plant: str | None = None,
        task: str = "goal",
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        self.options = EnvOptions(scene, plant, task, render_mode, **options)
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be from 1 to 65536, got {num_envs}")
        self._v = _native._VecEnv(int(num_envs), self.options.config())
        self.num_envs = int(num_envs)
        self.single_action_space, self.single_observation_space = _spaces(
            self._v.voltage_limit_v
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = render_mode
        self._size = self.options.size

    def reset(
        self,
        *,
        seed: int | list[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None or isinstance(seed, (int, np.integer)):
            super().reset(seed=None if seed is None else int(seed))
            first = int(seed) if seed is not None else int(self.np_random.integers(2**62))
            return self._v.reset(first), {}
        seeds = [int(s) for s in seed]
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments: give one each")
        super().reset(seed=seeds[0])
        return self._v.reset(None, seeds), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.num_envs, 3)
        _check_finite(a)
        obs, rewards, terminated, truncated = self._v.step(a)
        return obs, rewards, terminated, truncated, {}

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        w, h, camera = self._size
        return tuple(self._v.render(i, w, h, camera)[..., :3] for i in range(self.num_envs))


def _check_finite(a: np.ndarray) -> None:
    """Refuses NaN or infinite voltages, as ``Sim.set_voltages`` does (they were once held at 0 V
    silently); voltages beyond the supply are clipped to it by the plant's saturation."""
    if not np.isfinite(a).all():
        raise ValueError(f"actions must be finite voltages (V), got {a.tolist()}")


def register_envs() -> None:
    """Registers ``omnibot/Kiwi-v0`` (done on ``import omnibot``; calling it again is harmless)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="omnibot.env:KiwiEnv",
        vector_entry_point="omnibot.env:KiwiVectorEnv",
        max_episode_steps=None,
    )
