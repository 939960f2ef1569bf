"""Where the target could be (mapping.target_room): the fast form against the brute-force
reference, and the cases that decide what it rules out."""

import numpy as np
import pytest

from cluttersearch.mapping.belief import Belief
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import Shadows
from cluttersearch.mapping.target_room import (
    in_room,
    room_radius,
    target_room,
    target_room_reference,
)

RADIUS = 0.0475  # the scenes' ball, metres


def _belief(shape=(20, 22, 12), origin=(-0.1, 0.05, -0.02)) -> Belief:
    return Belief(VoxelGrid(np.array(origin, float), 0.01, shape))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("core", [0.5, 0.6, 0.8, 1.0])
def test_fast_form_matches_reference(seed, core):
    rng = np.random.default_rng(seed)
    b = _belief()
    b.observed[:] = rng.random(b.grid.shape) < 0.004
    b.observed[3:7, 4:12, :7] = True
    b.completed[12:16, 2:7, :] = rng.random((4, 5, 12)) < 0.6
    fast = target_room(b, RADIUS, core)
    assert np.array_equal(fast, target_room_reference(b, RADIUS, core))


def test_a_pocket_the_ball_fits_is_room_and_a_narrow_one_is_not():
    b = _belief(shape=(40, 40, 14))
    b.observed[:] = True  # everything seen free ...
    b.observed[5:15, 5:15, :] = False  # ... but a 10 cm pocket
    b.observed[25:31, 25:31, :] = False  # and a 6 cm one
    room = target_room(b, RADIUS, core=0.6)
    # the 10 cm pocket holds a ball of 4.75 cm radius; its centre column is room
    assert room[10, 10, 4]
    # a 6 cm pocket holds the core (2.85 cm) but the room is every voxel within r of it
    assert room[28, 28, 4]
    strict = target_room(b, RADIUS, core=1.0)
    assert strict[10, 10, 4] and not strict[28:31, 25:31].any()
    # nothing outside the pockets' neighbourhood
    assert not room[35:, :].any() and not room[:, 35:].any()


def test_completed_voxels_rule_places_out():
    b = _belief(shape=(30, 30, 14))
    b.observed[:] = True
    b.observed[5:20, 5:20, :] = False
    assert target_room(b, RADIUS, 0.6)[12, 12, 4]
    b.completed[5:20, 5:20, :] = True  # shape completion fills the pocket
    assert not target_room(b, RADIUS, 0.6).any()


def test_a_centre_off_the_grid_gives_no_room():
    b = _belief(shape=(10, 10, 3))  # the grid ends below the ball's centre height
    assert not target_room(b, RADIUS, 0.6).any()


def test_in_room_keeps_all_shadows_when_nothing_fits():
    voxels = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    shadows = Shadows(voxels, np.array([1, 2, 3], np.int32))
    room = np.zeros((10, 10, 10), bool)
    assert in_room(shadows, room) is shadows
    room[4, 5, 6] = True
    kept = in_room(shadows, room)
    assert kept.voxels.tolist() == [[4, 5, 6]] and kept.occluders.tolist() == [2]


def test_room_radius_of_a_ball_and_of_another_shape():
    assert room_radius(0.0475, (0.095, 0.095, 0.095)) == 0.0475
    assert room_radius(None, (0.2, 0.1, 0.06)) == pytest.approx(0.03)
