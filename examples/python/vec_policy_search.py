"""Random search of a linear policy on the vector environment (numpy only).

    python examples/python/vec_policy_search.py [--iterations 15] [--plant rapier]

64 environments step together in Rust on all cores. Each iteration tries 8 candidate gain sets
(kp_xy, kd_xy, kp_theta, kd_theta) around the best so far, 8 seeded episodes each, and keeps the
best: the mean episode return climbs from a near-idle policy to one that tracks the goal path.
"""

import argparse
import time

import gymnasium as gym
import numpy as np
import omnibot

EPISODES = """
Scene(
    name: "policy-search",
    dt_s: 0.001, control_rate_hz: 1000.0, duration_s: 3.0,
    robots: [(reference: Goal(pose: (x: 1.0, y: 0.0, theta: 0.0)))],
)
"""
SIN_60 = np.sqrt(3.0) / 2.0
CANDIDATES, EPISODES_EACH = 8, 8
# Gains beyond these only saturate the motors harder (V/m, V/(m/s), V/rad, V/(rad/s)).
LIMITS = np.array([3000.0, 300.0, 800.0, 150.0])


def act(gains: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """Voltages of a body-frame PD per environment: gains (N, 4), obs (N, 12) -> (N, 3)."""
    e, twist, ref_vel = obs[:, 0:3], obs[:, 3:6], obs[:, 6:9]
    kp = gains[:, [0, 0, 2]]
    kd = gains[:, [1, 1, 3]]
    g = -kp * e - kd * (twist - ref_vel)
    bx, by, gt = g[:, 0], g[:, 1], g[:, 2]
    return np.stack([by + gt, -SIN_60 * bx - 0.5 * by + gt, SIN_60 * bx - 0.5 * by + gt], axis=1)


def evaluate(venv, gains: np.ndarray, seed: int, ticks: int) -> np.ndarray:
    """Mean return of each candidate (rows of `gains`) over the same EPISODES_EACH episodes."""
    per_env = np.repeat(gains, EPISODES_EACH, axis=0)
    # Every candidate meets the same starts and goals: only the policy differs.
    episodes = [1000 * seed + e for _ in range(len(gains)) for e in range(EPISODES_EACH)]
    obs, _ = venv.reset(seed=episodes)
    total = np.zeros(len(per_env))
    for _ in range(ticks):
        obs, reward, terminated, truncated, _ = venv.step(act(per_env, obs))
        total += reward
    return total.reshape(len(gains), EPISODES_EACH).mean(axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=15)
    ap.add_argument("--plant", choices=["analytic", "rapier"], default=None)
    args = ap.parse_args()
    n = CANDIDATES * EPISODES_EACH
    venv = gym.make_vec(
        "omnibot/Kiwi-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        scene=omnibot.Scene.from_str(EPISODES),
        plant=args.plant,
    )
    ticks = 3000  # one whole episode (3 s at 1 kHz)
    rng = np.random.default_rng(0)
    start = np.array([20.0, 5.0, 5.0, 1.0])  # weak: the robot lags its path
    best = start
    best_return = evaluate(venv, np.tile(best, (CANDIDATES, 1)), 0, ticks).mean()
    print(f"start   gains {np.round(best, 1)}  return {best_return:8.1f} (of at most {ticks})")
    started, steps = time.perf_counter(), 0
    for it in range(1, args.iterations + 1):
        # Multiplicative perturbations: gains stay positive and explore their scale.
        trial = best * np.exp(rng.normal(0.0, 0.5, size=(CANDIDATES, 4)))
        trial = np.clip(trial, 0.1, LIMITS)
        trial[0] = best  # the incumbent is re-scored on the new seeds
        returns = evaluate(venv, trial, it, ticks)
        steps += n * ticks
        k = int(np.argmax(returns))
        best, best_return = trial[k], returns[k]
        print(f"iter {it:2d} gains {np.round(best, 1)}  return {best_return:8.1f}")
    rate = steps / (time.perf_counter() - started)
    # Start and result on the same held-out episodes.
    held_out = evaluate(venv, np.array([start, best] * (CANDIDATES // 2)), 999, ticks)[:2]
    print(f"held-out episodes: start {held_out[0]:.1f}, found {held_out[1]:.1f}")
    print(f"{steps:,} environment steps at {rate:,.0f} steps/s (policy in numpy, physics in Rust)")


if __name__ == "__main__":
    main()
