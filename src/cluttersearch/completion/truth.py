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
        shows = _most_shown(segmentation.labels, truth)
        for label in list(belief.object_voxels):
            source = shows.get(label)
            if source is None or source not in points:
                continue
            index = grid.index_of(points[source])
            index = index[grid.inside(index)]
            index = np.column_stack(np.unravel_index(  # distinct voxels, in row order
                np.unique(np.ravel_multi_index(tuple(index.T), grid.shape)), grid.shape))
            t = tuple(index.T)
            index = index[~free[t] & (belief.labels[t] == 0)]  # the object's own are in
            t = tuple(index.T)
            belief.labels[t] = label
            belief.completed[t] = True
            belief.object_voxels[label] = np.vstack([belief.object_voxels[label], index])
            added[label] = len(index)
        self.timings = {"truth": time.perf_counter() - started}
        return added


def _most_shown(labels: np.ndarray, truth: np.ndarray) -> dict[int, int]:
    """Segment label -> the simulated object (truth label > 0) most of its pixels show, the
    lowest on a tie; labels (H, W) int, truth (H, W) int; segments showing none left out."""
    both = (labels > 0) & (truth > 0)
    seg, obj = labels[both].astype(np.int64), truth[both].astype(np.int64)
    if len(seg) == 0:
        return {}
    width = int(obj.max()) + 1
    counts = np.bincount(seg * width + obj, minlength=(int(seg.max()) + 1) * width)
    counts = counts.reshape(-1, width)
    return {int(k): int(counts[k].argmax()) for k in np.flatnonzero(counts.sum(axis=1))}
