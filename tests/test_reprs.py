"""Printing an Action, a Belief or a Scene gives one short line, not arrays."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.belief import Belief
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.types import Action, RewardTerms, TrajectorySegment
from cluttersearch.world.scene import parse_scene
from tests.conftest import scene_dict


def test_short_reprs():
    action = Action("push", 3, {"start": [0.0, 0.0, 0.05]}, RewardTerms(1, 0, 0, 0, 0.5),
                    [TrajectorySegment(np.zeros((40, 7)), 0.0, "push")], arm="left")
    text = repr(action)
    assert text == ("Action(push object 3, left arm, reward +0.500, 1 segments, 40 waypoints)")
    belief = Belief(VoxelGrid.over_box((-0.1, -0.1, 0.0), (0.1, 0.1, 0.1), 0.01))
    assert repr(belief).startswith("Belief(20x20x10 voxels of 1 cm: 0 occupied")
    assert "\n" not in repr(belief) and len(repr(belief)) < 200
    scene = parse_scene(scene_dict(objects=[{"shape": "box", "size": [0.05, 0.05, 0.1],
                                             "position": [0.1, 0.1]}]))
    assert repr(scene) == "Scene('test': target + 1 objects, robot dual-iiwa7, move limit 3)"


def test_the_console_names_objects_by_their_episode_json_id():
    from cluttersearch.cli import _format_step
    from cluttersearch.types import StepRecord

    reward = {"total": 1.0, "information": 10, "dispersion": 0.1, "direction": 0.0,
              "collision": 0}
    step = StepRecord(index=1, primitive="push", object=3, object_is_target=False, arm="left",
                      reward=reward, parameters={}, timing_s={"plan": 0.1},
                      candidates_scored=1, candidates_checked=1, object_id=9)
    assert "push  object 9 (left arm)" in _format_step(step)
