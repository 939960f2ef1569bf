"""RRT-Connect: valid paths around obstacles, the same path for the same seed, clear failures."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.robot import iiwa7
from cluttersearch.robot.collision import RobotSpheres
from cluttersearch.robot.kinematics import RobotKinematics
from cluttersearch.robot.model import single_iiwa7
from cluttersearch.robot.motion import JointSpacePlanner
from cluttersearch.robot.rrt import RRTConfig, edge_states, rrt_connect, shortcut


def wall_with_gap(q: np.ndarray) -> bool:
    """2-D toy space: a wall at x in [0.4, 0.6] with a gap at y in [0.8, 0.9]."""
    return not (0.4 <= q[0] <= 0.6 and not 0.8 <= q[1] <= 0.9)


def densely_valid(path: np.ndarray, valid, step: float) -> bool:
    """Reference: every state along the path, `step` apart (finer than the planner's)."""
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = int(np.ceil(np.linalg.norm(b - a) / step)) + 1
        if not all(valid(q) for q in np.linspace(a, b, n)):
            return False
    return True


LOWER, UPPER = np.zeros(2), np.ones(2)
TOY = RRTConfig(range_rad=0.1, check_step_rad=0.005, max_samples=3000)


def test_edge_states_are_evenly_spaced_and_end_at_b():
    a, b = np.zeros(3), np.array([1.0, 0.0, 0.0])
    states = edge_states(a, b, 0.3)
    assert len(states) == 4 and np.allclose(states[-1], b)
    assert np.all(np.diff(states[:, 0]) <= 0.3 + 1e-12)


def test_rrt_connect_threads_the_gap():
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    path = rrt_connect(start, goal, wall_with_gap, LOWER, UPPER, np.random.default_rng(0), TOY)
    assert path is not None
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
    assert densely_valid(path, wall_with_gap, 0.001)
    assert any(0.8 <= q[1] <= 0.9 for q in path)  # it went through the gap


def test_straight_line_when_nothing_is_in_the_way():
    start, goal = np.array([0.1, 0.1]), np.array([0.2, 0.9])
    path = rrt_connect(start, goal, wall_with_gap, LOWER, UPPER, np.random.default_rng(0), TOY)
    assert np.array_equal(path, [start, goal])


def test_same_seed_same_path_other_seed_other_path():
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])

    def plan(seed):
        rng = np.random.default_rng(seed)
        path = rrt_connect(start, goal, wall_with_gap, LOWER, UPPER, rng, TOY)
        return shortcut(path, wall_with_gap, rng, 30, TOY.check_step_rad)

    assert np.array_equal(plan(1), plan(1))
    assert not np.array_equal(plan(1), plan(2))


def test_no_path_through_a_closed_wall_returns_none():
    def closed(q):
        return not 0.4 <= q[0] <= 0.6

    cfg = RRTConfig(range_rad=0.1, check_step_rad=0.005, max_samples=200)
    assert rrt_connect(np.array([0.1, 0.5]), np.array([0.9, 0.5]), closed, LOWER, UPPER,
                       np.random.default_rng(0), cfg) is None


def test_shortcut_keeps_the_path_valid_and_no_longer():
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    rng = np.random.default_rng(3)
    path = rrt_connect(start, goal, wall_with_gap, LOWER, UPPER, rng, TOY)
    short = shortcut(path, wall_with_gap, rng, 100, TOY.check_step_rad)

    def length(p):
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    assert length(short) <= length(path) + 1e-12
    assert densely_valid(short, wall_with_gap, 0.001)
    assert np.array_equal(short[0], start) and np.array_equal(short[-1], goal)


@pytest.fixture(scope="module")
def arm():
    kin = RobotKinematics(single_iiwa7((0.5, 0.0, 0.0)).arms[0])  # one upright arm
    return JointSpacePlanner(RobotSpheres(kin), kin.lower, kin.upper)


WALL_ORIGIN = np.array([-0.4, -0.4, 0.0])


def wall_grid() -> np.ndarray:
    """uint8 (80, 80, 60) at 1 cm: a 35 cm high wall across y in front of the robot."""
    grid = np.zeros((80, 80, 60), np.uint8)
    grid[30:50, 10:70, 0:35] = 1
    return grid


def test_arm_goes_around_a_wall_the_same_way_for_the_same_seed(arm):
    obstacles = wall_grid()
    start = iiwa7.READY_CONFIGURATION.copy()
    start[0] = 0.9
    goal = iiwa7.READY_CONFIGURATION.copy()
    goal[0] = -0.9

    def valid(q):
        return arm.config_valid(q, obstacles, WALL_ORIGIN, 0.01)

    assert not densely_valid(np.array([start, goal]), valid, 0.02)  # the wall is in the way
    first, why = arm.plan(start, goal, obstacles, WALL_ORIGIN, 0.01, np.random.default_rng(7))
    assert first is not None, why
    assert np.allclose(first[0], start) and np.allclose(first[-1], goal)
    assert densely_valid(first, valid, 0.01)  # finer than the planner checks
    assert np.all(first >= arm.lower) and np.all(first <= arm.upper)
    again, _ = arm.plan(start, goal, obstacles, WALL_ORIGIN, 0.01, np.random.default_rng(7))
    assert np.array_equal(first, again)


