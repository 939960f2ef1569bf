"""Occlusion shadows (the paper's ComputeOcclusions).

A shadow voxel is an unknown voxel above the table whose centre projects into the camera image;
its occluder is the segment label of the first occupied voxel on the ray from the voxel's
centre to the camera that the current frame confirms (as the authors: shadows are blamed on
surfaces this frame shows, never on remembered voxels of objects it does not show; completed
voxels of this frame's segments count), 0 when that voxel belongs to no segment, such as the
table, or when the ray meets none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import Observation
from .layers import BeliefLayers
from .raycast import first_occupied_toward


@dataclass(frozen=True)
class Shadows:
    """voxels: (S, 3) int64 indices; occluders: (S,) int32 segment label per shadow voxel."""

    voxels: np.ndarray
    occluders: np.ndarray

    def count_by_occluder(self) -> dict[int, int]:
        labels, counts = np.unique(self.occluders, return_counts=True)
        return {int(a): int(b) for a, b in zip(labels, counts, strict=True)}


def in_view(points: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray, width: int,
            height: int) -> np.ndarray:
    """points: (N, 3) world metres -> (N,) bool, in front of the camera and inside the image."""
    camera_from_world = np.linalg.inv(world_from_camera)
    p = points @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * p[:, 0] / z + K[0, 2]
        v = K[1, 1] * p[:, 1] / z + K[1, 2]
    return (z > 0) & (u >= -0.5) & (u < width - 0.5) & (v >= -0.5) & (v < height - 0.5)


_VIEW_MASKS: dict[tuple, np.ndarray] = {}
VIEW_MASKS_KEPT = 4  # grids and cameras whose masks are kept (an episode uses one)


def view_mask(grid, K: np.ndarray, world_from_camera: np.ndarray, width: int, height: int,
              table_z: float = 0.0) -> np.ndarray:
    """(nx, ny, nz) bool: voxels whose centre is above table_z (metres, world) and in view of
    the camera (`in_view`). Computed once per grid and camera (the head camera does not move
    within an episode) and kept for the last VIEW_MASKS_KEPT of them; the same voxels as
    `in_view` on each step's centres (tests/mapping/test_belief_and_shadows.py)."""
    key = (grid.origin.tobytes(), float(grid.voxel_size), tuple(grid.shape),
           np.asarray(K, np.float64).tobytes(),
           np.asarray(world_from_camera, np.float64).tobytes(), width, height, table_z)
    mask = _VIEW_MASKS.get(key)
    if mask is None:
        centres = grid.all_centers().reshape(-1, 3)
        mask = ((centres[:, 2] > table_z)
                & in_view(centres, K, world_from_camera, width, height)).reshape(grid.shape)
        if len(_VIEW_MASKS) >= VIEW_MASKS_KEPT:
            _VIEW_MASKS.pop(next(iter(_VIEW_MASKS)))
        _VIEW_MASKS[key] = mask
    return mask


def compute_shadows(belief: BeliefLayers, observation: Observation, table_z: float = 0.0
                    ) -> Shadows:
    """The shadows of `belief` seen from `observation`'s camera (module docstring)."""
    grid = belief.grid
    height, width = observation.depth.shape
    seen = view_mask(grid, observation.K, observation.world_from_camera, width, height,
                     table_z)
    unknown = np.argwhere(belief.unknown & seen)
    centres = grid.centers(unknown)
    occupied = (belief.occupied & ~belief.remembered).astype(np.uint8)
    flat = first_occupied_toward(np.ascontiguousarray(centres), belief.camera_position,
                                 occupied, grid.origin, grid.voxel_size, grid.shape)
    labels_flat = belief.labels.ravel()
    occluders = np.where(flat >= 0, labels_flat[np.maximum(flat, 0)], 0).astype(np.int32)
    return Shadows(unknown, occluders)
