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
from .grid import grid_for_bounds
from .infer import OnnxCompleter, enforce_constraints
from .kernels import gather_free, slot_bounds, slot_occupancy, write_completed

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
        candidates = np.array(list(belief.object_voxels), np.int64)
        if len(candidates) == 0 or len(pixel_labels) == 0:
            return {}
        lut = np.full(max(int(pixel_labels.max()), int(candidates.max())) + 1, -1, np.int64)
        lut[candidates] = np.arange(len(candidates))
        slot = lut[pixel_labels]  # each point's index into candidates, -1 for none
        counts, lo, hi = slot_bounds(points, slot, len(candidates))
        chosen = np.flatnonzero(counts >= MIN_POINTS)
        if len(chosen) == 0:
            return {}
        labels = [int(candidates[c]) for c in chosen]
        grids = [grid_for_bounds(lo[c], hi[c], belief.camera_position, self.n) for c in chosen]
        batch_of_slot = np.full(len(candidates), -1, np.int64)
        batch_of_slot[chosen] = np.arange(len(chosen))
        # a grid's voxel centres are separable: belief index per axis, (B, n) for x, y and z
        origins = np.array([grid.origin for grid in grids])  # (B, 3)
        pitches = np.array([grid.pitch for grid in grids])  # (B,)
        partial = slot_occupancy(points, np.where(slot >= 0, batch_of_slot[slot], -1),
                                 origins, pitches, self.n)
        axis = (np.arange(self.n) + 0.5)[None, :, None] * pitches[:, None, None]
        centres = origins[:, None, :] + axis  # (B, n, 3): centre coordinate of index i per axis
        index = np.floor((centres - g.origin) / g.resolution).astype(np.int64)
        shape = np.asarray(g.shape, np.int64)
        axis_inside = (index >= 0) & (index < shape)  # (B, n, 3)
        np.clip(index, 0, shape - 1, out=index)
        below_table = centres[:, :, 2] < self.table_z  # (B, n) per z index
        free, in_free = gather_free(belief.free, index, axis_inside, below_table, partial)
        network_started = time.perf_counter()
        completed = self.network.complete(partial, free)
        network_done = time.perf_counter()
        # never in known free space; another segment's voxel stays theirs; the object's own
        # voxels carry its label already (see mapping.belief.integrate)
        new, counts = write_completed(completed & ~in_free, index, axis_inside, shape,
                                      np.array(labels, np.int32), belief.labels.reshape(-1),
                                      belief.completed.reshape(-1))
        added, start = {}, 0
        for label, count in zip(labels, counts, strict=True):
            voxels = np.column_stack(np.unravel_index(new[start:start + count], g.shape))
            belief.object_voxels[label] = np.vstack([belief.object_voxels[label], voxels])
            added[label] = int(count)
            start += count
        self.timings = {"grids": network_started - started,
                        "network": network_done - network_started,
                        "write": time.perf_counter() - network_done}
        return added


__all__ = ["BeliefCompleter", "DEFAULT_MODEL", "enforce_constraints"]
