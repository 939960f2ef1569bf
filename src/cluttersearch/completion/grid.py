"""The reconstruction grid around one object, built the same way in synthesis and at run time.

The authors used a 64^3 grid over the object's bounding cube enlarged by a fifth of its edge on
every side; this project's default side is 32 voxels (32^3). The cube is that of the *observed*
(partial) voxels, since the true extent is unknown at run time. The observed voxels are centred
in the grid and then shifted toward the camera by CAMERA_SHIFT of the grid edge (paper section
4.2), leaving more room behind them for the hidden part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_SIDE = 32
ENLARGE = 0.2  # of the cube's edge, on every side
CAMERA_SHIFT = 0.125  # of the grid's edge, toward the camera
MIN_EDGE = 0.04  # metres: the smallest cube, for tiny partial views


@dataclass(frozen=True)
class ObjectGrid:
    """A cubic grid: origin (3,) lower corner, metres, world frame; pitch metres; n voxels
    per axis. Voxel (i, j, k) has centre origin + (i + 0.5, j + 0.5, k + 0.5) * pitch."""

    origin: np.ndarray
    pitch: float
    n: int

    @property
    def edge(self) -> float:
        return self.pitch * self.n

    @property
    def center(self) -> np.ndarray:
        return self.origin + self.edge / 2

    def centers(self) -> np.ndarray:
        """(n, n, n, 3) voxel centres, metres."""
        axis = (np.arange(self.n) + 0.5) * self.pitch
        grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
        return grid + self.origin

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) metres -> (N, 3) int64 indices (may lie outside)."""
        return np.floor((points - self.origin) / self.pitch).astype(np.int64)

    def occupancy(self, points: np.ndarray) -> np.ndarray:
        """(n, n, n) bool: voxels holding at least one of the (N, 3) points."""
        out = np.zeros((self.n,) * 3, bool)
        idx = self.index_of(points)
        idx = idx[np.all((idx >= 0) & (idx < self.n), axis=1)]
        out[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        return out


def grid_for_partial(partial_points: np.ndarray, camera_position: np.ndarray,
                     n: int = DEFAULT_SIDE) -> ObjectGrid:
    """The grid for an object seen as partial_points ((N, 3) metres, world frame)."""
    return grid_for_bounds(partial_points.min(axis=0), partial_points.max(axis=0),
                           camera_position, n)


def grid_for_bounds(lo: np.ndarray, hi: np.ndarray, camera_position: np.ndarray,
                    n: int = DEFAULT_SIDE) -> ObjectGrid:
    """The grid for an object whose partial points span lo..hi ((3,) metres, world frame)."""
    cube = max(float(np.max(hi - lo)), MIN_EDGE)
    edge = cube * (1 + 2 * ENLARGE)
    centre = (lo + hi) / 2
    toward = camera_position - centre
    norm = np.linalg.norm(toward)
    toward = toward / norm if norm > 1e-9 else np.zeros(3)
    grid_centre = centre - toward * CAMERA_SHIFT * edge  # partial sits toward the camera
    return ObjectGrid(grid_centre - edge / 2, edge / n, n)
