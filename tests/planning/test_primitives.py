"""Each primitive moves an object the commanded way in a one-object scene."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import compute_shadows
from cluttersearch.perception.segmenters import OracleSegmenter
from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
from cluttersearch.planning.primitives import make_pick, make_push, make_slide
from cluttersearch.planning.prism import object_prism, prism_grasps
from cluttersearch.world.scene import parse_scene
from cluttersearch.world.sim import SimReferee, SimWorld
from tests.conftest import scene_dict


def one_box_world(physics: str = "sleep"):
    data = scene_dict(
        camera={"depth_noise": "none"},
        target={"shape": "box", "size": [0.06, 0.06, 0.12], "color": [200, 40, 40],
                "position": [0.0, 0.05]})
    scene = parse_scene(data)
    world = SimWorld(scene, np.random.default_rng(0), physics=physics)
    obs = world.observe()
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    belief = integrate(Belief(grid), obs, OracleSegmenter().segment(obs))
    shadows = compute_shadows(belief, obs)
    planner = ActionPlanner(scene.robot.build(), scene.workspace, PlannerConfig())
    label = world.target_label
    prism = object_prism(grid.centers(belief.object_voxels[label]), grid.resolution)
    return scene, world, obs, belief, shadows, planner, label, prism


def run(world, planner, cand, belief, obs, shadows):
    from cluttersearch.planning import reward

    ctx = reward.build_context(belief, shadows, obs)
    occupied = (belief.labels > 0).astype(np.uint8)
    feasible, why = planner._feasible(cand, belief, occupied)
    assert feasible, why
    arm, phases = feasible[0]
    terms = planner._score(cand, ctx, belief, arm, phases)
    g = belief.grid
    approach, why = arm.motion.plan(obs.joint_positions[arm.name], phases[0][0], occupied,
                                    g.origin, g.resolution, np.random.default_rng(0))
    assert approach is not None, why
    action = planner._action(cand, terms, arm, approach, phases, belief)
    world.execute(action)
    return action


def first_feasible(make, planner, belief, occupied, obs, tries=40):
    for i in range(tries):
        cand = make(np.random.default_rng(i))
        if planner._feasible(cand, belief, occupied)[0]:
            return cand
    pytest.fail("no feasible candidate")


@pytest.mark.parametrize("physics", ["sleep", "awake"])
def test_push_moves_the_object_along_the_push(physics):
    """Also: with sleeping bodies, the hand wakes the box it pushes."""
    scene, world, obs, belief, shadows, planner, label, prism = one_box_world(physics)
    start = world.object_states()[0].position.copy()
    occupied = (belief.labels > 0).astype(np.uint8)
    cand = first_feasible(lambda r: make_push(label, prism, r), planner, belief, occupied, obs)
    run(world, planner, cand, belief, obs, shadows)
    moved = world.object_states()[0].position - start
    direction = np.deg2rad(cand.parameters["direction_deg"])
    along = moved[:2] @ np.array([np.cos(direction), np.sin(direction)])
    assert along > 0.03, moved


def test_slide_moves_the_object_toward_the_goal():
    scene, world, obs, belief, shadows, planner, label, prism = one_box_world()
    start = world.object_states()[0].position.copy()
    grasp = prism_grasps(prism, 0.14)[0]
    occupied = (belief.labels > 0).astype(np.uint8)
    cand = first_feasible(lambda r: make_slide(label, prism, grasp, scene.workspace, r),
                          planner, belief, occupied, obs)
    run(world, planner, cand, belief, obs, shadows)
    end = world.object_states()[0].position
    goal = np.array(cand.parameters["goal"])
    assert np.linalg.norm(end[:2] - goal) < 0.5 * np.linalg.norm(start[:2] - goal)


def test_pick_lifts_the_target():
    scene, world, obs, belief, shadows, planner, label, prism = one_box_world()
    grasp = prism_grasps(prism, 0.14)[0]
    occupied = (belief.labels > 0).astype(np.uint8)
    cand = first_feasible(lambda r: make_pick(label, prism, grasp, scene.workspace, r, True),
                          planner, belief, occupied, obs)
    run(world, planner, cand, belief, obs, shadows)
    assert SimReferee(world).target_lifted()


def test_agent_config_defaults_are_the_papers():
    cfg = AgentConfig()
    assert cfg.planner.push_samples == 25 and cfg.planner.slide_samples == 25
    assert cfg.planner.tau_greedy == 0.9 and cfg.detector.tau_target == 0.5
    assert cfg.planner.weights == (1 / 2000, 1.0, 3.0, -5.0)
    assert cfg.resolution == 0.01


def test_a_target_pick_recovers_by_letting_go_and_going_home():
    """After a target Pick the arm holds the target up; its recovery (run when the pick did
    not lift the target) opens the hand there and parks the arm, so the next plan starts at
    home and nothing stays in the hand."""
    scene, world, obs, belief, shadows, planner, label, prism = one_box_world()
    belief.target_label = label
    grasp = prism_grasps(prism, 0.14)[0]
    occupied = (belief.labels > 0).astype(np.uint8)
    cand = first_feasible(lambda r: make_pick(label, prism, grasp, scene.workspace, r, True),
                          planner, belief, occupied, obs)
    action = run(world, planner, cand, belief, obs, shadows)
    assert action.is_target and SimReferee(world).target_lifted()
    assert [s.label for s in action.recover] == ["release", "return-home"]
    world.execute(action.recovery())
    parked = scene.robot.build().arm(action.arm).parked_q
    np.testing.assert_allclose(world.joint_positions()[action.arm], parked, atol=0.05)
    assert not SimReferee(world).target_lifted()  # let go: it fell back to the table
    assert world.held_labels() == set()


def test_sleeping_physics_starts_from_the_same_settled_scene_and_rests_still():
    import mujoco

    _, sleeping, *_ = one_box_world("sleep")
    _, awake, *_ = one_box_world("awake")
    assert np.array_equal(sleeping.data.qpos, awake.data.qpos)  # the first settle is shared
    assert sleeping.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    assert not awake.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    before = sleeping.object_states()[0].position.copy()
    sleeping._settle(1.0)
    assert np.linalg.norm(sleeping.object_states()[0].position - before) < 1e-4
    with pytest.raises(ValueError, match="physics 'fast'"):
        SimWorld(sleeping.scene, np.random.default_rng(0), physics="fast")
