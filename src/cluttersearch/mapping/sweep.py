"""The table columns a primitive sweeps: its object's footprint along the predicted motion and
the hand's stroke, widened.

Two users: memory forgets the remembered free space an executed action disturbed
(`memory.disturbed`), and the planner's sweep term counts the hidden space a candidate would
drag an object or the hand through (`planning.reward.sweep`). Both need the same footprint:
the acted-on object's voxels moved along the predicted rigid motion (a turn about the
object's centroid and a shift, interpolated in `SWEEP_STEPS` steps), plus a push's stroke or a
slide's or pick's grasp-to-goal line, each marked in the grid's (nx, ny) table plane.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import ndimage

from .grid import VoxelGrid

SWEEP_STEPS = 8


def _mark_points(mask: np.ndarray, grid: VoxelGrid, xy: np.ndarray) -> None:
    ij = np.floor((xy - grid.origin[:2]) / grid.resolution).astype(np.int64)
    keep = np.all((ij >= 0) & (ij < np.asarray(grid.shape[:2])), axis=1)
    mask[ij[keep, 0], ij[keep, 1]] = True


def _mark_segment(mask: np.ndarray, grid: VoxelGrid, a: np.ndarray, b: np.ndarray) -> None:
    """Mark the columns along the segment a -> b ((2,) metres, table frame)."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / grid.resolution)) + 1)
    _mark_points(mask, grid, a + (b - a) * np.linspace(0.0, 1.0, n)[:, None])


def dilate(mask: np.ndarray, grid: VoxelGrid, widen: float) -> np.ndarray:
    """(nx, ny) bool mask grown by a disc of `widen` metres."""
    radius = int(np.ceil(widen / grid.resolution))
    if radius <= 0 or not mask.any():
        return mask
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    return ndimage.binary_dilation(mask, structure=(xx ** 2 + yy ** 2) <= radius ** 2)


def footprint(grid: VoxelGrid, object_voxels: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the columns holding any of the (M, 3) int64 voxels."""
    mask = np.zeros(grid.shape[:2], bool)
    if len(object_voxels):
        mask[object_voxels[:, 0], object_voxels[:, 1]] = True
    return mask


def swept_columns(grid: VoxelGrid, primitive: str, parameters: dict[str, Any],
                  motion: np.ndarray | None, object_voxels: np.ndarray | None, widen: float,
                  from_step: int = 0, lifted_clear: bool = False) -> np.ndarray:
    """(nx, ny) bool: the columns a primitive sweeps (module docstring), widened by `widen`
    metres. parameters: the primitive's (push: start, direction_deg, steps, step_m; slide and
    pick: grasp, goal); motion: (4, 4) world_from_world predicted for the object, or None;
    object_voxels: (M, 3) int64 of the acted-on object; from_step: the first of the
    SWEEP_STEPS + 1 interpolated object poses marked (1 leaves out where it stands now);
    lifted_clear: a Pick's object and hand are carried clear of the table, so only where it is
    put down counts (else, conservatively, its whole way along the table)."""
    mask = np.zeros(grid.shape[:2], bool)
    if object_voxels is not None and len(object_voxels):
        columns = np.unique(object_voxels[:, :2], axis=0)
        xy = grid.origin[:2] + (columns + 0.5) * grid.resolution
        if motion is not None:
            yaw = float(np.arctan2(motion[1, 0], motion[0, 0]))
            pivot = grid.centers(object_voxels)[:, :2].mean(axis=0)  # the object's centroid
            shift = motion[:2, :2] @ pivot + motion[:2, 3] - pivot
            carried = lifted_clear and primitive == "pick"
            steps = np.linspace(0.0, 1.0, SWEEP_STEPS + 1)[SWEEP_STEPS if carried else from_step:]
            for s in steps:
                c, sn = np.cos(s * yaw), np.sin(s * yaw)
                R = np.array([[c, -sn], [sn, c]])
                _mark_points(mask, grid, (xy - pivot) @ R.T + pivot + s * shift)
        elif from_step == 0:
            _mark_points(mask, grid, xy)
    p = parameters
    if primitive == "push" and "start" in p:
        start = np.asarray(p["start"], np.float64)[:2]
        angle = np.deg2rad(float(p.get("direction_deg", 0.0)))
        length = float(p.get("steps", 0)) * float(p.get("step_m", 0.0))
        _mark_segment(mask, grid, start, start + length * np.array([np.cos(angle),
                                                                    np.sin(angle)]))
    elif "grasp" in p and "goal" in p and not (lifted_clear and primitive == "pick"):
        _mark_segment(mask, grid, np.asarray(p["grasp"], np.float64)[:2],
                      np.asarray(p["goal"], np.float64)[:2])
    return dilate(mask, grid, widen)
