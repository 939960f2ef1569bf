"""Where an arm reaches: IK seed tables and reach maps of the workspace.

Damped-least-squares IK (`kinematics.py`) converges from a seed near the answer. A seed
table holds, for each arm, solutions on a coarse grid of hand-down poses over the table found
by continuation (each grid point seeded by its solved neighbours, random restarts where none
is), so any pose is solved from the nearest grid solutions. Tables are deterministic, kept per
process and cached on disk (~/.cache/cluttersearch/seeds, keyed by the arm's description).

A pose counts as reached when IK meets its tolerances (3 mm, 0.03 rad) and the arm's spheres
clear the table (the planner's clearance) and the robot's frame and other parked arms.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .collision import RobotSpheres, spheres_clear, spheres_hit_static
from .kinematics import kinematics_for
from .model import ArmSpec, RobotModel
from .poses import tool_pose_down

TABLE_CLEARANCE = 0.005  # metres between any arm sphere and the table top
HAND_TABLE_CLEARANCE = 0.0  # the fingers may come down to the table top
SEED_GRID_XY = np.linspace(-0.5, 0.5, 9)
SEED_HEIGHTS = (0.06, 0.20)
SEED_YAWS = (0.0, np.pi / 2)
SEED_RESTARTS = 4
_TABLE_VERSION = "1"


@dataclass(frozen=True)
class SeedTable:
    """IK solutions of one arm: positions (N, 3) metres (table frame), yaws (N,) radians and
    joint configurations q (N, 7) radians, all hand-down poses."""

    positions: np.ndarray
    yaws: np.ndarray
    q: np.ndarray

    def nearest(self, pose: np.ndarray, count: int = 3) -> list[np.ndarray]:
        """Up to `count` seeds (7,) for a (4, 4) world_from_tool pose, nearest first."""
        if len(self.q) == 0:
            return []
        yaw = np.arctan2(pose[1, 1], pose[0, 1])
        dyaw = np.abs(np.angle(np.exp(2j * (self.yaws - yaw)))) / 2  # grippers: yaw mod pi
        d = np.linalg.norm(self.positions - pose[:3, 3], axis=1) + 0.1 * dyaw
        return [self.q[i] for i in np.argsort(d)[:count]]


class ArmReach:
    """One arm's kinematics, spheres and seeds, with the static obstacles it must avoid:
    the robot's frame boxes and the other arms' spheres at their parked poses."""

    def __init__(self, robot: RobotModel, arm: ArmSpec, with_seeds: bool = True):
        self.arm = arm
        self.kin = kinematics_for(arm)
        self.spheres = RobotSpheres(self.kin)
        others = [RobotSpheres(kinematics_for(a)).at(a.parked_q) for a in robot.arms
                  if a.name != arm.name]
        self.static_spheres = np.vstack(others) if others else np.zeros((0, 4))
        self.static_boxes = robot.frame_boxes
        # the same obstacles as spheres_clear takes them, made once
        self._clearance = np.where(self.spheres.is_hand, HAND_TABLE_CLEARANCE, TABLE_CLEARANCE)
        static = np.ascontiguousarray(self.static_spheres, np.float64).reshape(-1, 4)
        self._static = static
        self._static_lo = static[:, :3].min(0) if len(static) else np.zeros(3)
        self._static_hi = static[:, :3].max(0) if len(static) else np.zeros(3)
        self._static_radius = float(static[:, 3].max()) if len(static) else -np.inf
        self._boxes = np.ascontiguousarray(self.static_boxes, np.float64).reshape(-1, 2, 3)
        self.seeds = seed_table(robot, arm.name) if with_seeds else SeedTable(
            np.zeros((0, 3)), np.zeros(0), np.zeros((0, 7)))

    def clear_of_table_and_frame(self, spheres: np.ndarray, table_z: float = 0.0) -> bool:
        """True when (S, 4) spheres of this arm clear the table top and the static obstacles
        (collision.spheres_clear; `clear_of_table_and_frame_reference` is the numpy form)."""
        return bool(spheres_clear(np.ascontiguousarray(spheres, np.float64),
                                  table_z + self._clearance, self._static, self._static_lo,
                                  self._static_hi, self._static_radius, self._boxes))

    def clear_of_table_and_frame_reference(self, spheres: np.ndarray,
                                           table_z: float = 0.0) -> bool:
        """`clear_of_table_and_frame` from the table test and spheres_hit_static."""
        clearance = np.where(self.spheres.is_hand, HAND_TABLE_CLEARANCE, TABLE_CLEARANCE)
        if np.any(spheres[:, 2] - spheres[:, 3] < table_z + clearance):
            return False
        return not bool(np.any(spheres_hit_static(spheres, self.static_spheres,
                                                  self.static_boxes)))

    def solve(self, pose: np.ndarray, extra_seeds: list[np.ndarray] | None = None
              ) -> np.ndarray | None:
        """(7,) configuration reaching a (4, 4) world_from_tool pose clear of the table and
        frame, or None."""
        for seed in (extra_seeds or []) + self.seeds.nearest(pose):
            result = self.kin.solve(pose, seed)
            if result.ok and self.clear_of_table_and_frame(self.spheres.at(result.q)):
                return result.q
        return None


GRASP_YAWS = (0.0, np.pi / 4, np.pi / 2, 3 * np.pi / 4)  # radians, a gripper's yaws mod pi


def reachable_from_above(reaches: list[ArmReach], x: float, y: float, height: float = 0.10
                         ) -> bool:
    """True when some arm reaches (x, y, height) metres, table frame, with the hand pointing
    down at one of GRASP_YAWS (how a scene's objects are checked to be within reach)."""
    return any(r.solve(tool_pose_down((x, y, height), yaw)) is not None
               for r in reaches for yaw in GRASP_YAWS)


def _cache_file(robot: RobotModel, arm: ArmSpec) -> Path:
    key = repr((_TABLE_VERSION, robot.name, arm, robot.frame, SEED_GRID_XY.tolist(),
                SEED_HEIGHTS, SEED_YAWS, SEED_RESTARTS))
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    root = Path(os.environ.get("CLUTTERSEARCH_CACHE", Path.home() / ".cache" / "cluttersearch"))
    return root / "seeds" / f"{robot.name}_{arm.name}_{digest}.npz"


@lru_cache(maxsize=16)
def seed_table(robot: RobotModel, arm_name: str) -> SeedTable:
    """The arm's seed table (module docstring), from the disk cache when it is there."""
    arm = robot.arm(arm_name)
    path = _cache_file(robot, arm)
    if path.exists():
        try:
            with np.load(path) as f:
                return SeedTable(f["positions"], f["yaws"], f["q"])
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache file is rebuilt
    table = _build_seed_table(robot, arm)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, positions=table.positions, yaws=table.yaws, q=table.q)
        tmp.replace(path)
    except OSError:
        pass  # a read-only home: the table is rebuilt by the next process
    return table


