"""Per-step time by stage on a scene (default D1): observe, segment, map, shadows, plan,
execute, over one baseline episode per seed.

    python benchmarks/bench_step.py [--scene D1] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse

import numpy as np

from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.world.scene import find_scene, load_scene


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    run_sim_episode(scene, "baseline", seed=99)  # warm-up: numba compilation, caches
    rows = []
    for seed in args.seeds:
        record = run_sim_episode(scene, "baseline", seed=seed)
        rows += [s["timing_s"] for s in record["steps"]]
        print(f"seed {seed}: success={record['success']} actions={record['actions']}")
    stages = ["observe", "segment", "map", "shadows", "plan", "execute"]
    print(f"{len(rows)} steps on scene {scene.name}; seconds per step (median, max):")
    for stage in stages:
        values = np.array([r[stage] for r in rows])
        print(f"  {stage:8s} {np.median(values):6.3f} {values.max():6.3f}")
    perception_planning = np.array([r["segment"] + r["map"] + r["shadows"] + r["plan"]
                                    for r in rows])
    print(f"  perception + planning: median {np.median(perception_planning):.3f} s per step "
          f"(paper: 20.6 s; ratio {20.6 / np.median(perception_planning):.0f}x)")


if __name__ == "__main__":
    main()
