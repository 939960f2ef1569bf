"""What an action disturbed: the table columns its hand and its object swept, widened.

Memory that keeps seen-free space free is wrong where the robot has just pushed, dragged or
knocked things it could not see (the ball rolls behind a box into space remembered empty).
`disturbed_columns` marks, in the grid's (nx, ny) table plane, the footprint of the acted-on
object moved along its predicted motion, and the hand's stroke (a push's line, a slide's
drag), widened by `widen` metres (the target's radius: a ball touched there may now lie
anywhere within it); the geometry is `mapping.sweep`'s. `VolumetricMemory.update` forgets the
remembered free space in those columns that the next frame does not see again.
"""

from __future__ import annotations

import numpy as np

from ..mapping.grid import VoxelGrid
from ..mapping.sweep import swept_columns
from ..types import Action


def disturbed_columns(grid: VoxelGrid, action: Action, object_voxels: np.ndarray | None,
                      widen: float) -> np.ndarray:
    """(nx, ny) bool: the columns the action disturbed (module docstring). object_voxels:
    (M, 3) int64 indices of the acted-on object in the belief it was planned on."""
    return swept_columns(grid, action.primitive, action.parameters, action.predicted_motion,
                         object_voxels, widen)
