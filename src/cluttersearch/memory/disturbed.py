"""What an action disturbed: the table columns its hand and its object swept, widened.

Memory that keeps seen-free space free is wrong where the robot has just pushed, dragged or
knocked things it could not see (the ball rolls behind a box into space remembered empty).
`disturbed_columns` marks, in the grid's (nx, ny) table plane, the footprint of the acted-on
object moved along its predicted motion (interpolated in `SWEEP_STEPS` steps), and the hand's
stroke (a push's line, a slide's drag), widened by `widen` metres (the target's radius: a
ball touched there may now lie anywhere within it). `VolumetricMemory.update` forgets the
remembered free space in those columns that the next frame does not see again.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..mapping.grid import VoxelGrid
from ..types import Action

SWEEP_STEPS = 8


def _mark_segment(mask: np.ndarray, grid: VoxelGrid, a: np.ndarray, b: np.ndarray) -> None:
    """Mark the columns along the segment a -> b ((2,) metres, table frame)."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / grid.resolution)) + 1)
    xy = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
    _mark_points(mask, grid, xy)


def _mark_points(mask: np.ndarray, grid: VoxelGrid, xy: np.ndarray) -> None:
    ij = np.floor((xy - grid.origin[:2]) / grid.resolution).astype(np.int64)
    keep = np.all((ij >= 0) & (ij < np.asarray(grid.shape[:2])), axis=1)
    mask[ij[keep, 0], ij[keep, 1]] = True


def disturbed_columns(grid: VoxelGrid, action: Action, object_voxels: np.ndarray | None,
                      widen: float) -> np.ndarray:
    """(nx, ny) bool: the columns the action disturbed (module docstring). object_voxels:
    (M, 3) int64 indices of the acted-on object in the belief it was planned on."""
    mask = np.zeros(grid.shape[:2], bool)
    motion = action.predicted_motion
    if object_voxels is not None and len(object_voxels):
        xy = grid.centers(object_voxels)[:, :2]
        if motion is not None:
            yaw = float(np.arctan2(motion[1, 0], motion[0, 0]))
            pivot = xy.mean(axis=0)
            # the motion as a turn about the object's centroid then a shift (same end pose)
            shift = motion[:2, :2] @ pivot + motion[:2, 3] - pivot
            for s in np.linspace(0.0, 1.0, SWEEP_STEPS + 1):
                c, sn = np.cos(s * yaw), np.sin(s * yaw)
                R = np.array([[c, -sn], [sn, c]])
                _mark_points(mask, grid, (xy - pivot) @ R.T + pivot + s * shift)
        else:
            _mark_points(mask, grid, xy)
    p = action.parameters
    if action.primitive == "push" and "start" in p:
        start = np.asarray(p["start"], np.float64)[:2]
        angle = np.deg2rad(float(p.get("direction_deg", 0.0)))
        length = float(p.get("steps", 0)) * float(p.get("step_m", 0.0))
        _mark_segment(mask, grid, start, start + length * np.array([np.cos(angle),
                                                                    np.sin(angle)]))
    elif "grasp" in p and "goal" in p:
        _mark_segment(mask, grid, np.asarray(p["grasp"], np.float64)[:2],
                      np.asarray(p["goal"], np.float64)[:2])
    radius = int(np.ceil(widen / grid.resolution))
    if radius > 0 and mask.any():
        yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
        mask = ndimage.binary_dilation(mask, structure=(xx ** 2 + yy ** 2) <= radius ** 2)
    return mask
