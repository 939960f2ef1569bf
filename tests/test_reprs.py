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
