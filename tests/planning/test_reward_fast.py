"""The planner's fast reward forms against their direct references: the information term
(one z-buffer of the voxels that stay per object, the moved object drawn into a copy), the
collision count (every waypoint in one compiled call) and the batched hand spheres."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.raycast import splat_into, splat_zbuffer
from cluttersearch.planning import reward
from cluttersearch.planning.primitives import Candidate
from cluttersearch.robot.collision import sets_hitting_voxels, spheres_hit_voxels
from cluttersearch.robot.poses import tool_pose_down
from tests.planning.test_selection_and_reward import two_boxes


def _motion(rng: np.random.Generator) -> np.ndarray:
    yaw = rng.uniform(-np.pi, np.pi)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:2, 3] = rng.uniform(-0.3, 0.3, 2)
    return T


def test_information_equals_its_reference_for_many_motions():
    obs, belief, shadows = two_boxes()
    ctx = reward.build_context(belief, shadows, obs)
    rng = np.random.default_rng(3)
    values = []
    for _ in range(60):
        label = int(rng.integers(1, 3))
        cand = Candidate("slide", label, _motion(rng), [], {}, np.eye(4), True, np.zeros(2))
        fast = reward.information(ctx, cand)
        assert fast == reward.information_reference(ctx, cand)
        values.append(fast)
    assert len(set(values)) > 5  # the motions reveal different amounts


def test_a_union_z_buffer_is_the_minimum_of_its_parts():
    rng = np.random.default_rng(4)
    a = np.column_stack([rng.uniform(-0.3, 0.3, (300, 2)), rng.uniform(0.5, 1.5, 300)])
    b = np.column_stack([rng.uniform(-0.3, 0.3, (200, 2)), rng.uniform(0.5, 1.5, 200)])
    args = (200.0, 200.0, 80.0, 60.0)
    z = splat_zbuffer(a, *args, 160, 120, 0.005)
    splat_into(z, b, *args, 0.005)
    both = splat_zbuffer(np.vstack([a, b]), *args, 160, 120, 0.005)
    assert np.array_equal(z, both)
    assert np.isfinite(both).sum() > 1000


def _sphere_hits_box_grid(sphere: np.ndarray, obstacles: np.ndarray, origin: np.ndarray,
                          res: float) -> bool:
    """Direct form: the distance from the sphere's centre to each occupied voxel's box."""
    for i, j, k in np.argwhere(obstacles):
        lo = origin + np.array([i, j, k]) * res
        nearest = np.clip(sphere[:3], lo, lo + res)
        if np.sum((sphere[:3] - nearest) ** 2) < sphere[3] ** 2:
            return True
    return False


def test_sphere_kernels_equal_the_direct_distance_test():
    rng = np.random.default_rng(5)
    obstacles = (rng.random((12, 10, 8)) < 0.05).astype(np.uint8)
    origin, res = np.array([-0.06, -0.05, 0.0]), 0.01
    sets = np.concatenate([rng.uniform([-0.08, -0.07, -0.02], [0.08, 0.07, 0.1], (40, 6, 3)),
                           rng.uniform(0.002, 0.02, (40, 6, 1))], axis=2)
    expected = np.array([[_sphere_hits_box_grid(s, obstacles, origin, res) for s in one]
                         for one in sets])
    assert 0 < expected.sum() < expected.size
    for w, one in enumerate(sets):
        assert np.array_equal(spheres_hit_voxels(one, obstacles, origin, res), expected[w])
    assert sets_hitting_voxels(sets, obstacles, origin, res) == int(expected.any(1).sum())


def test_collision_count_equals_one_waypoint_at_a_time():
    obs, belief, shadows = two_boxes()
    obstacles = reward.obstacles_except(belief, 2)
    rng = np.random.default_rng(6)
    sets = [np.column_stack([rng.uniform([0.0, -0.1, 0.0], [0.15, 0.1, 0.2], (8, 3)),
                             np.full(8, 0.02)]) for _ in range(50)]
    fast = reward.count_colliding(np.stack(sets), obstacles, belief)
    assert fast == reward.count_colliding_reference(sets, obstacles, belief) > 0
    assert reward.count_colliding([], obstacles, belief) == 0


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.9])
def test_batched_hand_spheres_equal_one_pose_at_a_time(yaw):
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    poses = [tool_pose_down((0.1 * k, -0.05 * k, 0.02 * k), yaw + 0.1 * k) for k in range(7)]
    batched = planner.hand_sphere_sets(poses)
    assert np.array_equal(batched, np.stack([planner.hand_spheres(p) for p in poses]))
    assert planner.hand_sphere_sets([]).shape == (0, len(batched[0]), 4)


def test_batched_tool_poses_equal_one_at_a_time():
    from cluttersearch.robot.poses import tool_poses_down

    rng = np.random.default_rng(7)
    positions = rng.uniform(-0.5, 0.5, (40, 3))
    yaws = rng.uniform(-4.0, 4.0, 40)
    batched = tool_poses_down(positions, yaws)
    assert np.array_equal(batched, np.stack([tool_pose_down(p, y)
                                             for p, y in zip(positions, yaws, strict=True)]))
    from cluttersearch.robot.poses import tool_poses_down_at

    for yaw in (0.0, -2.3, 1.7):
        at_once = tool_poses_down_at(list(positions), yaw)
        assert len(at_once) == 40 and all(
            np.array_equal(a, tool_pose_down(p, yaw)) for a, p in zip(at_once, positions,
                                                                      strict=True))
    assert tool_poses_down_at([], 0.3) == []


def test_an_arms_first_pose_reach_is_remembered_and_the_same():
    """ArmPlanner.first_pose answers as ArmReach.solve, once per pose (a copy each time), and
    forgets everything past FIRST_POSE_MEMO poses."""
    from cluttersearch.planning import planner as planner_module
    from cluttersearch.planning.planner import ArmPlanner
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.robot.rrt import RRTConfig

    robot = dual_iiwa7()
    arm = ArmPlanner(robot, robot.arms[0], RRTConfig())
    calls = []
    solve = arm.reach.solve
    arm.reach.solve = lambda pose: calls.append(1) or solve(pose)
    near, far = tool_pose_down((0.0, -0.3, 0.15), 0.4), tool_pose_down((0.0, -3.0, 0.15), 0.4)
    first = arm.first_pose(near)
    assert first is not None and np.array_equal(first, solve(near))
    first[:] = 0.0  # a caller's change does not reach the memo
    assert np.array_equal(arm.first_pose(near), solve(near)) and len(calls) == 1
    assert arm.first_pose(far) is None and arm.first_pose(far) is None and len(calls) == 2
    old = planner_module.FIRST_POSE_MEMO
    planner_module.FIRST_POSE_MEMO = 2
    try:
        arm.first_pose(tool_pose_down((0.05, -0.3, 0.15), 0.4))  # the third: memo cleared
        assert len(arm._first) == 1 and len(calls) == 3
    finally:
        planner_module.FIRST_POSE_MEMO = old


def test_information_of_the_seen_part_leaves_completed_voxels_standing():
    """Without completed voxels it is the information term; with the object's back marked
    completed, the back stays and still occludes, so moving the object reveals less (over
    the motions: one may reveal a little more, its moved part covering less where it lands)."""
    obs, belief, shadows = two_boxes()
    rng = np.random.default_rng(5)
    motions = [(int(rng.integers(1, 3)), _motion(rng)) for _ in range(30)]
    ctx = reward.build_context(belief, shadows, obs)
    plain = []
    for label, T in motions:
        cand = Candidate("slide", label, T, [], {}, np.eye(4), True, np.zeros(2))
        plain.append(reward.information_reference(ctx, cand))
        assert reward.information_of_seen_part(ctx, cand) == plain[-1]
    for label in (1, 2):  # the far half of each box: completion's guess
        voxels = belief.object_voxels[label]
        back = voxels[voxels[:, 1] >= np.median(voxels[:, 1])]
        belief.completed[tuple(back.T)] = True
    ctx = reward.build_context(belief, shadows, obs)
    seen_part = []
    for label, T in motions:
        cand = Candidate("slide", label, T, [], {}, np.eye(4), True, np.zeros(2))
        seen_part.append(reward.information_of_seen_part(ctx, cand))
    assert sum(seen_part) < 0.9 * sum(plain)
