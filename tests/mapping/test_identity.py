"""Object identity across frames (mapping.identity)."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.identity import ObjectTracker, Track

GRID = VoxelGrid.over_box((-0.3, -0.3, 0.0), (0.3, 0.3, 0.3), 0.01)


def block(corner, size=(5, 4, 8)):
    return np.argwhere(np.ones(size, bool)) + np.asarray(corner)


def shift(dx_m, dy_m):
    motion = np.eye(4)
    motion[:3, 3] = (dx_m, dy_m, 0.0)
    return motion


def test_unchanged_segments_keep_their_ids_whatever_the_segmenter_numbers_them():
    tracker = ObjectTracker(GRID)
    first = tracker.assign({1: block((10, 10, 0)), 2: block((40, 40, 0))})
    assert first == {1: 1, 2: 2}
    again = tracker.assign({5: block((40, 41, 0)), 9: block((10, 10, 0))})
    assert again == {9: 1, 5: 2}


def test_a_moved_object_is_followed_by_its_predicted_motion_and_a_new_one_gets_a_new_id():
    tracker = ObjectTracker(GRID)
    tracker.assign({1: block((10, 10, 0)), 2: block((40, 40, 0))})
    tracker.move(1, shift(0.15, 0.0))  # a slide 15 cm along x
    ids = tracker.assign({1: block((40, 40, 0)), 2: block((25, 10, 0)), 3: block((10, 45, 0))})
    assert ids == {1: 2, 2: 1, 3: 3}
    ids = tracker.assign({1: block((10, 45, 0))})
    assert ids == {1: 3}
    ids = tracker.assign({1: block((50, 5, 0))})  # nothing known there: never a reused id
    assert ids == {1: 4}


def test_an_object_the_action_failed_to_move_keeps_its_id():
    tracker = ObjectTracker(GRID)
    tracker.assign({1: block((10, 10, 0))})
    tracker.move(1, shift(0.0, -0.25))  # predicted far away, but the grasp slipped
    assert tracker.assign({4: block((10, 11, 0))}) == {4: 1}


def test_a_pushed_object_that_moved_a_little_less_than_predicted_keeps_its_id():
    tracker = ObjectTracker(GRID)
    tracker.assign({1: block((10, 10, 0)), 2: block((40, 40, 0))})
    tracker.move(1, shift(0.10, 0.0))
    # it went 7 cm, not 10: no overlap with either pose, the nearest-centroid pass takes it
    assert tracker.assign({3: block((17, 10, 0)), 4: block((40, 40, 0))}) == {3: 1, 4: 2}


def test_overlaps_count_as_intersect1d_with_the_grown_voxels():
    """The tracker's overlap counts (segments against known objects grown by one voxel, the
    better of latest and unmoved voxels), against np.intersect1d: objects at the grid's
    edge, overlapping segments, an object without voxels."""
    grid = VoxelGrid.over_box((0.0, 0.0, 0.0), (0.2, 0.2, 0.1), 0.01)
    rng = np.random.default_rng(4)
    tracker = ObjectTracker(grid)

    def blob(n: int) -> np.ndarray:
        return np.unique(rng.integers(0, [20, 20, 10], (n, 3)), axis=0).astype(np.int64)

    tracker.tracks = {1: Track(blob(60), 0), 2: Track(blob(30), 0, unmoved=blob(40)),
                      3: Track(np.zeros((0, 3), np.int64), 0),
                      4: Track(np.array([[0, 0, 0], [19, 19, 9]], np.int64), 0)}
    segments = [blob(50), blob(80), np.array([[0, 0, 1], [19, 18, 9]], np.int64)]
    flat = [tracker._flat(s, grow=False) for s in segments]
    ids = list(tracker.tracks)
    fast = tracker._overlaps(flat, ids)
    assert np.array_equal(fast, tracker._overlaps_reference(flat, ids))
    assert fast[:, 2].sum() == 0 and fast[2, 3] == 2 and fast.sum() > 10
