"""Object identity across frames (mapping.identity)."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.identity import ObjectTracker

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
