"""Where the target could be: the hidden space in which a target of known size fits.

A shadow voxel is worth revealing only if the target could be there. The target (a ball of
known radius r, or, for another shape, the ball inscribed in its smallest side) stands on the
table; a place for it is a centre at height table_z + r whose *core* (a ball of radius
core * r about the centre) lies wholly in space the belief neither saw free nor holds
occupied (unobserved, not completed, inside the grid). The room is every voxel within r of
such a centre. A core smaller than the ball tolerates what the belief gets wrong at the
ball's edge: depth noise that carves a voxel or two, and completion that reaches a little
past an object's back into the space the ball takes.

This is where better geometry can pay: without completion an object's own body is hidden
space and room for the ball, with completion (or the true shapes) it is not, and memory's
remembered-free space removes more; the shadow the planner counts and samples from shrinks
to places that can hold the target.

Implemented with scipy's Euclidean distance transform, one per horizontal slice of the core
and one for the room: a core fits where the distance to the nearest blocked voxel, slice by
slice, exceeds the core's radius at that height.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .layers import BeliefLayers
from .shadows import Shadows


def room_radius(radius: float | None, extents: tuple[float, float, float]) -> float:
    """Metres: the ball whose room is sought, the target's radius or half its smallest side."""
    return float(radius) if radius else float(min(extents)) / 2


def target_room(belief: BeliefLayers, radius: float, core: float, table_z: float = 0.0
                ) -> np.ndarray:
    """(nx, ny, nz) bool: voxels within `radius` (metres) of a place where the target's core
    (radius * core, 0 < core <= 1) fits in unobserved, uncompleted space, the centre at
    table_z + radius (world frame, metres)."""
    grid = belief.grid
    res = grid.voxel_size
    open_space = ~belief.observed & ~belief.completed
    centre_z = table_z + radius
    kc = int(np.floor((centre_z - grid.origin[2]) / res))
    nx, ny, nz = grid.shape
    room = np.zeros(grid.shape, bool)
    if not 0 <= kc < nz:
        return room
    core_r = core * radius
    fits = np.ones((nx, ny), bool)
    z_of = grid.origin[2] + (np.arange(nz) + 0.5) * res
    for k in range(nz):
        dz = abs(z_of[k] - centre_z)
        if dz > core_r:
            continue
        disk = np.sqrt(core_r ** 2 - dz ** 2)
        # distance (metres) from each voxel centre to the nearest blocked voxel's centre,
        # the grid's border counting as blocked
        padded = np.pad(open_space[:, :, k], 1, constant_values=False)
        dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * res
        fits &= dist > disk
    if not fits.any():
        return room
    to_centre = ndimage.distance_transform_edt(~fits) * res  # 0 at a place that fits
    for k in range(nz):
        dz = abs(z_of[k] - centre_z)
        if dz <= radius:
            room[:, :, k] = to_centre <= np.sqrt(radius ** 2 - dz ** 2)
    return room


def in_room(shadows: Shadows, room: np.ndarray) -> Shadows:
    """The shadow voxels inside the room (room: (nx, ny, nz) bool); all of them when none
    is (no place fits the target: the belief is wrong somewhere, so nothing is ruled out)."""
    keep = room[tuple(shadows.voxels.T)] if len(shadows.voxels) else np.zeros(0, bool)
    if not keep.any():
        return shadows
    return Shadows(shadows.voxels[keep], shadows.occluders[keep])


def target_room_reference(belief: BeliefLayers, radius: float, core: float, table_z: float = 0.0
                          ) -> np.ndarray:
    """The same as `target_room`, by brute force (slow; for the tests): a column's centre
    fits when no blocked voxel centre, nor one of the ring of voxels just outside the grid's
    sides, lies within its core's disk at its height; the room is every voxel whose centre
    lies within `radius` of a centre that fits."""
    grid = belief.grid
    res = grid.voxel_size
    nx, ny, nz = grid.shape
    open_space = ~belief.observed & ~belief.completed
    centre_z = table_z + radius
    kc = int(np.floor((centre_z - grid.origin[2]) / res))
    room = np.zeros(grid.shape, bool)
    if not 0 <= kc < nz:
        return room
    padded = np.zeros((nx + 2, ny + 2, nz), bool)
    padded[1:-1, 1:-1] = open_space
    blocked = np.argwhere(~padded) - np.array([1, 1, 0])  # indices, the ring at -1 and n
    blocked_c = grid.origin + (blocked + 0.5) * res
    core_r = core * radius
    all_c = grid.all_centers().reshape(-1, 3)
    for i in range(nx):
        for j in range(ny):
            c = grid.origin[:2] + (np.array([i, j]) + 0.5) * res
            dz = np.abs(blocked_c[:, 2] - centre_z)
            d2 = np.sum((blocked_c[:, :2] - c) ** 2, axis=1)
            if np.any((dz <= core_r) & (d2 <= core_r ** 2 - dz ** 2)):
                continue
            d = np.sqrt(np.sum((all_c[:, :2] - c) ** 2, axis=1) + (all_c[:, 2] - centre_z) ** 2)
            room.reshape(-1)[d <= radius] = True
    return room