def test_goal_in_collision_is_reported(arm):
    obstacles = np.ones((80, 80, 60), np.uint8)
    path, why = arm.plan(iiwa7.READY_CONFIGURATION, iiwa7.READY_CONFIGURATION, obstacles,
                         WALL_ORIGIN, 0.01, np.random.default_rng(0))
    assert path is None and "goal configuration collides" in why


def _spheres_hit_static_reference(spheres, static_spheres, boxes, margin=0.0):
    """numpy, obviously correct: every sphere against every static sphere and box."""
    hit = np.zeros(len(spheres), dtype=bool)
    if len(static_spheres):
        d = np.linalg.norm(spheres[:, None, :3] - static_spheres[None, :, :3], axis=-1)
        hit |= np.any(d < spheres[:, None, 3] + static_spheres[None, :, 3] + margin, axis=1)
    if len(boxes):
        c = spheres[:, None, :3]
        gap = np.maximum(np.maximum(boxes[None, :, 0] - c, c - boxes[None, :, 1]), 0.0)
        hit |= np.any(np.linalg.norm(gap, axis=-1) < spheres[:, None, 3] + margin, axis=1)
    return hit


def test_spheres_hit_static_matches_the_reference():
    from cluttersearch.robot.collision import spheres_hit_static

    rng = np.random.default_rng(3)
    for trial in range(50):
        spheres = np.column_stack([rng.uniform(-0.5, 0.5, (40, 3)), rng.uniform(0.01, 0.08, 40)])
        statics = np.column_stack([rng.uniform(-0.5, 0.5, (trial % 7, 3)),
                                   rng.uniform(0.01, 0.08, trial % 7)])
        lo = rng.uniform(-0.5, 0.3, (trial % 4, 3))
        boxes = np.stack([lo, lo + rng.uniform(0.02, 0.3, lo.shape)], axis=1)
        margin = float(rng.choice([0.0, 0.01]))
        assert np.array_equal(spheres_hit_static(spheres, statics, boxes, margin),
                              _spheres_hit_static_reference(spheres, statics, boxes, margin))


def test_the_summed_volume_shortcut_gives_the_voxel_walks_answer():
    """collision.spheres_clear_of_voxels (boxes of voxels without an obstacle skipped by
    their occupancy_sums) against `not any(spheres_hit_voxels)` on random grids and spheres,
    some outside the grid."""
    from cluttersearch.robot.collision import (
        occupancy_sums,
        spheres_clear_of_voxels,
        spheres_hit_voxels,
    )

    rng = np.random.default_rng(5)
    origin, res = np.array([-0.2, -0.25, 0.0]), 0.01
    outcomes = set()
    for density in (0.0, 0.0005, 0.005, 0.05):
        for _ in range(40):
            obstacles = (rng.random((40, 50, 30)) < density).astype(np.uint8)
            sums = occupancy_sums(obstacles)
            assert sums[-1, -1, -1] == obstacles.sum()
            spheres = np.column_stack([rng.uniform(-0.3, 0.3, 20), rng.uniform(-0.35, 0.35, 20),
                                       rng.uniform(-0.1, 0.4, 20), rng.uniform(0.005, 0.06, 20)])
            for n in (1, 5, 20):
                s = np.ascontiguousarray(spheres[:n])
                clear = bool(spheres_clear_of_voxels(s, obstacles, sums, origin, res))
                assert clear == (not spheres_hit_voxels(s, obstacles, origin, res).any())
                outcomes.add(clear)
    assert outcomes == {True, False}


def test_paths_are_checked_with_the_fingers_as_open_as_given(arm):
    """A voxel where an open finger is, and no closed one: the configuration is valid with
    the fingers closed and not with them open, and a plan to it says so."""
    q = iiwa7.READY_CONFIGURATION.copy()
    closed, opened = arm.spheres.at(q, 0.0), arm.spheres.at(q, 0.10)
    assert np.linalg.norm(opened[:, :3] - closed[:, :3], axis=1).max() > 0.03  # fingers spread
    # the open sphere farthest outside every closed one
    gap = (np.linalg.norm(opened[:, None, :3] - closed[None, :, :3], axis=2)
           - closed[None, :, 3]).min(axis=1)
    centre = opened[np.argmax(gap)]
    assert gap.max() > 0.03
    grid = np.zeros((80, 80, 60), np.uint8)
    ijk = np.floor((centre[:3] - WALL_ORIGIN) / 0.01).astype(int)
    grid[tuple(ijk)] = 1
    assert arm.config_valid(q, grid, WALL_ORIGIN, 0.01)
    assert not arm.config_valid(q, grid, WALL_ORIGIN, 0.01, 0.10)
    start = q.copy()
    start[0] += 0.5
    path, why = arm.plan(start, q, grid, WALL_ORIGIN, 0.01, np.random.default_rng(0), 0.10)
    assert path is None and "goal configuration collides" in why
    path, _ = arm.plan(start, q, grid, WALL_ORIGIN, 0.01, np.random.default_rng(0))
    assert path is not None
