"""Speed of the Python package: vector-env throughput and the overhead of one env.step.

    python examples/python/bench_env.py [--seconds 3]

Prints environment steps per second (one step = one 1 ms control tick) for the vector env on
the analytic plant (N = 64) and on Rapier contact wheels (N = 16), and the time one env.step of a
single env takes from Python beyond the same step run inside Rust.
"""

import argparse
import os
import time

import gymnasium as gym
import numpy as np
import omnibot


def vector_rate(plant: str, n: int, seconds: float) -> float:
    venv = gym.make_vec(
        "omnibot/Kiwi-v0", num_envs=n, vectorization_mode="vector_entry_point", plant=plant
    )
    venv.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-6.0, 6.0, size=(n, 3))
    for _ in range(50):
        venv.step(actions)
    steps, start = 0, time.perf_counter()
    cpu0 = os.times()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            venv.step(actions)
        steps += 100 * n
    wall = time.perf_counter() - start
    cpu1 = os.times()
    cpu = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    print(f"  CPU/wall {cpu / wall:.2f} cores", end="")
    return steps / wall


def single_overhead_us(seconds: float) -> tuple[float, float]:
    env = gym.make("omnibot/Kiwi-v0").unwrapped
    env.reset(seed=0)
    action = np.array([1.0, -2.0, 1.5])
    n = 20_000
    raw = env._env
    rust_s = min(raw._time_rust_steps(n, *action) for _ in range(3))
    best = float("inf")
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        start = time.perf_counter()
        for _ in range(n):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()
        best = min(best, time.perf_counter() - start)
    return 1e6 * best / n, 1e6 * rust_s / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    print(f"omnibot {omnibot.__version__}, {os.cpu_count()} cores")
    print("vector env, analytic plant, N = 64:", end="")
    r = vector_rate("analytic", 64, args.seconds)
    print(f"  {r:,.0f} env-steps/s")
    print("vector env, Rapier contact wheels, N = 16:", end="")
    r = vector_rate("rapier", 16, args.seconds)
    print(f"  {r:,.0f} env-steps/s")
    py_us, rust_us = single_overhead_us(args.seconds)
    print(
        f"single env.step from Python: {py_us:.2f} us, the same step in Rust: {rust_us:.2f} us, "
        f"overhead {py_us - rust_us:.2f} us"
    )


if __name__ == "__main__":
    main()
