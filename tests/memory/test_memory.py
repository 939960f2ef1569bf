"""Volumetric memory on hand-made frame sequences (tests/synthetic.render_boxes): negative
memory, positive memory, decay at the documented rate, completion overriding negative memory."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.belief import (
    Belief,
    SensorModel,
    cast_frame,
    frame_labels,
    integrate,
)
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.memory import MemoryConfig, VolumetricMemory
from cluttersearch.memory.decay import DecayConfig, decay_step
from cluttersearch.memory.positive import held_interval, held_motion, move_object
from cluttersearch.types import Action, RewardTerms, Segmentation, TrajectorySegment
from tests.synthetic import render_boxes

GRID = VoxelGrid.over_box((-0.3, -0.3, 0.0), (0.3, 0.3, 0.3), 0.01)
RED = (200, 30, 30)
GREY = (90, 90, 90)
BOX = ((-0.06, -0.04, 0.0), (0.0, 0.04, 0.08), RED, 1)  # on the table, in view
WALL = ((0.12, -0.25, 0.0), (0.14, 0.25, 0.22), GREY, 2)  # hides the table behind it


def frame(*boxes):
    return render_boxes(list(boxes), width=160, height=120)


def insert(memory: VolumetricMemory, observation, held=None):
    seg = Segmentation(observation.ground_truth_labels, "oracle")
    rays = cast_frame(GRID, observation)
    return memory.update(rays, frame_labels(GRID, rays, seg), 0, "oracle", held), rays


def probability(belief: Belief, mask: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-belief.log_odds[mask].astype(np.float64)))


def test_free_space_seen_then_hidden_stays_free():
    memory = VolumetricMemory(GRID, SensorModel())
    _, first = insert(memory, frame())  # the empty table: everything in view seen free
    belief, second = insert(memory, frame(WALL))  # the wall hides what lies behind it
    hidden = first.carved & ~second.carved & ~second.hit
    assert hidden.sum() > 1000
    assert belief.free[hidden].all()
    fresh = integrate(Belief(GRID, SensorModel()), frame(WALL),
                      Segmentation(frame(WALL).ground_truth_labels, "oracle"))
    assert fresh.unknown[hidden].all()  # without memory the same space is unknown


def test_a_seen_object_that_becomes_hidden_decays_at_the_documented_rate_and_is_removed():
    config = DecayConfig()
    memory = VolumetricMemory(GRID, SensorModel(), MemoryConfig(decay=config))
    belief, seen = insert(memory, frame(BOX))
    box = belief.labels == 1
    assert box.sum() > 50
    p = probability(belief, box)
    target = config.target_fraction * belief.sensor.occupancy_threshold
    hide = ((-0.02, -0.2, 0.0), (0.1, 0.2, 0.25), GREY, 2)  # in front of the box
    frames_hidden = 0
    while frames_hidden < 10:
        frames_hidden += 1
        belief, rays = insert(memory, frame(hide))
        hidden = box & ~rays.hit & ~rays.carved
        assert hidden.sum() > 0.8 * box.sum()
        p = decay_step(p, config.alpha_hidden, target)
        kept = np.abs(p - target) >= config.removal_band
        if not kept.any():
            break
        assert np.allclose(probability(belief, box)[kept], p[kept], atol=1e-5)
        assert belief.remembered[box][kept].all()
        # the memory keeps whose they were; the planner's objects are this frame's only
        assert (memory.belief.labels[box][kept] == 1).all()
        assert (belief.labels[box][kept] == 0).all()
    # removed after step frames: unknown again (hidden), exactly when the formula says
    assert frames_hidden == 5  # 0.95 -> 0.84, 0.752, 0.682, 0.625, 0.58 (|0.58 - 0.4| < 0.2)
    hidden_now = box & ~rays.hit & ~rays.carved
    assert belief.unknown[hidden_now].all()
    assert 1 not in belief.object_voxels or len(belief.object_voxels[1]) < 0.2 * box.sum()


def test_an_object_that_vanishes_in_plain_view_is_removed_at_once():
    # at the camera's 640x480: one ray per voxel (mapping.raycast.voxel_rays) needs a depth
    # image at least as dense as the voxels to see through every voxel of the box
    def full_frame(*boxes):
        return render_boxes(list(boxes), width=640, height=480)

    memory = VolumetricMemory(GRID, SensorModel())
    insert(memory, full_frame(BOX))
    belief, _ = insert(memory, full_frame(BOX))  # seen twice: log-odds at the clamp, p = 0.971
    box = belief.labels == 1
    belief, rays = insert(memory, full_frame())  # the box is gone; the camera sees through it
    seen_through = box & rays.carved
    assert seen_through.sum() > 0.5 * box.sum()
    # one miss alone would leave p = 0.64 (occupied); the decay (alpha 0.1) removes it
    assert belief.free[seen_through].all()
    assert 1 not in belief.object_voxels


def test_without_decay_a_moved_object_would_linger():
    from cluttersearch.mapping.belief import apply_sensor

    belief = integrate(Belief(GRID, SensorModel()), frame(BOX),
                       Segmentation(frame(BOX).ground_truth_labels, "oracle"))
    box = belief.labels == 1
    apply_sensor(belief, cast_frame(GRID, frame(BOX)))  # seen twice: at the clamp
    rays = cast_frame(GRID, frame())
    apply_sensor(belief, rays)  # the sensor model alone, as a belief without memory decay
    assert belief.occupied[box & rays.carved].any()


class TranslationKinematics:
    """tool_pose(q) = a translation by q[:3] (a stand-in for forward kinematics)."""

    def tool_pose(self, q):
        pose = np.eye(4)
        pose[:3, 3] = q[:3]
        return pose


def slide_action(start, end) -> Action:
    def seg(label, q, opening):
        return TrajectorySegment(np.array([np.r_[q, np.zeros(4)]]), opening, label)

    segments = [seg("approach-path", start, 0.08), seg("descend", start, 0.08),
                seg("close", start, 0.0), seg("lift", start, None), seg("drag", end, None),
                seg("release", end, 0.08), seg("retreat", end, None),
                seg("return-home", np.zeros(3), None)]
    return Action("slide", 1, {}, RewardTerms(0, 0, 0, 0, 0), segments, arm="left")


def test_held_motion_is_the_hand_motion_between_grasp_and_release():
    action = slide_action((0.1, 0.0, 0.05), (0.1, -0.15, 0.05))
    assert held_interval(action) == (2, 5)
    motion = held_motion(action, TranslationKinematics())
    assert np.allclose(motion[:3, 3], (0.0, -0.15, 0.0)) and np.allclose(motion[:3, :3], np.eye(3))
    push = Action("push", 1, {}, RewardTerms(0, 0, 0, 0, 0),
                  [TrajectorySegment(np.zeros((1, 7)), 0.0, "push")])
    assert held_motion(push, TranslationKinematics()) is None
    # a Pick of the target keeps holding; a next frame means it did not lift the target
    pick = Action("pick", 1, {}, RewardTerms(0, 0, 0, 0, 0), [
        TrajectorySegment(np.zeros((1, 7)), 0.08, "descend"),
        TrajectorySegment(np.zeros((1, 7)), 0.0, "close"),
        TrajectorySegment(np.ones((1, 7)), None, "lift")], is_target=True)
    assert held_motion(pick, TranslationKinematics()) is None


def test_a_slid_object_appears_at_its_new_pose():
    memory = VolumetricMemory(GRID, SensorModel())
    belief, _ = insert(memory, frame(BOX))
    before = np.argwhere((belief.labels == 1) & belief.sensed_occupied)
    motion = held_motion(slide_action((0.0, 0.0, 0.0), (-0.2, 0.0, 0.0)),
                         TranslationKinematics())
    # the box was slid 20 cm away from the camera, behind a wall that hides it
    wall = ((-0.16, -0.25, 0.0), (-0.14, 0.25, 0.22), GREY, 2)
    belief, rays = insert(memory, frame(wall), held=(1, motion))
    expected = before + [-20, 0, 0]
    expected = expected[GRID.inside(expected)]
    hidden = ~rays.hit[tuple(expected.T)] & ~rays.carved[tuple(expected.T)]
    assert hidden.mean() > 0.9
    now = memory.belief.labels[tuple(expected[hidden].T)]  # the memory's own record
    assert (now == 1).all() and belief.remembered[tuple(expected[hidden].T)].all()
    assert belief.occupied[tuple(expected[hidden].T)].all()  # in the space layer
    assert not belief.labels[tuple(expected[hidden].T)].any()  # not an object of the frame
    assert memory.last.moved == len(before) - (len(before) - len(expected))
    # where the box was, the camera now sees the table: no voxel of the box is left there
    assert not (belief.labels[tuple(before.T)] == 1).any()


def test_positive_memory_rotates_without_holes():
    belief = Belief(GRID, SensorModel())
    block = np.argwhere(np.ones((6, 4, 5), bool)) + [20, 20, 0]
    belief.log_odds[tuple(block.T)] = 3.0
    belief.observed[tuple(block.T)] = True
    belief.labels[tuple(block.T)] = 7
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    pivot = GRID.centers(block).mean(axis=0)
    motion = np.eye(4)
    motion[:2, :2] = [[c, -s], [s, c]]
    motion[:3, 3] = pivot - motion[:3, :3] @ pivot
    written = move_object(belief, 7, motion)
    assert written == len(block)  # a quarter turn maps the block onto a block: no holes
    moved = np.argwhere(belief.labels == 7)
    assert np.ptp(moved[:, 0]) + 1 == 4 and np.ptp(moved[:, 1]) + 1 == 6


class HalfNetwork:
    """A stand-in network: every voxel with x index below n / 2 is occupied."""

    def __init__(self, n):
        self.side = n

    def complete(self, partial, free, threshold):
        out = np.zeros_like(partial)
        out[:, : partial.shape[1] // 2] = True
        return (out | partial) & ~free


def test_completion_overrides_negative_memory_exactly_where_it_says_occupied():
    from cluttersearch.completion.completer import BeliefCompleter

    memory = VolumetricMemory(GRID, SensorModel())
    insert(memory, frame())  # all seen free, the box's place included
    box_frame = frame(BOX)
    belief, rays = insert(memory, box_frame)  # the box appears; its back is remembered free
    remembered_free = belief.free & ~rays.carved & ~rays.hit
    completer = BeliefCompleter()
    completer.network = HalfNetwork(completer.n)
    this_frame_free = belief.free & rays.carved
    seg = Segmentation(box_frame.ground_truth_labels, "oracle")
    added = completer.complete(belief, box_frame, seg, free=this_frame_free)
    assert added[1] > 0
    overridden = belief.completed & remembered_free
    assert overridden.any()
    assert not belief.free[overridden].any() and belief.occupied[overridden].all()
    assert not (belief.completed & this_frame_free).any()  # seen free now: never filled
    # remembered free space the network did not mark stays free
    assert belief.free[remembered_free & ~belief.completed].all()


def test_decay_config_rejects_rates_outside_the_unit_interval():
    with pytest.raises(ValueError, match="alpha_hidden = 1.5"):
        DecayConfig(alpha_hidden=1.5)


def test_the_planners_objects_are_this_frames_and_the_space_is_the_memorys():
    memory = VolumetricMemory(GRID, SensorModel())
    insert(memory, frame(BOX))
    hide = ((-0.02, -0.2, 0.0), (0.1, 0.2, 0.25), GREY, 2)  # in front of the box
    belief, rays = insert(memory, frame(hide))
    remembered = belief.remembered
    assert remembered.sum() > 50 and belief.occupied[remembered].all()
    assert not belief.labels[remembered].any()  # no object owns remembered space
    assert set(belief.object_voxels) == {2}  # the wall alone is an object of this frame
    labelled = np.argwhere(belief.labels > 0)
    assert rays.hit[tuple(labelled.T)].all()
    before = VolumetricMemory(GRID, SensorModel(), MemoryConfig(objects_from_frame=False))
    insert(before, frame(BOX))
    old, _ = insert(before, frame(hide))
    assert set(old.object_voxels) == {1, 2}  # before 0.4.0: the hidden box stayed an object
    assert np.array_equal(old.occupied, belief.occupied)  # the same space either way
