"""How far along a joint path the arm stays clear of the belief's occupied and hidden space.

The approach from home crosses free space first and comes near the clutter at its end; a
robot may run the first part faster. `clear_approach` walks the path in steps of at most
CLEAR_STEP_RAD per joint, grows the arm's collision spheres by a margin, and finds the last
configuration before any of them meets an occupied or hidden voxel; that configuration is
inserted as a waypoint (on the straight joint-space edge it lies on, so the path's shape does
not change) and its index returned. The planner marks it on the approach segment
(TrajectorySegment.clear_until, PlannerConfig.clear_margin); the execution runs the marked
part at its free-space speed when ExecutionConfig.fast_segments is "clear".
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..mapping.grid import VoxelGrid
from ..robot.collision import spheres_hit_voxels

CLEAR_STEP_RAD = 0.05  # radians per joint between two configurations checked
NEAR_TABLE_Z = 0.005  # metres: voxels whose centre lies lower are the table, not clutter


def clear_approach(path: np.ndarray, spheres_at: Callable[[np.ndarray], np.ndarray],
                   near: np.ndarray, grid: VoxelGrid, margin: float
                   ) -> tuple[np.ndarray, int]:
    """(the (M, 7) path with the split waypoint inserted, its index): the path (N, 7)
    radians is clear up to that waypoint, every configuration checked on the way there
    keeping its spheres (spheres_at(q) -> (S, 4) metres, world) `margin` metres from every
    voxel of `near` ((nx, ny, nz) uint8, 1 = occupied or hidden). Index 0 when the start
    itself is not clear; N - 1 (no waypoint inserted) when the whole path is."""
    path = np.asarray(path, dtype=np.float64)

    def is_clear(q: np.ndarray) -> bool:
        s = np.array(spheres_at(q), dtype=np.float64)
        s[:, 3] += margin
        return not np.any(spheres_hit_voxels(s, near, grid.origin, grid.voxel_size))

    if not is_clear(path[0]):
        return path, 0
    for i in range(len(path) - 1):
        a, b = path[i], path[i + 1]
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / CLEAR_STEP_RAD)))
        last = a
        for k in range(1, n + 1):
            q = a + (b - a) * (k / n)
            if not is_clear(q):
                if k == 1:  # the edge leaves clear space at once: split at its start
                    return path, i
                return np.vstack([path[:i + 1], last[None], path[i + 1:]]), i + 1
            last = q
    return path, len(path) - 1


def clear_approach_reference(path: np.ndarray, spheres_at, near: np.ndarray, grid: VoxelGrid,
                             margin: float) -> int:
    """How many of the configurations checked by `clear_approach`, in order, are clear
    before the first that is not (every sample tested, none skipped): the slow form that
    tests/planning/test_clear.py holds `clear_approach` to."""
    path = np.asarray(path, dtype=np.float64)
    samples = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / CLEAR_STEP_RAD)))
        samples += [a + (b - a) * (k / n) for k in range(1, n + 1)]
    count = 0
    for q in samples:
        s = np.array(spheres_at(q), dtype=np.float64)
        s[:, 3] += margin
        if np.any(spheres_hit_voxels(s, near, grid.origin, grid.voxel_size)):
            break
        count += 1
    return count
