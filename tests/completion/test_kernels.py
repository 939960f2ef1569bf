"""The completer's compiled kernels against slow, obviously-correct references."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.completion.kernels import gather_free, write_completed

BELIEF_SHAPE = (20, 24, 12)
N = 8


def _grids(rng, batch=4):
    """Per-axis belief indices of `batch` random grids, some partly outside the belief."""
    shape = np.array(BELIEF_SHAPE)
    origins = rng.uniform(-4, shape - 4, size=(batch, 3))
    pitches = rng.uniform(0.4, 1.6, size=batch)
    centres = origins[:, None, :] + (np.arange(N) + 0.5)[None, :, None] * pitches[:, None, None]
    index = np.floor(centres).astype(np.int64)
    axis_inside = (index >= 0) & (index < shape)
    return np.clip(index, 0, shape - 1), axis_inside, centres


def _voxel(index, b, i, j, k):
    return index[b, i, 0], index[b, j, 1], index[b, k, 2]


def _inside(axis_inside, b, i, j, k):
    return axis_inside[b, i, 0] and axis_inside[b, j, 1] and axis_inside[b, k, 2]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gather_free_matches_a_voxel_by_voxel_reference(seed):
    rng = np.random.default_rng(seed)
    belief_free = rng.random(BELIEF_SHAPE) < 0.5
    index, axis_inside, centres = _grids(rng)
    below_table = centres[:, :, 2] < 3.0
    partial = rng.random((len(index), N, N, N)) < 0.1
    free, in_free = gather_free(belief_free, index, axis_inside, below_table, partial)
    for b in range(len(index)):
        for i in range(N):
            for j in range(N):
                for k in range(N):
                    known = bool(_inside(axis_inside, b, i, j, k)
                                 and belief_free[_voxel(index, b, i, j, k)])
                    assert in_free[b, i, j, k] == known
                    assert free[b, i, j, k] == ((known or below_table[b, k])
                                                and not partial[b, i, j, k])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_write_completed_matches_a_set_based_reference(seed):
    rng = np.random.default_rng(seed)
    index, axis_inside, _ = _grids(rng)
    keep = rng.random((len(index), N, N, N)) < 0.3
    object_labels = np.array([3, 5, 7, 9], np.int32)
    labels = np.where(rng.random(BELIEF_SHAPE) < 0.2, 1, 0).astype(np.int32)
    labels[0, 0, 0] = 3  # an object's own voxel
    completed = np.zeros(BELIEF_SHAPE, bool)
    # reference: objects in order; a voxel is new when unlabelled when its object is written
    expected_labels = labels.copy()
    expected_new = []
    for b, label in enumerate(object_labels):
        voxels = {_voxel(index, b, i, j, k)
                  for i, j, k in zip(*np.nonzero(keep[b]), strict=True)
                  if _inside(axis_inside, b, i, j, k)}
        new = sorted(np.ravel_multi_index(v, BELIEF_SHAPE) for v in voxels
                     if expected_labels[v] == 0)
        for flat in new:
            expected_labels.flat[flat] = label
        expected_new.append(new)
    labels_flat, completed_flat = labels.reshape(-1), completed.reshape(-1)
    new, counts = write_completed(keep, index, axis_inside, np.array(BELIEF_SHAPE, np.int64),
                                  object_labels, labels_flat, completed_flat)
    assert counts.tolist() == [len(e) for e in expected_new]
    assert new.tolist() == [f for e in expected_new for f in e]
    assert np.array_equal(labels, expected_labels)  # written in place, through the flat view
    expected_completed = np.zeros(BELIEF_SHAPE, bool)
    expected_completed.flat[[f for e in expected_new for f in e]] = True
    assert np.array_equal(completed, expected_completed)


def test_slot_bounds_and_occupancy_match_per_object_numpy():
    from cluttersearch.completion.grid import ObjectGrid, grid_for_partial
    from cluttersearch.completion.kernels import slot_bounds, slot_occupancy

    rng = np.random.default_rng(4)
    points = rng.uniform(-0.2, 0.2, size=(3000, 3))
    slot = rng.integers(-1, 4, size=len(points))  # -1: a point of no object
    counts, lo, hi = slot_bounds(points, slot, 5)  # slot 4 has no points
    camera = np.array([0.8, 0.0, 0.6])
    grids = []
    for s in range(4):
        mine = points[slot == s]
        assert counts[s] == len(mine)
        assert np.array_equal(lo[s], mine.min(axis=0)) and np.array_equal(hi[s], mine.max(0))
        grids.append(grid_for_partial(mine, camera, N))
    assert counts[4] == 0 and np.all(np.isinf(lo[4]))
    # a grid that is too small holds only some of its points: the rest fall outside
    grids[2] = ObjectGrid(grids[2].origin, grids[2].pitch / 3, N)
    occupancy = slot_occupancy(points, slot, np.array([g.origin for g in grids]),
                               np.array([g.pitch for g in grids]), N)
    for s, grid in enumerate(grids):
        assert np.array_equal(occupancy[s], grid.occupancy(points[slot == s]))
