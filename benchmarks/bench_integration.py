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
from cluttersearch.mapping.raycast import carve_rays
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
    origin = obs.camera_position.astype(np.float64)
    lo, hi = np.array(scene.workspace.lower), np.array(scene.workspace.upper)
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    for label, cloud in (("all valid points", points), ("points inside the workspace box",
                                                         points[inside])):
        theirs = []
        for _ in range(args.repeats):
            tree = pyoctomap.OcTree(0.01)
            tree.setProbHit(0.95)
            tree.setProbMiss(0.05)
            t = time.perf_counter()
            tree.insertPointCloud(np.ascontiguousarray(cloud, dtype=np.float64), origin)
            theirs.append(time.perf_counter() - t)
        ours_kernel = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            carve_rays(origin, np.ascontiguousarray(cloud), grid.origin, grid.resolution,
                       grid.shape)
            ours_kernel.append(time.perf_counter() - t)
        print(f"{label} ({len(cloud)}): pyoctomap insertPointCloud median "
              f"{np.median(theirs) * 1000:.1f} ms; cluttersearch carve_rays median "
              f"{np.median(ours_kernel) * 1000:.1f} ms; full integrate median "
              f"{np.median(ours) * 1000:.1f} ms; speed-up of full integrate "
              f"{np.median(theirs) / np.median(ours):.1f}x")


if __name__ == "__main__":
    main()
