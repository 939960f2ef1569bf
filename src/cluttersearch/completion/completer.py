"""Shape completion inside the agent: the belief's objects completed by the network.

For every object segment: its depth points (as in synthesis: the visible surface) give the
partial grid, in the grid of `grid_for_partial`; the belief's free voxels, and everything
below the table top, sampled at the grid's voxel centres, give the free grid. All objects of a
frame run through the network in one batch (onnxruntime, no PyTorch). The completed voxels go
back into the belief at its voxel size, with the paper's constraints: every observed voxel stays
occupied and no completed voxel lies in known free space. They join the object's voxels (so
collision checks and grasps use them), and the agent removes them from the shadow set, as the
authors' code does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..mapping.belief import Belief
from ..sensing.camera import backproject, valid_depth
from ..types import Observation, Segmentation
from . import AGENT_MODEL
from .grid import ObjectGrid, grid_for_bounds
from .infer import AGENT_THRESHOLD, OnnxCompleter, enforce_constraints
from .kernels import gather_free, slot_bounds, slot_occupancy, write_completed

DEFAULT_MODEL = AGENT_MODEL
MIN_POINTS = 20


@dataclass
class ObjectInputs:
    """The network inputs of a frame's objects. labels: (B,) segment labels; grids: their
    ObjectGrids; partial, free: (B, n, n, n) bool network inputs; in_free: (B, n, n, n) bool,
    known free in the belief (free also holds everything below the table); index (B, n, 3)
    int64 and axis_inside (B, n, 3) bool: belief voxel of each grid index per axis (see
    completion.kernels)."""

    labels: list[int]
    grids: list[ObjectGrid]
    partial: np.ndarray
    free: np.ndarray
    in_free: np.ndarray
    index: np.ndarray
    axis_inside: np.ndarray


def object_inputs(belief: Belief, observation: Observation, segmentation: Segmentation,
                  n: int, table_z: float = 0.0, free: np.ndarray | None = None
                  ) -> ObjectInputs | None:
    """Each belief object's grid, with its depth points as partial and the free voxels
    (free: (nx, ny, nz) bool, default belief.free) plus everything below table_z (metres) as
    free; objects with fewer than MIN_POINTS points are left out. None when none qualifies."""
    g = belief.grid
    on_object = segmentation.labels > 0
    points = backproject(observation.depth, observation.K, observation.world_from_camera,
                         mask=on_object)
    pixel_labels = segmentation.labels[on_object & valid_depth(observation.depth)]
    candidates = np.array(list(belief.object_voxels), np.int64)
    if len(candidates) == 0 or len(pixel_labels) == 0:
        return None
    lut = np.full(max(int(pixel_labels.max()), int(candidates.max())) + 1, -1, np.int64)
    lut[candidates] = np.arange(len(candidates))
    slot = lut[pixel_labels]  # each point's index into candidates, -1 for none
    counts, lo, hi = slot_bounds(points, slot, len(candidates))
    chosen = np.flatnonzero(counts >= MIN_POINTS)
    if len(chosen) == 0:
        return None
    labels = [int(candidates[c]) for c in chosen]
    grids = [grid_for_bounds(lo[c], hi[c], belief.camera_position, n) for c in chosen]
    batch_of_slot = np.full(len(candidates), -1, np.int64)
    batch_of_slot[chosen] = np.arange(len(chosen))
    origins = np.array([grid.origin for grid in grids])  # (B, 3)
    pitches = np.array([grid.pitch for grid in grids])  # (B,)
    partial = slot_occupancy(points, np.where(slot >= 0, batch_of_slot[slot], -1),
                             origins, pitches, n)
    # a grid's voxel centres are separable: belief index per axis, (B, n) for x, y and z
    axis = (np.arange(n) + 0.5)[None, :, None] * pitches[:, None, None]
    centres = origins[:, None, :] + axis  # (B, n, 3): centre coordinate of index i per axis
    index = np.floor((centres - g.origin) / g.voxel_size).astype(np.int64)
    shape = np.asarray(g.shape, np.int64)
    axis_inside = (index >= 0) & (index < shape)  # (B, n, 3)
    np.clip(index, 0, shape - 1, out=index)
    below_table = centres[:, :, 2] < table_z  # (B, n) per z index
    free_mask = belief.free if free is None else free
    free, in_free = gather_free(free_mask, index, axis_inside, below_table, partial)
    return ObjectInputs(labels, grids, partial, free, in_free, index, axis_inside)


def within_depth(completed: np.ndarray, partial: np.ndarray, pitches: list[float],
                 max_depth: float) -> np.ndarray:
    """completed, partial: (B, n, n, n) bool object grids; pitches: (B,) metres per grid
    voxel -> (B, n, n, n) bool, the completed voxels whose centre lies within max_depth
    metres of one of the same grid's partial (seen) voxels; a grid without one keeps none."""
    out = np.zeros_like(completed)
    for b, pitch in enumerate(pitches):
        if partial[b].any():
            depth = ndimage.distance_transform_edt(~partial[b]) * pitch
            out[b] = completed[b] & (depth <= max_depth)
    return out


