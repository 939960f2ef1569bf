"""Dense voxel grid geometry over the workspace box (table frame, metres)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VoxelGrid:
    """origin: (3,) lower corner of voxel (0, 0, 0), metres; voxel_size: voxel edge, metres;
    shape: (nx, ny, nz). Voxel (i, j, k) spans origin + [i, i+1) * voxel_size on each axis."""

    origin: np.ndarray
    voxel_size: float
    shape: tuple[int, int, int]

    @classmethod
    def over_box(cls, lower, upper, voxel_size: float = 0.01) -> VoxelGrid:
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        shape = tuple(int(n) for n in np.ceil((upper - lower) / voxel_size - 1e-9))
        return cls(lower, float(voxel_size), shape)  # type: ignore[arg-type]

    @property
    def upper(self) -> np.ndarray:
        return self.origin + np.asarray(self.shape) * self.voxel_size

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """points: (N, 3) metres -> (N, 3) int64 voxel indices (may lie outside the grid)."""
        return np.floor((points - self.origin) / self.voxel_size).astype(np.int64)

    def inside(self, index: np.ndarray) -> np.ndarray:
        """index: (N, 3) int -> (N,) bool, inside the grid."""
        return np.all((index >= 0) & (index < np.asarray(self.shape)), axis=1)

    def centers(self, index: np.ndarray) -> np.ndarray:
        """index: (N, 3) int -> (N, 3) float64 voxel centres, metres."""
        return self.origin + (np.asarray(index, dtype=np.float64) + 0.5) * self.voxel_size

    def all_centers(self) -> np.ndarray:
        """(nx, ny, nz, 3) float64 centres of every voxel."""
        axes = [self.origin[a] + (np.arange(n) + 0.5) * self.voxel_size
                for a, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
