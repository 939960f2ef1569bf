"""Shape completion inside the agent: the belief's objects completed by the network.

For every object segment: its depth points (as in synthesis: the visible surface) give the
partial grid, in the grid of `grid_for_partial`; the belief's free voxels, and everything
below the table top, sampled at the grid's voxel centres, give the free grid. All objects of a
frame run through the network in one batch (onnxruntime, no PyTorch). The completed voxels go
back into the belief at its resolution, with the paper's constraints: every observed voxel stays
occupied and no completed voxel lies in known free space. They join the object's voxels (so
collision checks and grasps use them), and the agent removes them from the shadow set, as the
authors' code does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mapping.belief import Belief
from ..sensing.camera import backproject
from ..types import Observation, Segmentation
from . import WEIGHTS_DIR
from .grid import grid_for_partial
from .infer import OnnxCompleter, enforce_constraints

DEFAULT_MODEL = WEIGHTS_DIR / "c_free_occluded.onnx"
MIN_POINTS = 20


class BeliefCompleter:
    def __init__(self, model_path: str | Path = DEFAULT_MODEL, table_z: float = 0.0):
        self.network = OnnxCompleter(model_path)
        self.n = self.network.resolution
        self.table_z = table_z

    def complete(self, belief: Belief, observation: Observation, segmentation: Segmentation
                 ) -> dict[int, int]:
        """Complete every object of the belief in place; returns label -> added voxels."""
        g = belief.grid
        points = backproject(observation.depth, observation.K, observation.world_from_camera)
        valid = np.isfinite(observation.depth) & (observation.depth > 0)
        pixel_labels = segmentation.labels[valid]
        labels, centre_sets, partials, frees = [], [], [], []
        free_belief = belief.free
        for label in belief.object_voxels:
            pts = points[pixel_labels == label]
            if len(pts) < MIN_POINTS:
                continue
            grid = grid_for_partial(pts, belief.camera_position, self.n)
            centres = grid.centers().reshape(-1, 3)
            idx = g.index_of(centres)
            inside = g.inside(idx)
            free = np.zeros(len(centres), bool)
            i = idx[inside]
            free[inside] = free_belief[i[:, 0], i[:, 1], i[:, 2]]
            free |= centres[:, 2] < self.table_z
            labels.append(label)
            centre_sets.append(centres)
            partials.append(grid.occupancy(pts))
            frees.append(free.reshape((self.n,) * 3))
        if not labels:
            return {}
        partial = np.array(partials)
        free = np.array(frees) & ~partial
        completed = self.network.complete(partial, free)
        added = {}
        for label, centres_all, grid_completed in zip(labels, centre_sets, completed,
                                                      strict=True):
            centres = centres_all[grid_completed.ravel()]
            idx = g.index_of(centres)
            idx = idx[g.inside(idx)]
            idx = idx[~free_belief[idx[:, 0], idx[:, 1], idx[:, 2]]]  # never in known free
            own = belief.object_voxels[label]
            flat = np.unique(np.ravel_multi_index(np.vstack([own, idx]).T, g.shape))
            merged = np.column_stack(np.unravel_index(flat, g.shape))
            # a voxel another segment holds stays theirs
            other = belief.labels[merged[:, 0], merged[:, 1], merged[:, 2]]
            merged = merged[(other == 0) | (other == label)]
            new = merged[belief.labels[merged[:, 0], merged[:, 1], merged[:, 2]] == 0]
            belief.labels[new[:, 0], new[:, 1], new[:, 2]] = label
            belief.completed[new[:, 0], new[:, 1], new[:, 2]] = True
            belief.object_voxels[label] = merged
            added[label] = len(new)
        return added


__all__ = ["BeliefCompleter", "DEFAULT_MODEL", "enforce_constraints"]