class BeliefCompleter:
    def __init__(self, model_path: str | Path = DEFAULT_MODEL, table_z: float = 0.0,
                 threshold: float = AGENT_THRESHOLD, obstacle_threshold: float | None = None,
                 max_depth: float | None = None):
        """obstacle_threshold: on the network output, below which a completed voxel is
        doubtful (Belief.doubtful; AgentConfig.completion_obstacle_threshold); None: never.
        max_depth: metres; completed voxels farther than it from every seen voxel of their
        object are left out (AgentConfig.completion_max_depth); None: none is."""
        if obstacle_threshold is not None and not threshold <= obstacle_threshold <= 1.0:
            raise ValueError(f"completion obstacle threshold {obstacle_threshold!r}: expected "
                             f"one in [{threshold}, 1] (the completion threshold to 1)")
        if max_depth is not None and not max_depth > 0:
            raise ValueError(f"completion max depth {max_depth!r}: expected metres above 0")
        self.network = OnnxCompleter(model_path)
        self.threshold = threshold  # on the network output (see infer.calibrated_threshold)
        self.obstacle_threshold = obstacle_threshold
        self.max_depth = max_depth
        self.n = self.network.side
        self.table_z = table_z
        self.timings: dict[str, float] = {}
        """seconds of the latest call: grids (build the inputs), network, write (belief)."""

    def complete(self, belief: Belief, observation: Observation, segmentation: Segmentation,
                 free: np.ndarray | None = None) -> dict[int, int]:
        """Complete every object of the belief in place; returns label -> added voxels.
        free: (nx, ny, nz) bool, the free space the network sees and may not fill (default
        belief.free; the memory agents pass this frame's free space, so that completion can
        override remembered free space)."""
        started = time.perf_counter()
        inputs = object_inputs(belief, observation, segmentation, self.n, self.table_z, free)
        if inputs is None:
            return {}
        network_started = time.perf_counter()
        sure = None
        if self.obstacle_threshold is None:
            completed = self.network.complete(inputs.partial, inputs.free, self.threshold)
        else:
            probabilities = self.network.probabilities(inputs.partial, inputs.free)
            completed = enforce_constraints(probabilities >= self.threshold, inputs.partial,
                                            inputs.free)
        if self.max_depth is not None:
            completed = within_depth(completed, inputs.partial,
                                     [grid.pitch for grid in inputs.grids], self.max_depth)
        if self.obstacle_threshold is not None:
            sure = completed & (probabilities >= self.obstacle_threshold)
        network_done = time.perf_counter()
        # never in known free space; another segment's voxel stays theirs; the object's own
        # voxels carry its label already (see mapping.belief.integrate)
        g = belief.grid
        new, counts = write_completed(completed & ~inputs.in_free, inputs.index,
                                      inputs.axis_inside, np.asarray(g.shape, np.int64),
                                      np.array(inputs.labels, np.int32),
                                      belief.labels.reshape(-1), belief.completed.reshape(-1))
        added, start = {}, 0
        for label, count in zip(inputs.labels, counts, strict=True):
            voxels = np.column_stack(np.unravel_index(new[start:start + count], g.shape))
            belief.object_voxels[label] = np.vstack([belief.object_voxels[label], voxels])
            added[label] = int(count)
            start += count
        if sure is not None and len(new):
            confident = belief_flat_indices(sure & ~inputs.in_free, inputs.index,
                                            inputs.axis_inside, g.shape)
            belief.doubtful.reshape(-1)[new[~np.isin(new, confident)]] = True
        self.timings = {"grids": network_started - started,
                        "network": network_done - network_started,
                        "write": time.perf_counter() - network_done}
        return added


def belief_flat_indices(mask: np.ndarray, index: np.ndarray, axis_inside: np.ndarray,
                        shape: tuple[int, int, int]) -> np.ndarray:
    """(M,) int64 flat indices of the belief voxels that hold a True voxel of the object grids
    mask (B, n, n, n) bool (index, axis_inside: ObjectInputs'), those outside dropped."""
    b, i, j, k = np.nonzero(mask)
    inside = axis_inside[b, i, 0] & axis_inside[b, j, 1] & axis_inside[b, k, 2]
    b, i, j, k = b[inside], i[inside], j[inside], k[inside]
    return np.ravel_multi_index((index[b, i, 0], index[b, j, 1], index[b, k, 2]), shape)


__all__ = ["BeliefCompleter", "DEFAULT_MODEL", "ObjectInputs", "belief_flat_indices",
           "enforce_constraints", "object_inputs"]
