"""Object selection (paper Algorithm 1, SelectObject).

Sample a shadow voxel uniformly (skipping those below MIN_SHADOW_Z, as the authors' code does)
and return the segment that occludes it. When the target is visible but its grasps are
blocked, with probability tau_greedy choose one of the blocking objects instead, with
probability proportional to the number of gripper poses it blocks plus the number of target
voxels it hides. Objects in `excluded` (those the planner found no feasible action for in this
step) are never chosen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mapping.layers import ObjectLayer
from ..mapping.shadows import Shadows

MIN_SHADOW_Z = 0.05  # metres


@dataclass
class ObjectSelector:
    belief: ObjectLayer
    shadows: Shadows
    tau_greedy: float = 0.9
    blockers: dict[int, float] | None = None  # label -> weight, when the target is blocked
    excluded: frozenset[int] = frozenset()  # objects already found without a feasible action

    def __post_init__(self) -> None:
        centres_z = self.belief.grid.centers(self.shadows.voxels)[:, 2] if len(
            self.shadows.voxels) else np.zeros(0)
        allowed = [k for k in self.belief.object_voxels
                   if k != self.belief.target_label and k not in self.excluded]
        keep = (centres_z >= MIN_SHADOW_Z) & np.isin(self.shadows.occluders, allowed)
        self._occluders = self.shadows.occluders[keep]
        self._points = (self.belief.grid.centers(self.shadows.voxels[keep]) if np.any(keep)
                        else np.zeros((0, 3)))
        self._objects = allowed
        self.last_point: np.ndarray | None = None
        """(3,) metres: the shadow voxel centre behind the last selection (None when it was
        not drawn from the shadows)."""

    @property
    def has_shadow(self) -> bool:
        return len(self._occluders) > 0

    def select(self, rng: np.random.Generator) -> int | None:
        """A segment label to manipulate, or None when the belief holds no movable object."""
        self.last_point = None
        if self.blockers and rng.random() < self.tau_greedy:
            labels = np.array(list(self.blockers))
            weights = np.array([self.blockers[k] for k in labels], dtype=np.float64)
            return int(rng.choice(labels, p=weights / weights.sum()))
        if len(self._occluders):
            k = int(rng.integers(len(self._occluders)))
            self.last_point = self._points[k]
            return int(self._occluders[k])
        if self._objects:  # nothing casts a shadow: any object
            return int(self._objects[rng.integers(len(self._objects))])
        return None
