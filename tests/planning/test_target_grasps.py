"""The target's grasps come from its known shape; a failed target Pick is never repeated
unchanged; pushes go sideways to the camera's viewing ray."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.planning.planner import finger_spheres
from cluttersearch.planning.primitives import grasp_opening, make_push
from cluttersearch.planning.prism import ball_grasps, object_prism


def test_ball_grasps_close_across_the_equator_at_full_width():
    centre = np.array([0.1, -0.2, 0.0475])
    grasps = ball_grasps(centre, 0.0475, 0.14)
    assert len(grasps) == 12  # every 30 degrees: a closing line and its opposite wrist turn
    yaws = sorted(g.yaw for g in grasps)
    assert yaws[0] == 0.0 and np.allclose(np.diff(yaws), np.pi / 6)
    for g in grasps:
        assert np.allclose(g.position[:2], centre[:2]) and g.width == pytest.approx(0.095)
        assert grasp_opening(g) == pytest.approx(0.135)
    assert ball_grasps(centre, 0.065, 0.14) == []  # wider than the gripper opens


def test_finger_spheres_straddle_the_ball_outside_it():
    centre = np.array([0.0, 0.0, 0.0475])
    g = ball_grasps(centre, 0.0475, 0.14)[0]
    spheres = finger_spheres(g, grasp_opening(g))
    assert spheres.shape == (6, 4)
    gap = np.linalg.norm(spheres[:, :2] - centre[:2], axis=1) - spheres[:, 3]
    assert np.all(gap > 0.0475 - 0.012)  # the open fingers stay clear of the ball's equator
    assert np.all(spheres[:, 2] - spheres[:, 3] > 0)  # and of the table


def test_pushes_go_sideways_to_the_viewing_ray_through_the_shadow_point():
    voxels = np.array([[x, y, z] for x in (0.0, 0.01) for y in (0.0, 0.01) for z in (0.05,)])
    prism = object_prism(voxels, 0.01)
    camera = np.array([1.0, 0.0])
    shadow = np.array([-0.1, 0.05, 0.05])
    ray = shadow[:2] - camera
    ray /= np.linalg.norm(ray)
    sides = set()
    for seed in range(20):
        cand = make_push(1, prism, np.random.default_rng(seed), camera, shadow)
        angle = np.deg2rad(cand.parameters["direction_deg"])
        d = np.array([np.cos(angle), np.sin(angle)])
        assert abs(d @ ray) < 1e-9
        sides.add(round(float(ray[0] * d[1] - ray[1] * d[0])))
    assert sides == {-1, 1}  # both sides are drawn
    uniform = [make_push(1, prism, np.random.default_rng(s), camera, shadow, "uniform")
               for s in range(20)]
    assert max(abs(np.cos(np.deg2rad(c.parameters["direction_deg"])) * ray[0]
                   + np.sin(np.deg2rad(c.parameters["direction_deg"])) * ray[1])
               for c in uniform) > 0.5


def test_a_failed_target_pick_rules_out_its_grasp_and_then_the_detection():
    from cluttersearch.agent import AgentConfig, make_agent
    from cluttersearch.perception.target_shape import TargetShape
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.types import Action, RewardTerms
    from cluttersearch.world.scene import Workspace

    agent = make_agent("baseline", Workspace(), dual_iiwa7(), AgentConfig(),
                       TargetShape((0.095,) * 3, 0.0475))
    centre = np.array([0.0, 0.1, 0.0475])
    grasps = ball_grasps(centre, 0.0475, 0.14)
    def yaws(gs):
        return [g.yaw for g in gs]

    assert yaws(agent._untried(grasps, centre)) == yaws(grasps)
    for k, failed_yaw in enumerate((0.0, 90.0)):  # two failed Picks, 90 degrees apart
        action = Action("pick", 5, {"ball_centre": centre.tolist(),
                                    "grasp_yaw_deg": failed_yaw},
                        RewardTerms(0, 0, 0, 0, 0), is_target=True)
        agent.will_execute(action, {5: 5})
        agent._note_failed_pick()
        left = yaws(agent._untried(grasps, centre + [0.005, 0, 0]))
        # each rules out its closing line within 35 degrees, both wrist turns: 6 of 12
        assert len(left) == 12 - 6 * (k + 1)
        assert all(abs((y - np.deg2rad(failed_yaw) + np.pi / 2) % np.pi - np.pi / 2)
                   > np.deg2rad(35) for y in left)
    assert yaws(agent._untried(grasps, centre + [0.05, 0, 0])) == yaws(grasps)  # it moved


def test_spare_target_drops_pushes_and_slides_through_the_visible_target():
    from cluttersearch.mapping.belief import Belief
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.planning.primitives import push_candidate
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    grid = VoxelGrid.over_box((-0.4, -0.6, -0.02), (0.4, 0.6, 0.5), 0.01)
    belief = Belief(grid)

    def block(x, y, half):
        i, j = grid.index_of(np.array([[x, y, 0.05]]))[0][:2]
        return np.array([(a, b, c) for a in range(i - half, i + half)
                         for b in range(j - half, j + half) for c in range(2, 8)])

    belief.object_voxels = {1: block(0.0, 0.0, 3), 2: block(0.0, 0.15, 4)}  # 2: the target
    belief.target_label = 2
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(spare_target=True))
    prism = object_prism(grid.centers(belief.object_voxels[1]), 0.01)
    toward = push_candidate(1, prism, np.pi / 2, 20)  # along +y, into the target
    away = push_candidate(1, prism, -np.pi / 2, 20)  # its hand starts 22.5 cm behind: there
    sideways = push_candidate(1, prism, 0.0, 20)
    assert not planner._spares(toward, belief, 2)
    assert not planner._spares(away, belief, 2)
    assert planner._spares(sideways, belief, 2)
