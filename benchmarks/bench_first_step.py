"""The first step of a fresh process against the steady state, per stage.

    python benchmarks/bench_first_step.py [--scene D1] [--agents baseline full] [--steps 4]

Each agent runs in a new Python process (numba's compiled kernels are loaded from its cache,
which `make install` fills: python -m cluttersearch.warmup); prints each stage's seconds in
the first step, the median of the later steps, and the difference. The goal is no stage
more than 0.2 s slower in the first step. Absolute times are this machine's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

CHILD = """
import json, sys
from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.world.scene import find_scene, load_scene
record = run_sim_episode(load_scene(find_scene(sys.argv[1])), sys.argv[2], seed=0,
                         max_actions=int(sys.argv[3]))
print(json.dumps([step["timing_s"] for step in record["steps"]]))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--agents", nargs="+", default=["baseline", "full"])
    parser.add_argument("--steps", type=int, default=4)
    args = parser.parse_args()
    for agent in args.agents:
        out = subprocess.run([sys.executable, "-c", CHILD, args.scene, agent, str(args.steps)],
                             check=True, capture_output=True, text=True).stdout
        steps = json.loads(out.strip().splitlines()[-1])
        if len(steps) < 2:
            print(f"{agent}: the episode ended after {len(steps)} step; nothing to compare")
            continue
        print(f"{args.scene}, {agent}, a fresh process, {len(steps)} steps:")
        worst = ("", -np.inf)
        for stage in steps[0]:
            later = float(np.median([s[stage] for s in steps[1:] if stage in s]))
            extra = steps[0][stage] - later
            worst = max(worst, (stage, extra), key=lambda t: t[1])
            print(f"  {stage:10s} first {steps[0][stage]:.3f} s, later {later:.3f} s, "
                  f"{extra:+.3f} s")
        print(f"  worst: {worst[0]} {worst[1]:+.3f} s (goal: at most +0.2 s)")


if __name__ == "__main__":
    main()
