"""The `oracle-shape` reference's completer: each segment's true geometry in place of the
network's completion (the most that better shape completion could give).

A belief object's true shape is that of the simulated object most of its pixels show
(Observation.ground_truth_labels, the simulator's truth); its voxels are the grid voxels of
the points inside that shape (Observation.ground_truth_object_points). They are written with
the network's rules: never into this frame's known free space, never over another object's
voxel. Labelled as using the simulator's truth wherever it appears.
"""

from __future__ import annotations

import time

import numpy as np

from ..mapping.belief import Belief
from ..types import Observation, Segmentation


class TruthCompleter:
    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    def complete(self, belief: Belief, observation: Observation, segmentation: Segmentation,
                 free: np.ndarray | None = None) -> dict[int, int]:
        """Complete every object the frame shows (in place); returns label -> voxels added.
        free: (nx, ny, nz) bool space completion may not fill (default belief.free)."""
        started = time.perf_counter()
        truth, points = observation.ground_truth_labels, observation.ground_truth_object_points
        if truth is None or points is None:
            raise ValueError("the oracle-shape reference needs the simulator's object shapes "
                             "(Observation.ground_truth_labels and ground_truth_object_points);"
                             " a real robot has none")
        grid = belief.grid
        free = belief.free if free is None else free
        added = {}
        for label in list(belief.object_voxels):
            shown = truth[(segmentation.labels == label) & (truth > 0)]
            if len(shown) == 0:
                continue
            source = int(np.bincount(shown).argmax())
            if source not in points:
                continue
            index = np.unique(grid.index_of(points[source]), axis=0)
            index = index[grid.inside(index)]
            t = tuple(index.T)
            index = index[~free[t] & (belief.labels[t] == 0)]  # the object's own are in
            t = tuple(index.T)
            belief.labels[t] = label
            belief.completed[t] = True
            belief.object_voxels[label] = np.vstack([belief.object_voxels[label], index])
            added[label] = len(index)
        self.timings = {"truth": time.perf_counter() - started}
        return added
