"""The belief's two layers as small typed interfaces: space and objects.

*Space* (`SpaceLayer`) is what the sensor, and memory across frames, know of each voxel, with
no object in it: observed or not, sensed occupied or free, and the occupied voxels memory keeps
that this frame did not confirm (`remembered`). Shadows, the information term and the
completion network's free-space input read it.

*Objects* (`ObjectLayer`) are this frame's segments: each one's voxels (sensed, and those
completion adds, some of them doubtful), the labels grid and the target's label. Selection,
grasps, pushes, blockers, collisions and the target read it.

`BeliefLayers` is both, with the two views that combine them: `occupied` (sensed or completed)
and `free` (sensed free where completion adds nothing). `mapping.belief.Belief` implements it
(one object holding both layers, as the mapping and memory build them); `LayeredBelief` makes
one from a space layer and an object layer kept apart, so that a test, or a caller with a
belief of its own, can hand either layer in by hand. The planner, the shadows and the object
selector take these interfaces, not `Belief`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .grid import VoxelGrid


@runtime_checkable
class SpaceLayer(Protocol):
    """grid: the voxel grid (workspace frame, metres); observed: (nx, ny, nz) bool, ever
    measured; remembered: (nx, ny, nz) bool, occupied voxels memory keeps unconfirmed by this
    frame (all False without memory); camera_position: (3,) metres, world frame, of the latest
    frame."""

    grid: VoxelGrid
    observed: np.ndarray
    remembered: np.ndarray
    camera_position: np.ndarray

    @property
    def sensed_occupied(self) -> np.ndarray:
        """(nx, ny, nz) bool: occupied by the sensor model (and memory)."""
        ...

    @property
    def sensed_free(self) -> np.ndarray:
        """(nx, ny, nz) bool: observed and not occupied by the sensor model."""
        ...

    @property
    def unknown(self) -> np.ndarray:
        """(nx, ny, nz) bool: never observed."""
        ...


@runtime_checkable
class ObjectLayer(Protocol):
    """grid: the voxel grid; labels: (nx, ny, nz) int32, the segment label of each object
    voxel (0 none); object_voxels: label -> (M, 3) int64 voxel indices; target_label: 0 when
    this frame shows no target; completed: (nx, ny, nz) bool, voxels completion adds to an
    object; doubtful: (nx, ny, nz) bool, completed voxels the completer is not sure of."""

    grid: VoxelGrid
    labels: np.ndarray
    object_voxels: dict[int, np.ndarray]
    target_label: int
    completed: np.ndarray
    doubtful: np.ndarray

    def object_centroid(self, label: int) -> np.ndarray:
        """(3,) metres: the mean of the object's voxel centres."""
        ...


@runtime_checkable
class BeliefLayers(SpaceLayer, ObjectLayer, Protocol):
    """Both layers, and the views that combine them."""

    @property
    def occupied(self) -> np.ndarray:
        """(nx, ny, nz) bool: sensed occupied, or completed."""
        ...

    @property
    def free(self) -> np.ndarray:
        """(nx, ny, nz) bool: sensed free and not completed."""
        ...


@dataclass(frozen=True)
class LayeredBelief:
    """A BeliefLayers made of a space layer and an object layer kept apart (both on the same
    grid). Reads go to the layer that holds the field; arrays are the layers' own, not
    copies."""

    space: SpaceLayer
    objects: ObjectLayer

    def __post_init__(self) -> None:
        a, b = self.space.grid, self.objects.grid
        if a.shape != b.shape or a.voxel_size != b.voxel_size or not np.allclose(a.origin,
                                                                                 b.origin):
            raise ValueError(f"the layers' grids differ: space {a.shape} at {a.voxel_size} m "
                             f"from {a.origin}, objects {b.shape} at {b.voxel_size} m from "
                             f"{b.origin}")

    grid = property(lambda self: self.space.grid)
    observed = property(lambda self: self.space.observed)
    remembered = property(lambda self: self.space.remembered)
    camera_position = property(lambda self: self.space.camera_position)
    sensed_occupied = property(lambda self: self.space.sensed_occupied)
    sensed_free = property(lambda self: self.space.sensed_free)
    unknown = property(lambda self: self.space.unknown)
    labels = property(lambda self: self.objects.labels)
    object_voxels = property(lambda self: self.objects.object_voxels)
    target_label = property(lambda self: self.objects.target_label)
    completed = property(lambda self: self.objects.completed)
    doubtful = property(lambda self: self.objects.doubtful)

    def object_centroid(self, label: int) -> np.ndarray:
        return self.objects.object_centroid(label)

    @property
    def occupied(self) -> np.ndarray:
        return self.space.sensed_occupied | self.objects.completed

    @property
    def free(self) -> np.ndarray:
        return self.space.sensed_free & ~self.objects.completed
