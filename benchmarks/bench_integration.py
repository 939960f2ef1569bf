"""Belief integration of one 640x480 depth frame at 1 cm: cluttersearch's `integrate` in both
ray modes (the default "per-point", every pixel's ray; "per-voxel", one measured ray per
distinct end voxel) against pyoctomap's insertPointCloud on the same points, in the same run,
both with one ray per point (its default) and with discretize=True (one ray per end voxel).
Also the bare kernels: the per-point mode's carve_projective (every pixel's ray tested from
the voxels' side) against the voxel walk carve_rays (every pixel's ray walked), whether the
two give the same voxels, and how far the per-voxel free space is from the exact one.

    python benchmarks/bench_integration.py [--repeats 15]

Each timed call of `integrate` gets a Belief made before the clock starts (as pyoctomap's
OcTree is), and the frames after the first reuse the head camera's voxel footprints
(raycast.voxel_footprints: the camera does not move between frames); both sides' figures
are medians over the repeats, each side's first call (compilation, first allocation)
left out.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.mapping.belief import RAY_MODES, Belief, SensorModel, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.raycast import (
    backproject_valid,
    carve_projective,
    carve_rays,
    carve_voxel_rays,
)
from cluttersearch.perception.segmenters import OracleSegmenter
from cluttersearch.sensing.camera import backproject
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--scene", default="D1")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: expected at least 1")
    scene = load_scene(find_scene(args.scene))
    world = SimWorld(scene, np.random.default_rng(0))
    obs = world.observe()
    seg = OracleSegmenter().segment(obs)
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    ours = {}
    for mode in RAY_MODES:
        sensor = SensorModel(rays=mode)
        integrate(Belief(grid, sensor), obs, seg)  # compile
        ours[mode] = []
        for _ in range(args.repeats):
            belief = Belief(grid, sensor)
            t = time.perf_counter()
            integrate(belief, obs, seg)
            ours[mode].append(time.perf_counter() - t)
    points = backproject(obs.depth, obs.K, obs.world_from_camera)
    print(f"scene {scene.name}: {len(points)} valid depth points, grid {grid.shape} at 1 cm")
    for mode, times in ours.items():
        print(f"cluttersearch integrate, rays {mode}: median {np.median(times) * 1000:.1f} ms "
              f"(min {min(times) * 1000:.1f} ms) over {args.repeats} runs")
    try:
        import pyoctomap
    except ImportError:
        print("pyoctomap not installed (pip install 'cluttersearch[bench]'): no comparison")
        return
    origin = obs.camera_position.astype(np.float64)
    lo, hi = np.array(scene.workspace.lower), np.array(scene.workspace.upper)
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    exact_free, exact_hit = carve_rays(origin, np.ascontiguousarray(points), grid.origin,
                                       grid.voxel_size, grid.shape)
    exact = exact_free.astype(bool) & ~exact_hit.astype(bool)
    T = np.ascontiguousarray(obs.world_from_camera, dtype=np.float64)
    K = np.ascontiguousarray(obs.K, dtype=np.float64)
    valid_points, _ = backproject_valid(obs.depth, K, T)
    p_hit, p_carved = carve_projective(obs.depth, K, T, valid_points, grid.origin,
                                       grid.voxel_size, grid.shape)
    print(f"every pixel's ray, projective against the voxel walk: hit voxels "
          f"{int(p_hit.sum())} and {int(exact_hit.sum())} ({int((p_hit != exact_hit).sum())} "
          f"differ), free {int(p_carved.sum())} and {int(exact.sum())} "
          f"({int((p_carved != exact).sum())} differ)")
    walk_ms, projective_ms = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        carve_rays(origin, valid_points, grid.origin, grid.voxel_size, grid.shape)
        walk_ms.append((time.perf_counter() - t) * 1000)
        t = time.perf_counter()
        carve_projective(obs.depth, K, T, valid_points, grid.origin, grid.voxel_size,
                         grid.shape)
        projective_ms.append((time.perf_counter() - t) * 1000)
    print(f"    every point of the frame: carve_rays {np.median(walk_ms):.1f} ms, "
          f"carve_projective {np.median(projective_ms):.1f} ms, walk / projective = "
          f"{np.median(walk_ms) / np.median(projective_ms):.1f}x")
    _, carved = carve_voxel_rays(origin, np.ascontiguousarray(points), grid.origin,
                                 grid.voxel_size, grid.shape)
    print(f"free voxels, one ray per point {exact.sum()}, one per voxel {carved.sum()}: "
          f"{(exact & ~carved).sum()} only the first, {(carved & ~exact).sum()} only the second")
    for label, cloud in (("all valid points", points), ("points inside the workspace box",
                                                         points[inside])):
        cloud = np.ascontiguousarray(cloud, dtype=np.float64)
        theirs = {False: [], True: []}
        for discretize in (False, True):
            warm = pyoctomap.OcTree(0.01)  # its first call left out too
            warm.insertPointCloud(cloud, origin, discretize=discretize)
            for _ in range(args.repeats):
                tree = pyoctomap.OcTree(0.01)
                tree.setProbHit(0.95)
                tree.setProbMiss(0.05)
                t = time.perf_counter()
                tree.insertPointCloud(cloud, origin, discretize=discretize)
                theirs[discretize].append(time.perf_counter() - t)
        kernels = {"carve_rays (one ray per point)": carve_rays,
                   "carve_voxel_rays (one per voxel)": carve_voxel_rays}
        kernel_ms = {}
        for name, kernel in kernels.items():
            times = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                kernel(origin, cloud, grid.origin, grid.voxel_size, grid.shape)
                times.append(time.perf_counter() - t)
            kernel_ms[name] = np.median(times) * 1000
        per_point, per_voxel = (np.median(theirs[d]) for d in (False, True))
        print(f"{label} ({len(cloud)}): pyoctomap insertPointCloud median "
              f"{per_point * 1000:.1f} ms, discretize=True {per_voxel * 1000:.1f} ms; "
              + "; ".join(f"{k} {v:.1f} ms" for k, v in kernel_ms.items()))
        for mode, times in ours.items():
            mine = np.median(times)
            print(f"    full integrate, rays {mode} (every point of the frame) "
                  f"{mine * 1000:.1f} ms: {per_point / mine:.1f}x insertPointCloud, "
                  f"{per_voxel / mine:.1f}x its discretize=True")


if __name__ == "__main__":
    main()