def _build_seed_table(robot: RobotModel, arm: ArmSpec) -> SeedTable:
    reach = ArmReach(robot, arm, with_seeds=False)
    rng = np.random.default_rng(0)
    positions, yaws, solutions = [], [], []
    base = np.asarray(arm.mount_position)
    for z in SEED_HEIGHTS:
        for yaw in SEED_YAWS:
            points = [(x, y) for x in SEED_GRID_XY for y in SEED_GRID_XY]
            # nearest to the shoulder first, so every point has solved neighbours to start from
            points.sort(key=lambda p: np.hypot(p[0] - base[0] + 0.35, p[1] - base[1]))
            solved: list[tuple[np.ndarray, np.ndarray]] = []
            for x, y in points:
                pose = tool_pose_down((x, y, z), yaw)
                near = sorted(solved, key=lambda s: np.linalg.norm(s[0][:2] - (x, y)))[:3]
                seeds = [q for _, q in near] + [rng.uniform(arm.lower, arm.upper) * 0.7
                                                for _ in range(SEED_RESTARTS)]
                for seed in seeds:
                    result = reach.kin.solve(pose, seed)
                    if result.ok and reach.clear_of_table_and_frame(reach.spheres.at(result.q)):
                        solved.append((np.array([x, y, z]), result.q))
                        positions.append((x, y, z))
                        yaws.append(yaw)
                        solutions.append(result.q)
                        break
    return SeedTable(np.array(positions, dtype=np.float64).reshape(-1, 3),
                     np.array(yaws, dtype=np.float64), np.array(solutions).reshape(-1, 7))


REACH_YAWS = (0.0, np.pi / 4, np.pi / 2, 3 * np.pi / 4)


@dataclass
class ReachMap:
    """reached[a, h, i, j]: arm a reaches (xs[i], ys[j], heights[h]) hand down at some yaw of
    REACH_YAWS. Metres, table frame."""

    arms: tuple[str, ...]
    xs: np.ndarray
    ys: np.ndarray
    heights: np.ndarray
    reached: np.ndarray

    @property
    def any_arm(self) -> np.ndarray:
        """(H, X, Y) bool: reached by at least one arm."""
        return np.any(self.reached, axis=0)

    def fraction(self, arm: str | None = None) -> float:
        """Share of grid points reached (by `arm`, or by any arm), over all heights."""
        grid = self.any_arm if arm is None else self.reached[self.arms.index(arm)]
        return float(np.mean(grid))

    def summary(self) -> dict:
        out = {"robot_arms": list(self.arms), "heights_m": self.heights.tolist(),
               "x_m": [float(self.xs[0]), float(self.xs[-1]), len(self.xs)],
               "y_m": [float(self.ys[0]), float(self.ys[-1]), len(self.ys)],
               "reached_any_arm": round(self.fraction(), 4),
               "reached_per_height": [round(float(np.mean(h)), 4) for h in self.any_arm]}
        for arm in self.arms:
            out[f"reached_{arm}"] = round(self.fraction(arm), 4)
        return out


def reach_map(robot: RobotModel, xs: np.ndarray, ys: np.ndarray, heights: np.ndarray
              ) -> ReachMap:
    """The robot's reach over a grid of hand-down poses (see ReachMap)."""
    reaches = [ArmReach(robot, arm) for arm in robot.arms]
    reached = np.zeros((len(reaches), len(heights), len(xs), len(ys)), dtype=bool)
    for a, reach in enumerate(reaches):
        for h, z in enumerate(heights):
            for i, x in enumerate(xs):
                for j, y in enumerate(ys):
                    reached[a, h, i, j] = any(
                        reach.solve(tool_pose_down((x, y, z), yaw)) is not None
                        for yaw in REACH_YAWS)
    return ReachMap(robot.arm_names, np.asarray(xs), np.asarray(ys), np.asarray(heights),
                    reached)
