"""Collision-free joint-space paths with OMPL's RRTConnect.

The validity checker is a plain function over the robot's spheres against an obstacle voxel
grid (the belief's occupied voxels) and the table plane; no simulator is involved.
"""

from __future__ import annotations

import numpy as np

from .collision import RobotSpheres, spheres_hit_voxels

TABLE_CLEARANCE = 0.005  # metres between any robot sphere and the table top


class JointSpacePlanner:
    """Plans from a start to a goal configuration (both (7,) radians)."""

    def __init__(self, spheres: RobotSpheres, lower: np.ndarray, upper: np.ndarray,
                 table_z: float = 0.0, timeout_s: float = 1.0, seed: int = 0):
        self.spheres = spheres
        self.lower, self.upper = lower, upper
        self.table_z = table_z
        self.timeout_s = timeout_s
        self.seed = seed

    def config_valid(self, q: np.ndarray, obstacles: np.ndarray, grid_origin: np.ndarray,
                     resolution: float) -> bool:
        s = self.spheres.at(q)
        if np.any(s[:, 2] - s[:, 3] < self.table_z + TABLE_CLEARANCE):
            return False
        return not bool(np.any(spheres_hit_voxels(s, obstacles, grid_origin, resolution)))

    def plan(self, start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
             grid_origin: np.ndarray, resolution: float) -> tuple[np.ndarray | None, str]:
        """-> ((N, 7) path from start to goal, "") or (None, reason)."""
        try:
            import ompl.base as ob
            import ompl.geometric as og
            import ompl.util as ou
        except ImportError as exc:  # pragma: no cover - ompl is a core dependency
            raise RuntimeError("motion planning needs OMPL: pip install ompl") from exc
        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        ou.RNG.setSeed(self.seed)

        def valid(state) -> bool:
            q = np.array([state[i] for i in range(7)])
            return self.config_valid(q, obstacles, grid_origin, resolution)

        if not self.config_valid(goal, obstacles, grid_origin, resolution):
            return None, "goal configuration collides with the belief or table"
        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(valid)
        setup.getSpaceInformation().setStateValidityCheckingResolution(0.01)
        s, g = space.allocState(), space.allocState()
        for i in range(7):
            s[i] = float(start[i])
            g[i] = float(goal[i])
        setup.setStartAndGoalStates(s, g)
        setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
        solved = setup.solve(self.timeout_s)
        if not solved or not setup.haveExactSolutionPath():
            return None, f"RRTConnect found no collision-free path in {self.timeout_s:.1f} s"
        setup.simplifySolution(0.2)
        path = setup.getSolutionPath()
        states = [np.array([path.getState(k)[i] for i in range(7)])
                  for k in range(path.getStateCount())]
        return np.array(states), ""
