"""Belief integration of one 640x480 depth frame at 1 cm: cluttersearch's numba kernel against
pyoctomap's insertPointCloud on the same points, in the same run.

    python benchmarks/bench_integration.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.perception.segmenters import OracleSegmenter
from cluttersearch.sensing.camera import backproject
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scene", default="D1")
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    world = SimWorld(scene, np.random.default_rng(0))
    obs = world.observe()
    seg = OracleSegmenter().segment(obs)
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    integrate(Belief(grid), obs, seg)  # compile
    ours = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        integrate(Belief(grid), obs, seg)
        ours.append(time.perf_counter() - t)
    points = backproject(obs.depth, obs.K, obs.world_from_camera)
    print(f"scene {scene.name}: {len(points)} valid depth points, grid {grid.shape} at 1 cm")
    print(f"cluttersearch integrate: median {np.median(ours) * 1000:.1f} ms "
          f"(min {min(ours) * 1000:.1f} ms) over {args.repeats} runs")
    try:
        import pyoctomap
    except ImportError:
        print("pyoctomap not installed (pip install 'cluttersearch[bench]'): no comparison")
        return
    theirs = []
    origin = obs.camera_position.astype(np.float64)
    lo, hi = np.array(scene.workspace.lower), np.array(scene.workspace.upper)
    for _ in range(args.repeats):
        tree = pyoctomap.OcTree(0.01)
        tree.setProbHit(0.95)
        tree.setProbMiss(0.05)
        t = time.perf_counter()
        tree.insertPointCloud(points.astype(np.float64), origin)
        theirs.append(time.perf_counter() - t)
    del lo, hi
    print(f"pyoctomap insertPointCloud: median {np.median(theirs) * 1000:.1f} ms "
          f"(min {min(theirs) * 1000:.1f} ms)")
    print(f"speed-up (median / median): {np.median(theirs) / np.median(ours):.1f}x")


if __name__ == "__main__":
    main()
