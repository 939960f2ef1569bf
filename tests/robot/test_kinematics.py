"""IK reaches poses in the workspace and reports unreachable ones cleanly."""

from __future__ import annotations

import numpy as np

from cluttersearch.robot import iiwa7
from cluttersearch.robot.kinematics import RobotKinematics
from cluttersearch.robot.model import single_iiwa7
from cluttersearch.robot.poses import tool_pose_down

UPRIGHT = single_iiwa7((0.5, 0.0, 0.0)).arms[0]


def test_ik_reaches_a_table_pose_within_tolerance():
    kin = RobotKinematics(UPRIGHT)
    target = tool_pose_down((0.0, 0.1, 0.08), 0.4)
    result = kin.solve(target, iiwa7.READY_CONFIGURATION)
    assert result.ok
    reached = kin.tool_pose(result.q)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 0.003
    assert np.all(np.abs(result.q) <= iiwa7.JOINT_LIMITS + 1e-9)


def test_unreachable_pose_is_reported_not_raised():
    kin = RobotKinematics(UPRIGHT)
    result = kin.solve(tool_pose_down((-1.5, 0.0, 0.05), 0.0), iiwa7.READY_CONFIGURATION)
    assert not result.ok and "unreachable" in result.reason
    path, reason = kin.solve_path([tool_pose_down((0.0, 0.0, 0.1), 0.0),
                                   tool_pose_down((-1.5, 0.0, 0.1), 0.0)],
                                  iiwa7.READY_CONFIGURATION)
    assert path is None and reason.startswith("waypoint 1")
