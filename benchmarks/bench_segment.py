"""Time per 640x480 frame of the scenecut segmenter, by stage, on the built-in scenes.

    python benchmarks/bench_segment.py [--scenes D1 D2 D3] [--repeats 5]

The in-run reference is the oracle segmenter (a copy of the simulator's labels), which bounds
from below what any segmenter costs in this pipeline; the paper's SceneCut took 7.3 s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.perception.geometry import organized_points
from cluttersearch.perception.segmenters import SegmenterContext, make_segmenter
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", nargs="+", default=["C1", "D1", "D2", "D3"])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    totals, oracle_totals = [], []
    for name in args.scenes:
        scene = load_scene(find_scene(name))
        world = SimWorld(scene, np.random.default_rng(0))
        obs = world.observe()
        context = SegmenterContext(scene.workspace.lower, scene.workspace.upper,
                                   scene.robot.build())
        seg = make_segmenter("scenecut", context)
        oracle = make_segmenter("oracle", context)
        seg.segment(obs)  # warm-up (numba)
        times, stages = [], {"points": [], "foreground": []}
        for _ in range(args.repeats):
            t = time.perf_counter()
            seg.segment(obs)
            times.append(time.perf_counter() - t)
            t = time.perf_counter()
            points = organized_points(obs)
            stages["points"].append(time.perf_counter() - t)
            t = time.perf_counter()
            fg = seg.foreground(obs, points)
            stages["foreground"].append(time.perf_counter() - t)
            del fg
        o = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            oracle.segment(obs)
            o.append(time.perf_counter() - t)
        totals.append(np.median(times))
        oracle_totals.append(np.median(o))
        rest = np.median(times) - np.median(stages["points"]) - np.median(stages["foreground"])
        print(f"{name}: scenecut median {np.median(times) * 1000:.0f} ms = points "
              f"{np.median(stages['points']) * 1000:.0f} + table/workspace/robot "
              f"{np.median(stages['foreground']) * 1000:.0f} + boundaries, regions, tree and cut "
              f"{rest * 1000:.0f} ms; oracle {np.median(o) * 1000:.1f} ms")
    median = float(np.median(totals))
    print(f"scenecut per 640x480 frame: median {median * 1000:.0f} ms over {len(totals)} scenes "
          f"(goal < 150 ms; the paper's SceneCut 7.3 s = {7.3 / median:.0f}x slower); "
          f"{median / float(np.median(oracle_totals)):.0f}x the oracle's cost")


if __name__ == "__main__":
    main()
