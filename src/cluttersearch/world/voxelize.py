"""Ground-truth solid voxelisation of a posed mesh on a voxel grid.

A voxel is occupied when its centre lies inside the closed mesh (trimesh's ray-parity
`contains`). Used by the tests and, later, by the oracle agent and completion datasets.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..mapping.grid import VoxelGrid


def voxelize_solid(mesh: trimesh.Trimesh, world_from_mesh: np.ndarray, grid: VoxelGrid
                   ) -> np.ndarray:
    """(M, 3) int64 indices of the grid voxels whose centres lie inside the posed mesh.

    mesh: closed triangle mesh, metres, its own frame; world_from_mesh: (4, 4) pose."""
    posed = mesh.copy()
    posed.apply_transform(world_from_mesh)
    lo = np.maximum(grid.index_of(posed.bounds[:1])[0], 0)
    hi = np.minimum(grid.index_of(posed.bounds[1:])[0] + 1, np.asarray(grid.shape) - 1)
    if np.any(hi < lo):
        return np.zeros((0, 3), np.int64)
    axes = [np.arange(lo[a], hi[a] + 1) for a in range(3)]
    index = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = posed.contains(grid.centers(index))
    return index[inside]
