"""A PD controller written in Python raced against the paper's adaptive law on the §4.4 ellipse.

    python examples/python/pd_vs_adaptive.py [--plant rapier] [--duration 30]

Prints each law's tracking figures and writes pd_vs_adaptive.png (the paths, drawn by the
renderer) beside the working directory's other outputs.
"""

import argparse
import math
import pathlib

import numpy as np
import omnibot

SCENE = pathlib.Path(__file__).resolve().parents[2] / "assets" / "scenes" / "paper-ellipse.ron"
SIN_60 = math.sqrt(3.0) / 2.0


def pd_law(k_p=(800.0, 800.0, 200.0), k_d=(60.0, 60.0, 40.0)):
    """PD on the pose error in volts, put on each wheel's driving direction."""

    def law(t_s, pose, twist, ref_pose, ref_vel, ref_acc):
        e = ref_pose - pose
        e[2] = math.remainder(e[2], math.tau)  # heading error in [-pi, pi]
        g = np.asarray(k_p) * e + np.asarray(k_d) * (ref_vel - twist)
        s, c = math.sin(pose[2]), math.cos(pose[2])
        bx, by = c * g[0] + s * g[1], c * g[1] - s * g[0]
        return [by + g[2], -SIN_60 * bx - 0.5 * by + g[2], SIN_60 * bx - 0.5 * by + g[2]]

    return law


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=["analytic", "rapier"], default=None)
    ap.add_argument("--duration", type=float, default=30.0)
    args = ap.parse_args()
    scene = omnibot.Scene.load(SCENE)

    runs = {}
    for name in ("adaptive", "python PD"):
        sim = omnibot.Sim(scene, plant=args.plant, duration_s=args.duration)
        if name == "python PD":
            sim.set_controller("robot", pd_law())
        runs[name] = (sim.run()["robots"][0], sim)

    print(f"{'law':<10} {'RMS last half (mm)':>19} {'final error (mm)':>17} {'max |U| (V)':>12}")
    for name, (r, _) in runs.items():
        print(
            f"{name:<10} {1e3 * r['rms_position_error_last_half_m']:>19.2f} "
            f"{1e3 * r['final_position_error_m']:>17.2f} {r['max_abs_voltage_v']:>12.1f}"
        )
    # Both paths side by side, from the renderer.
    frames = [sim.render(640, 480)[..., :3] for _, sim in runs.values()]
    from render_image import write_png  # the tiny PNG writer beside this file

    write_png("pd_vs_adaptive.png", np.concatenate(frames, axis=1))
    print("wrote pd_vs_adaptive.png (left: adaptive, right: Python PD)")


if __name__ == "__main__":
    main()
