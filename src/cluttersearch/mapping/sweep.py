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

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from .grid import VoxelGrid

SWEEP_STEPS = 8


def _columns(grid: VoxelGrid, xy: np.ndarray) -> np.ndarray:
    """(K, 2) int64 distinct grid columns holding the (N, 2) points (metres), inside only."""
    ij = np.floor((xy - grid.origin[:2]) / grid.voxel_size).astype(np.int64)
    keep = np.all((ij >= 0) & (ij < np.asarray(grid.shape[:2])), axis=1)
    return ij[keep]


def _segment(grid: VoxelGrid, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 2) points every voxel along the segment a -> b ((2,) metres, table frame)."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / grid.voxel_size)) + 1)
    return a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]


def disc(grid: VoxelGrid, widen: float) -> np.ndarray:
    """(D, 2) int64 column offsets within `widen` metres (a disc of whole voxels)."""
    radius = int(np.ceil(widen / grid.voxel_size))
    if radius <= 0:
        return np.zeros((1, 2), np.int64)
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    inside = (xx ** 2 + yy ** 2) <= radius ** 2
    return np.column_stack([yy[inside], xx[inside]]).astype(np.int64)


def _mark(grid: VoxelGrid, columns: np.ndarray, widen: float) -> np.ndarray:
    """(nx, ny) bool: the columns, each grown by a disc of `widen` metres (the binary
    dilation of their mask by that disc, done on the few marked columns)."""
    mask = np.zeros(grid.shape[:2], bool)
    if len(columns) == 0:
        return mask
    nx, ny = grid.shape[:2]
    flat = np.unique(columns[:, 0] * ny + columns[:, 1])
    offsets = disc(grid, widen)
    i = (flat // ny)[:, None] + offsets[None, :, 0]
    j = (flat % ny)[:, None] + offsets[None, :, 1]
    keep = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    mask[i[keep], j[keep]] = True
    return mask


@numba.njit(cache=True)
def _mark_points_kernel(xy, origin_x, origin_y, voxel_size, nx, ny, offsets):
    """_mark(grid, _columns(grid, xy), widen) in one pass: each point's column (inside the
    grid only) grown by the disc's offsets (D, 2) int64, clipped to the grid."""
    mask = np.zeros((nx, ny), np.bool_)
    seen = np.zeros((nx, ny), np.bool_)
    for n in range(xy.shape[0]):
        i = np.int64(np.floor((xy[n, 0] - origin_x) / voxel_size))
        j = np.int64(np.floor((xy[n, 1] - origin_y) / voxel_size))
        if i < 0 or i >= nx or j < 0 or j >= ny or seen[i, j]:
            continue
        seen[i, j] = True
        for d in range(offsets.shape[0]):
            a, b = i + offsets[d, 0], j + offsets[d, 1]
            if 0 <= a < nx and 0 <= b < ny:
                mask[a, b] = True
    return mask


def mark_points(grid: VoxelGrid, xy: np.ndarray, widen: float) -> np.ndarray:
    """(nx, ny) bool: the columns holding the (N, 2) points (metres; inside the grid only),
    each grown by a disc of `widen` metres: `_mark(grid, _columns(grid, xy), widen)` compiled
    (that numpy form is its reference in the tests)."""
    nx, ny = grid.shape[:2]
    return _mark_points_kernel(np.ascontiguousarray(xy, dtype=np.float64),
                               float(grid.origin[0]), float(grid.origin[1]),
                               float(grid.voxel_size), int(nx), int(ny), disc(grid, widen))


def dilate(mask: np.ndarray, grid: VoxelGrid, widen: float) -> np.ndarray:
    """(nx, ny) bool mask grown by a disc of `widen` metres."""
    return _mark(grid, np.argwhere(mask), widen)


def footprint(grid: VoxelGrid, object_voxels: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the columns holding any of the (M, 3) int64 voxels."""
    mask = np.zeros(grid.shape[:2], bool)
    if len(object_voxels):
        mask[object_voxels[:, 0], object_voxels[:, 1]] = True
    return mask


@dataclass(frozen=True)
class Footprint:
    """An object's table columns: xy (K, 2) metres, their centres; pivot (2,) metres, the
    centroid of its voxels (what a planar motion turns it about)."""

    xy: np.ndarray
    pivot: np.ndarray

    @staticmethod
    def of(grid: VoxelGrid, object_voxels: np.ndarray) -> Footprint | None:
        """The footprint of (M, 3) int64 voxels; None for none."""
        if object_voxels is None or len(object_voxels) == 0:
            return None
        ny = grid.shape[1]
        flat = np.unique(object_voxels[:, 0] * ny + object_voxels[:, 1])
        columns = np.column_stack([flat // ny, flat % ny])
        return Footprint(grid.origin[:2] + (columns + 0.5) * grid.voxel_size,
                         grid.centers(object_voxels)[:, :2].mean(axis=0))


def swept_columns(grid: VoxelGrid, primitive: str, parameters: dict[str, Any],
                  motion: np.ndarray | None, object_voxels: np.ndarray | Footprint | None,
                  widen: float, from_step: int = 0, lifted_clear: bool = False) -> np.ndarray:
    """(nx, ny) bool: the columns a primitive sweeps (module docstring), widened by `widen`
    metres. parameters: the primitive's (push: start, direction_deg, steps, step_m; slide and
    pick: grasp, goal); motion: (4, 4) world_from_world predicted for the object, or None;
    object_voxels: (M, 3) int64 of the acted-on object, or its Footprint; from_step: the first
    of the SWEEP_STEPS + 1 interpolated object poses marked (1 leaves out where it stands now);
    lifted_clear: a Pick's object and hand are carried clear of the table, so only where it is
    put down counts (else, conservatively, its whole way along the table)."""
    points = [np.zeros((0, 2))]
    shape = (object_voxels if isinstance(object_voxels, Footprint)
             else Footprint.of(grid, object_voxels))
    if shape is not None:
        xy, pivot = shape.xy, shape.pivot
        if motion is not None:
            yaw = float(np.arctan2(motion[1, 0], motion[0, 0]))
            shift = motion[:2, :2] @ pivot + motion[:2, 3] - pivot
            carried = lifted_clear and primitive == "pick"
            steps = np.linspace(0.0, 1.0, SWEEP_STEPS + 1)[SWEEP_STEPS if carried else from_step:]
            c, sn = np.cos(steps * yaw), np.sin(steps * yaw)  # (S,): each pose's turn
            x, y = (xy - pivot).T
            px = c[:, None] * x - sn[:, None] * y + (pivot[0] + steps * shift[0])[:, None]
            py = sn[:, None] * x + c[:, None] * y + (pivot[1] + steps * shift[1])[:, None]
            points.append(np.column_stack([px.ravel(), py.ravel()]))
        elif from_step == 0:
            points.append(xy)
    p = parameters
    if primitive == "push" and "start" in p:
        start = np.asarray(p["start"], np.float64)[:2]
        angle = np.deg2rad(float(p.get("direction_deg", 0.0)))
        length = float(p.get("steps", 0)) * float(p.get("step_m", 0.0))
        points.append(_segment(grid, start, start + length * np.array([np.cos(angle),
                                                                      np.sin(angle)])))
    elif "grasp" in p and "goal" in p and not (lifted_clear and primitive == "pick"):
        points.append(_segment(grid, np.asarray(p["grasp"], np.float64)[:2],
                               np.asarray(p["goal"], np.float64)[:2]))
    return mark_points(grid, np.vstack(points), widen)
