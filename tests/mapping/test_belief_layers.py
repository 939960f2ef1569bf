"""The belief's two layers as typed interfaces: Belief implements both, and a belief made of a
space layer and an object layer written by hand gives the shadows, the selection, the reward
and the planner's action that the Belief gives."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from cluttersearch.mapping.belief import Belief
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.layers import BeliefLayers, LayeredBelief, ObjectLayer, SpaceLayer
from cluttersearch.mapping.shadows import Shadows, compute_shadows
from cluttersearch.planning import reward
from cluttersearch.planning.selection import ObjectSelector
from tests.planning.test_selection_and_reward import moved, two_boxes


@dataclass
class HandSpace:
    """A space layer of plain arrays, as a caller with its own map would give it."""

    grid: VoxelGrid
    observed: np.ndarray
    remembered: np.ndarray
    camera_position: np.ndarray
    sensed_occupied: np.ndarray
    sensed_free: np.ndarray

    @property
    def unknown(self) -> np.ndarray:
        return ~self.observed


@dataclass
class HandObjects:
    """An object layer of plain arrays."""

    grid: VoxelGrid
    labels: np.ndarray
    object_voxels: dict[int, np.ndarray]
    target_label: int
    completed: np.ndarray
    doubtful: np.ndarray

    def object_centroid(self, label: int) -> np.ndarray:
        return self.grid.centers(self.object_voxels[label]).mean(axis=0)


def by_hand(belief: Belief) -> LayeredBelief:
    """The belief's contents copied into two hand-made layers."""
    space = HandSpace(belief.grid, belief.observed.copy(), belief.remembered.copy(),
                      belief.camera_position.copy(), belief.sensed_occupied.copy(),
                      belief.sensed_free.copy())
    objects = HandObjects(belief.grid, belief.labels.copy(),
                          {k: v.copy() for k, v in belief.object_voxels.items()},
                          belief.target_label, belief.completed.copy(), belief.doubtful.copy())
    return LayeredBelief(space, objects)


def test_the_belief_implements_both_layers_and_their_views():
    _, belief, _ = two_boxes()
    assert isinstance(belief, SpaceLayer) and isinstance(belief, ObjectLayer)
    assert isinstance(belief, BeliefLayers)
    layered = by_hand(belief)
    assert isinstance(layered, BeliefLayers)
    assert np.array_equal(layered.occupied, belief.occupied)
    assert np.array_equal(layered.free, belief.free)
    assert np.array_equal(belief.free, belief.sensed_free & ~belief.completed)


def test_hand_made_layers_give_the_beliefs_shadows_selection_and_reward():
    obs, belief, shadows = two_boxes()
    layered = by_hand(belief)
    from_layers = compute_shadows(layered, obs)
    assert np.array_equal(from_layers.voxels, shadows.voxels)
    assert np.array_equal(from_layers.occluders, shadows.occluders)
    picks = [ObjectSelector(b, shadows).select(np.random.default_rng(3)) for b in
             (belief, layered)]
    assert picks[0] == picks[1]
    ours, theirs = (reward.build_context(b, shadows, obs) for b in (belief, layered))
    for candidate in (moved(1, 0.0, 0.25), moved(2, 0.0, -0.2)):
        assert reward.information(ours, candidate) == reward.information(theirs, candidate)


def test_the_selector_needs_only_the_object_layer():
    """Objects and shadows written by hand, no space layer at all: the selector draws the
    occluder of the one selectable shadow voxel."""
    grid = VoxelGrid.over_box((0, 0, 0), (0.1, 0.1, 0.1), 0.01)
    labels = np.zeros(grid.shape, np.int32)
    labels[2, 2, 6] = 4
    objects = HandObjects(grid, labels, {4: np.array([[2, 2, 6]])}, 0,
                          np.zeros(grid.shape, bool), np.zeros(grid.shape, bool))
    shadows = Shadows(np.array([[5, 5, 8], [5, 5, 1]]), np.array([4, 7], np.int32))
    selector = ObjectSelector(objects, shadows)
    assert selector.has_shadow and selector.select(np.random.default_rng(0)) == 4


def test_the_planner_chooses_the_same_action_on_hand_made_layers():
    from tests.planning.test_primitives import one_box_world

    _, _, obs, belief, shadows, planner, _, _ = one_box_world()
    ours = planner.plan(belief, shadows, obs, np.random.default_rng(5)).action
    theirs = planner.plan(by_hand(belief), shadows, obs, np.random.default_rng(5)).action
    assert ours is not None and theirs is not None
    assert (ours.primitive, ours.object_label, ours.arm) == (
        theirs.primitive, theirs.object_label, theirs.arm)
    assert ours.reward.as_dict() == theirs.reward.as_dict()
    assert all(np.array_equal(a.joint_path, b.joint_path)
               for a, b in zip(ours.segments, theirs.segments, strict=True))


def test_layers_on_different_grids_are_refused():
    _, belief, _ = two_boxes()
    layered = by_hand(belief)
    other = VoxelGrid.over_box((-0.25, -0.25, -0.02), (0.25, 0.25, 0.3), 0.02)
    objects = HandObjects(other, np.zeros(other.shape, np.int32), {}, 0,
                          np.zeros(other.shape, bool), np.zeros(other.shape, bool))
    with pytest.raises(ValueError, match="the layers' grids differ"):
        LayeredBelief(layered.space, objects)
