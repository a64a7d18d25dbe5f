"""Parameter sweeps from Python: the CLI's ``omnibot sweep`` runs, on any executor."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from os import PathLike
from typing import Any

from . import _native


class SweepError(RuntimeError):
    """A run of a sweep failed (``errors="raise"``); the message names the run and its values."""


def run_task(
    base: str,
    params: list[tuple[str, str]],
    values: list[float],
    seed: int,
    plant: str | None,
    allow_long: bool,
) -> tuple[bool, str]:
    """One run of a sweep (a plain function of plain data, so that executors can ship it)."""
    return _native.sweep_run(base, params, [(values, seed)], plant, allow_long)[0]


def sweep(
    scene: _native.Scene | str | PathLike[str],
    params: Mapping[str, Sequence[float]],
    executor: Executor | None = None,
    *,
    runs_per_point: int = 1,
    seed: int = 1,
    plant: str | None = None,
    allow_long: bool = False,
    errors: str = "raise",
) -> list[dict[str, Any] | None]:
    """Runs ``scene`` at every point of the grid ``params`` and returns the runs' summaries in
    run order, equal to the ``summary`` of each line of the CLI's ``omnibot sweep`` (the same
    grid, ``--runs-per-point`` and ``--seed``).

    ``params`` maps a dotted path into the scene (``robots.0.params.mass_kg``,
    ``plant.Rapier.ground_mu``, ``robots.*.controller.Adaptive.k_p.0``) or an alias (``mass``,
    ``inertia``, ``ground_mu``, ``friction``) to its values; the last parameter varies fastest.
    ``executor`` is any ``concurrent.futures.Executor`` (``distributed.Client.get_executor()``,
    a Ray or process pool): one task per run. Without one the runs share this machine's cores.
    ``errors="raise"`` raises ``SweepError`` at the first failed run; ``"none"`` puts None there.
    """
    if errors not in ("raise", "none"):
        raise ValueError(f'errors must be "raise" or "none", not {errors!r}')
    if not isinstance(params, Mapping):
        raise TypeError("params must be a mapping {path_or_alias: [values, ...]}")
    base, paths, runs = _native.sweep_plan(
        scene,
        [(str(k), [float(v) for v in vs]) for k, vs in params.items()],
        runs_per_point,
        seed,
        plant,
    )
    if executor is None:
        results = _native.sweep_run(
            base, paths, [(r["values"], r["seed"]) for r in runs], plant, allow_long
        )
    else:
        futures = [
            executor.submit(run_task, base, paths, r["values"], r["seed"], plant, allow_long)
            for r in runs
        ]
        results = [f.result() for f in futures]
    out: list[dict[str, Any] | None] = []
    for r, (ok, text) in zip(runs, results):
        if ok:
            out.append(json.loads(text))
        elif errors == "raise":
            values = ", ".join(f"{name}={v}" for (name, _), v in zip(paths, r["values"]))
            raise SweepError(f"run {r['run']} ({values}, seed {r['seed']}): {text}")
        else:
            out.append(None)
    return out
