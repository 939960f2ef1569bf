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

import time
from pathlib import Path

import numpy as np

from ..mapping.belief import Belief
from ..sensing.camera import backproject, valid_depth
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
        self.timings: dict[str, float] = {}
        """seconds of the latest call: grids (build the inputs), network, write (belief)."""

    def complete(self, belief: Belief, observation: Observation, segmentation: Segmentation
                 ) -> dict[int, int]:
        """Complete every object of the belief in place; returns label -> added voxels."""
        started = time.perf_counter()
        g = belief.grid
        on_object = segmentation.labels > 0
        points = backproject(observation.depth, observation.K, observation.world_from_camera,
                             mask=on_object)
        pixel_labels = segmentation.labels[on_object & valid_depth(observation.depth)]
        order = np.argsort(pixel_labels, kind="stable")
        present, starts, counts = np.unique(pixel_labels[order], return_index=True,
                                            return_counts=True)
        points_of = {int(label): points[order[a:a + c]]
                     for label, a, c in zip(present, starts, counts, strict=True)}
        labels, grids = [], []
        for label in belief.object_voxels:
            pts = points_of.get(int(label))
            if pts is None or len(pts) < MIN_POINTS:
                continue
            labels.append(label)
            grids.append(grid_for_partial(pts, belief.camera_position, self.n))
        if not labels:
            return {}
        partial = np.array([grid.occupancy(points_of[int(label)])
                            for label, grid in zip(labels, grids, strict=True)])
        # a grid's voxel centres are separable: belief index per axis, (B, n) for x, y and z
        origins = np.array([grid.origin for grid in grids])  # (B, 3)
        pitches = np.array([grid.pitch for grid in grids])  # (B,)
        axis = (np.arange(self.n) + 0.5)[None, :, None] * pitches[:, None, None]
        centres = origins[:, None, :] + axis  # (B, n, 3): centre coordinate of index i per axis
        index = np.floor((centres - g.origin) / g.resolution).astype(np.int64)
        shape = np.asarray(g.shape)
        axis_inside = (index >= 0) & (index < shape)  # (B, n, 3)
        np.clip(index, 0, shape - 1, out=index)
        ix, iy, iz = (index[:, :, a] for a in range(3))
        inside = (axis_inside[:, :, None, None, 0] & axis_inside[:, None, :, None, 1]
                  & axis_inside[:, None, None, :, 2])  # (B, n, n, n)
        free_belief = belief.free
        in_free = free_belief[ix[:, :, None, None], iy[:, None, :, None], iz[:, None, None, :]]
        in_free &= inside
        below_table = (centres[:, :, 2] < self.table_z)[:, None, None, :]
        free = (in_free | below_table) & ~partial
        network_started = time.perf_counter()
        completed = self.network.complete(partial, free)
        network_done = time.perf_counter()
        keep = completed & inside & ~in_free  # never in known free space
        added = {}
        labels_flat = belief.labels.reshape(-1)  # views: writes go into the belief
        completed_flat = belief.completed.reshape(-1)
        for b, label in enumerate(labels):
            i, j, k = np.nonzero(keep[b])
            flat = np.unique((ix[b, i] * shape[1] + iy[b, j]) * shape[2] + iz[b, k])
            # another segment's voxel stays theirs; the object's own voxels carry its label
            # already (see mapping.belief.integrate)
            new = flat[labels_flat[flat] == 0]
            labels_flat[new] = label
            completed_flat[new] = True
            belief.object_voxels[label] = np.vstack(
                [belief.object_voxels[label], np.column_stack(np.unravel_index(new, g.shape))])
            added[label] = len(new)
        self.timings = {"grids": network_started - started,
                        "network": network_done - network_started,
                        "write": time.perf_counter() - network_done}
        return added


__all__ = ["BeliefCompleter", "DEFAULT_MODEL", "enforce_constraints"]
