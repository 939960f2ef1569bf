"""Compiled (numba) kernels of the run-time completer: gathering the belief into the objects'
grids and writing the completed voxels back. The slow, obviously-correct numpy references live
in tests/completion/test_kernels.py.

A grid's voxel centres are separable, so each object's grid maps to belief voxels through one
belief index per grid index and axis: `index` (B, n, 3) int64 (clipped into the belief) with
`axis_inside` (B, n, 3) bool (the centre lies inside the belief along that axis).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def gather_free(belief_free, index, axis_inside, below_table, partial):
    """The network's free input and the known-free mask of every object's grid.

    belief_free: (X, Y, Z) bool; below_table: (B, n) bool per z index; partial: (B, n, n, n)
    bool. Returns (free, in_free), (B, n, n, n) bool each: in_free = inside the belief and
    known free there; free = (in_free or below the table) and not partial.
    """
    batch, n = index.shape[0], index.shape[1]
    free = np.zeros((batch, n, n, n), np.bool_)
    in_free = np.zeros((batch, n, n, n), np.bool_)
    for b in range(batch):
        for i in range(n):
            if not axis_inside[b, i, 0]:
                for j in range(n):
                    for k in range(n):
                        free[b, i, j, k] = below_table[b, k] and not partial[b, i, j, k]
                continue
            bi = index[b, i, 0]
            for j in range(n):
                bj = index[b, j, 1]
                inside_ij = axis_inside[b, j, 1]
                for k in range(n):
                    known = inside_ij and axis_inside[b, k, 2] and belief_free[bi, bj,
                                                                               index[b, k, 2]]
                    in_free[b, i, j, k] = known
                    free[b, i, j, k] = (known or below_table[b, k]) and not partial[b, i, j, k]
    return free, in_free


@numba.njit(cache=True)
def write_completed(keep, index, axis_inside, shape, object_labels, labels_flat,
                    completed_flat):
    """Write completed voxels into the belief's flat label and completed arrays, in place.

    keep: (B, n, n, n) bool, completed voxels not known free (those outside the belief are
    dropped here); shape: (3,) int64 belief shape; object_labels: (B,) int32 label of each
    grid's object.
    A voxel that carries a label already (the object's own, another segment's, or an earlier
    grid's of this call) stays as it is. Returns (new, counts): (M,) int64 flat indices of
    the newly labelled voxels, grouped by object in grid order and ascending within an object,
    and (B,) int64 how many belong to each.
    """
    batch, n = keep.shape[0], keep.shape[1]
    new = np.empty(int(keep.sum()), np.int64)
    counts = np.zeros(batch, np.int64)
    m = 0
    for b in range(batch):
        first = m
        label = object_labels[b]
        for i in range(n):
            if not axis_inside[b, i, 0]:
                continue
            fi = index[b, i, 0] * shape[1]
            for j in range(n):
                if not axis_inside[b, j, 1]:
                    continue
                fij = (fi + index[b, j, 1]) * shape[2]
                for k in range(n):
                    if keep[b, i, j, k] and axis_inside[b, k, 2]:
                        flat = fij + index[b, k, 2]
                        if labels_flat[flat] == 0:
                            labels_flat[flat] = label
                            completed_flat[flat] = True
                            new[m] = flat
                            m += 1
                            counts[b] += 1
        # grid indices sharing a belief voxel revisit it, so the walk is not sorted
        new[first:m] = np.sort(new[first:m])
    return new[:m], counts


@numba.njit(cache=True)
def slot_bounds(points, slot, slots):
    """Per-object point counts and bounds. points: (N, 3) float64 metres; slot: (N,) int64,
    each point's object (-1: none), in [0, slots). Returns counts (slots,) int64 and lo, hi
    (slots, 3) float64 (inf / -inf for an object without points)."""
    counts = np.zeros(slots, np.int64)
    lo = np.full((slots, 3), np.inf)
    hi = np.full((slots, 3), -np.inf)
    for p in range(points.shape[0]):
        s = slot[p]
        if s < 0:
            continue
        counts[s] += 1
        for a in range(3):
            v = points[p, a]
            if v < lo[s, a]:
                lo[s, a] = v
            if v > hi[s, a]:
                hi[s, a] = v
    return counts, lo, hi


@numba.njit(cache=True)
def slot_occupancy(points, slot, origins, pitches, n):
    """(B, n, n, n) bool: the voxels of grid b (origins (B, 3), pitches (B,), metres) holding
    at least one of the points ((N, 3) float64) whose slot ((N,) int64) is b; slot -1 or B
    and beyond: no grid."""
    batch = origins.shape[0]
    out = np.zeros((batch, n, n, n), np.bool_)
    for p in range(points.shape[0]):
        b = slot[p]
        if b < 0 or b >= batch:
            continue
        i = int(np.floor((points[p, 0] - origins[b, 0]) / pitches[b]))
        j = int(np.floor((points[p, 1] - origins[b, 1]) / pitches[b]))
        k = int(np.floor((points[p, 2] - origins[b, 2]) / pitches[b]))
        if 0 <= i < n and 0 <= j < n and 0 <= k < n:
            out[b, i, j, k] = True
    return out
