"""Tool poses as plain numpy (no MuJoCo): what the planner builds its hand paths from.

Poses are 4x4 world_from_tool matrices (metres); the tool frame has z along the fingers and y
along the closing direction.
"""

from __future__ import annotations

import numpy as np


def tool_pose_down(position, yaw: float) -> np.ndarray:
    """(4, 4) world_from_tool with the fingers pointing down and closing along (cos, sin, 0)."""
    c, s = float(np.cos(yaw)), float(np.sin(yaw))
    x, y, z = (float(v) for v in position)
    return np.array([[-s, c, 0.0, x], [c, s, 0.0, y], [0.0, 0.0, -1.0, z],
                     [0.0, 0.0, 0.0, 1.0]])


def tool_poses_down(positions: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """(N, 4, 4) `tool_pose_down` of each of (N, 3) positions (metres) and (N,) yaws (rad)."""
    return _poses_down(np.asarray(positions, np.float64), np.cos(yaws), np.sin(yaws))


def tool_poses_down_at(positions, yaw: float) -> list[np.ndarray]:
    """[(4, 4)] `tool_pose_down` of each of the positions ((3,) metres each) at one yaw
    (radians), built at once (the same values)."""
    points = np.asarray(positions, np.float64).reshape(-1, 3)
    return list(_poses_down(points, float(np.cos(yaw)), float(np.sin(yaw))))


def _poses_down(points: np.ndarray, c, s) -> np.ndarray:
    """(N, 4, 4) poses down at (N, 3) points, closing along (c, s, 0): c and s (N,) or
    scalars."""
    poses = np.zeros((len(points), 4, 4))
    poses[:, 0, 0], poses[:, 1, 0] = -s, c
    poses[:, 0, 1], poses[:, 1, 1] = c, s
    poses[:, 2, 2] = -1.0
    poses[:, :3, 3] = points
    poses[:, 3, 3] = 1.0
    return poses
