"""Shape completion of every object of a scene (default D1) in one batch, onnxruntime on the CPU.

    python benchmarks/bench_completion.py [--scene D1] [--model PATH] [--repeats 10]

Reported against the paper's 1.67 s per scene on a GPU, and against the rest of the agent's
step (segment + map) measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.completion.completer import DEFAULT_MODEL, BeliefCompleter
from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.perception.segmenters import SegmenterContext, make_segmenter
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--model", default=str(DEFAULT_MODEL))
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    world = SimWorld(scene, np.random.default_rng(0))
    obs = world.observe()
    ws = scene.workspace
    seg = make_segmenter("scenecut", SegmenterContext(ws.lower, ws.upper, scene.robot.build()))
    grid = VoxelGrid.over_box(ws.lower, ws.upper, 0.01)
    completer = BeliefCompleter(args.model)
    times, other, parts = [], [], []
    for _ in range(args.repeats + 1):
        t = time.perf_counter()
        segmentation = seg.segment(obs)
        belief = integrate(Belief(grid), obs, segmentation)
        t1 = time.perf_counter()
        completer.complete(belief, obs, segmentation)
        t2 = time.perf_counter()
        other.append(t1 - t)
        times.append(t2 - t1)
        parts.append(completer.timings)
    times, other, parts = times[1:], other[1:], parts[1:]
    objects = len(belief.object_voxels)
    print(f"scene {scene.name}: {objects} objects completed per call ({completer.n}^3 grids)")
    print(f"completion: median {np.median(times) * 1000:.1f} ms per scene (goal < 50 ms; the "
          f"paper 1670 ms on a GPU, {1.67 / np.median(times):.0f}x slower)")
    print("  of which " + ", ".join(
        f"{k} {np.median([p[k] for p in parts]) * 1000:.1f} ms" for k in parts[0]))
    print(f"segment + map in the same run: median {np.median(other) * 1000:.1f} ms "
          f"(completion adds {np.median(times) / np.median(other) * 100:.0f} %)")


if __name__ == "__main__":
    main()
