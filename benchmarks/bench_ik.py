"""IK: the compiled chain (robot/chain.py) against the MuJoCo-in-Python reference, same run.

    python benchmarks/bench_ik.py [--poses 200]

Solves the same random hand-down poses over the table (positions x in [-0.3, 0.3], y in
[-0.35, 0.35], z in [0.03, 0.3] metres, any yaw) from the parked configuration with
`RobotKinematics.solve` and `solve_reference`, and prints the milliseconds per solve of each,
their ratio, and how many of the solutions agree (both reachable and within 1e-8 rad, or both
unreachable). Absolute times are this machine's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.robot.kinematics import RobotKinematics
from cluttersearch.robot.model import dual_iiwa7
from cluttersearch.robot.poses import tool_pose_down


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=200)
    args = parser.parse_args()
    kin = RobotKinematics(dual_iiwa7().arm("left"))
    rng = np.random.default_rng(0)
    targets = [tool_pose_down((rng.uniform(-0.3, 0.3), rng.uniform(-0.35, 0.35),
                               rng.uniform(0.03, 0.3)), rng.uniform(-np.pi, np.pi))
               for _ in range(args.poses)]
    seed = kin.arm.parked_q
    kin.solve(targets[0], seed)  # numba: load the cached kernel
    results, seconds = {}, {}
    for name, solve in (("reference", kin.solve_reference), ("compiled", kin.solve)):
        t = time.perf_counter()
        results[name] = [solve(T, seed) for T in targets]
        seconds[name] = (time.perf_counter() - t) / len(targets)
    agree = sum((a.ok == b.ok) and (not a.ok or np.allclose(a.q, b.q, atol=1e-8))
                for a, b in zip(results["compiled"], results["reference"], strict=True))
    reachable = sum(r.ok for r in results["reference"])
    print(f"{len(targets)} poses ({reachable} reachable): reference "
          f"{seconds['reference'] * 1e3:.3f} ms per solve, compiled "
          f"{seconds['compiled'] * 1e3:.3f} ms; {seconds['reference'] / seconds['compiled']:.1f}x;"
          f" {agree} of {len(targets)} agree")


if __name__ == "__main__":
    main()
