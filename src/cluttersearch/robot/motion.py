"""Collision-free joint-space paths: seeded RRT-Connect (`robot/rrt.py`) against the belief.

The validity checker tests the robot's spheres against an obstacle voxel grid (the belief's
occupied voxels) and the table plane, or a `static_valid(spheres)` callback (the table, the
robot's frame and its other arms); no simulator is involved.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .collision import (
    RobotSpheres,
    occupancy_sums,
    spheres_clear_of_voxels,
    spheres_hit_voxels,
)
from .rrt import RRTConfig, rrt_connect, shortcut

TABLE_CLEARANCE = 0.005  # metres between any robot sphere and the table top


class JointSpacePlanner:
    """Plans from a start to a goal configuration (both (7,) radians)."""

    def __init__(self, spheres: RobotSpheres, lower: np.ndarray, upper: np.ndarray,
                 table_z: float = 0.0, config: RRTConfig | None = None,
                 static_valid: Callable[[np.ndarray], bool] | None = None):
        """static_valid: (S, 4) spheres -> bool, the fixed obstacles' check; by default the
        table plane with TABLE_CLEARANCE."""
        self.spheres = spheres
        self.lower, self.upper = lower, upper
        self.table_z = table_z
        self.config = config or RRTConfig()
        self.static_valid = static_valid or self._above_table

    def _above_table(self, spheres: np.ndarray) -> bool:
        return not bool(np.any(spheres[:, 2] - spheres[:, 3] < self.table_z + TABLE_CLEARANCE))

    def config_valid(self, q: np.ndarray, obstacles: np.ndarray, grid_origin: np.ndarray,
                     voxel_size: float, finger_opening: float = 0.0) -> bool:
        """Whether configuration q (7,) radians, the fingers `finger_opening` metres apart,
        clears the fixed obstacles and the obstacle voxel grid."""
        s = self.spheres.at(q, finger_opening)
        if not self.static_valid(s):
            return False
        return not bool(np.any(spheres_hit_voxels(s, obstacles, grid_origin, voxel_size)))

    def plan(self, start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
             grid_origin: np.ndarray, voxel_size: float, rng: np.random.Generator,
             finger_opening: float = 0.0) -> tuple[np.ndarray | None, str]:
        """-> ((N, 7) path from start to goal, "") or (None, reason). obstacles: uint8
        voxel grid with its origin (world frame, metres) and voxel_size (metres);
        finger_opening: metres between the fingers while the arm moves (0: closed)."""

        obstacles = np.ascontiguousarray(obstacles, np.uint8)
        grid_origin = np.asarray(grid_origin, np.float64)
        sums = occupancy_sums(obstacles)  # config_valid's answer, without walking empty boxes

        def valid(q: np.ndarray) -> bool:
            s = self.spheres.at(q, finger_opening)
            return self.static_valid(s) and bool(
                spheres_clear_of_voxels(s, obstacles, sums, grid_origin, voxel_size))

        if not valid(goal):
            return None, "goal configuration collides with the belief or table"
        cfg = self.config
        path = rrt_connect(start, goal, valid, self.lower, self.upper, rng, cfg)
        if path is None:
            return None, f"RRT-Connect found no collision-free path in {cfg.max_samples} samples"
        return shortcut(path, valid, rng, cfg.shortcut_attempts, cfg.check_step_rad), ""
