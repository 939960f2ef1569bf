"""Where one episode's time goes: per stage, and per function inside planning and execution.

    python benchmarks/profile_episode.py [--scene D1] [--agent baseline] [--seed 0] [--top 15]

Runs one episode under cProfile (after a one-action warm-up, so numba's compilation and the
caches are not counted) and prints: the seconds per stage summed over the episode's steps
(the episode record's `timing_s`), then, for the planner (`ActionPlanner.plan`) and the
simulated execution (`SimWorld.execute`), the functions with the most time spent inside them
(cProfile's cumulative table of each). cProfile slows Python-heavy code more than numba or
MuJoCo, so read shares, not absolute times; absolute times are this machine's.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
from collections import defaultdict

from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.planning.planner import ActionPlanner
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def _profiled(cls, name: str, profiler: cProfile.Profile):
    """Wrap cls.name so that each call runs under `profiler`."""
    original = getattr(cls, name)

    def wrapper(*args, **kwargs):
        profiler.enable()
        try:
            return original(*args, **kwargs)
        finally:
            profiler.disable()

    setattr(cls, name, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--agent", default="baseline")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--top", type=int, default=15)
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    run_sim_episode(scene, args.agent, seed=99, max_actions=1)  # warm-up
    profilers = {"plan": cProfile.Profile(), "execute": cProfile.Profile()}
    _profiled(ActionPlanner, "plan", profilers["plan"])
    _profiled(SimWorld, "execute", profilers["execute"])
    record = run_sim_episode(scene, args.agent, seed=args.seed)
    totals: dict[str, float] = defaultdict(float)
    for step in record["steps"]:
        for stage, seconds in step["timing_s"].items():
            totals[stage] += seconds
    n = max(1, len(record["steps"]))
    print(f"scene {scene.name}, agent {args.agent}, seed {args.seed}: {record['actions']} "
          f"actions, success {record['success']} (under cProfile)")
    print(f"  {'stage':10s} {'total s':>9s} {'per step':>9s}")
    for stage, seconds in sorted(totals.items(), key=lambda kv: -kv[1]):
        print(f"  {stage:10s} {seconds:9.3f} {seconds / n:9.3f}")
    for root, profiler in profilers.items():
        print(f"\ninside {root}(): the {args.top} functions with the most cumulative time")
        pstats.Stats(profiler).sort_stats("cumulative").print_stats(args.top)


if __name__ == "__main__":
    main()
