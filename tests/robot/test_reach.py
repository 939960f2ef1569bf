"""The default robot base reaches every object position of the built-in scenes."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
from cluttersearch.robot.kinematics import tool_pose_down
from cluttersearch.world.scene import load_scene
from tests.conftest import SCENES


@pytest.mark.parametrize("name", ["A", "B", "C1", "C2", "C3", "D1", "D2", "D3"])
def test_every_object_position_is_reachable_from_above(name):
    scene = load_scene(SCENES / f"{name}.toml")
    planner = ActionPlanner(scene.robot.base, scene.workspace, PlannerConfig())
    for obj in scene.all_objects:
        x, y = obj.position[:2]
        ok = False
        for yaw in (0.0, np.pi / 2, np.pi / 4, -np.pi / 4):
            pose = tool_pose_down((x, y, 0.10), yaw)
            if any(planner.kin.solve(pose, seed).ok for seed in planner._seeds(pose)):
                ok = True
                break
        assert ok, f"{name}: {obj.name} at ({x}, {y}) is out of the arm's reach"
