"""Each primitive moves an object the commanded way in a one-object scene; a push starts
near the object and turns only away from the camera."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import compute_shadows
from cluttersearch.perception.segmenters import OracleSegmenter
from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
from cluttersearch.planning.primitives import (
    PUSH_BACKOFF,
    PUSH_START_CLEARANCE,
    PUSH_STEP,
    make_pick,
    make_push,
    make_slide,
    push_candidate,
)
from cluttersearch.planning.prism import Prism, object_prism, prism_grasps
from cluttersearch.world.scene import parse_scene
from cluttersearch.world.settings import SimulationConfig
from cluttersearch.world.sim import SimReferee, SimWorld
from tests.conftest import scene_dict


def one_box_world(physics: str = "sleep", first_settle: str = "sleep"):
    data = scene_dict(
        camera={"depth_noise": "none"},
        target={"shape": "box", "size": [0.06, 0.06, 0.12], "color": [200, 40, 40],
                "position": [0.0, 0.05]})
    scene = parse_scene(data)
    world = SimWorld(scene, np.random.default_rng(0), physics=physics,
                     simulation=SimulationConfig(first_settle=first_settle))
    obs = world.observe()
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    belief = integrate(Belief(grid), obs, OracleSegmenter().segment(obs))
    shadows = compute_shadows(belief, obs)
    planner = ActionPlanner(scene.robot.build(), scene.workspace, PlannerConfig())
    label = world.target_label
    prism = object_prism(grid.centers(belief.object_voxels[label]), grid.voxel_size)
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
                                    g.origin, g.voxel_size, np.random.default_rng(0))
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
    assert cfg.voxel_size == 0.01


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

    _, sleeping, *_ = one_box_world("sleep", first_settle="awake")
    _, awake, *_ = one_box_world("awake", first_settle="awake")
    assert np.array_equal(sleeping.data.qpos, awake.data.qpos)  # the first settle is shared
    assert sleeping.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    assert not awake.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    before = sleeping.object_states()[0].position.copy()
    sleeping._settle(1.0)
    assert np.linalg.norm(sleeping.object_states()[0].position - before) < 1e-4
    with pytest.raises(ValueError, match="physics 'fast'"):
        SimWorld(sleeping.scene, np.random.default_rng(0), physics="fast")


def _box_prism(cx: float, cy: float, half_x: float, half_y: float, top: float = 0.1) -> Prism:
    hull = np.array([[cx - half_x, cy - half_y], [cx + half_x, cy - half_y],
                     [cx + half_x, cy + half_y], [cx - half_x, cy + half_y]])
    return Prism(hull, 0.0, top)


@pytest.mark.parametrize("half", [0.02, 0.06, 0.25])
def test_a_near_push_start_ends_where_the_papers_push_ends(half):
    """The hand comes down PUSH_START_CLEARANCE (up to one step more) behind the hull, on
    the paper's stroke, ends where it ends and predicts the same displacement; a box wider
    than PUSH_BACKOFF behind its centroid gets a start outside it."""
    prism = _box_prism(0.1, 0.0, half, 0.04)
    angle, steps = 0.0, 17  # along +x: the hull lies `half` behind the centroid
    paper = push_candidate(3, prism, angle, steps, near_start=False)
    near = push_candidate(3, prism, angle, steps)
    np.testing.assert_allclose(near.phases[2].poses[-1][:3, 3], paper.phases[2].poses[-1][:3, 3],
                               atol=1e-9)
    assert near.parameters["predicted_displacement_m"] == pytest.approx(
        paper.parameters["predicted_displacement_m"])
    gap = (0.1 - half) - near.parameters["start"][0]  # start to the hull, along the push
    assert PUSH_START_CLEARANCE - 1e-9 <= gap < PUSH_START_CLEARANCE + PUSH_STEP + 1e-9
    assert paper.parameters["start"][0] == pytest.approx(0.1 - PUSH_BACKOFF)
    assert near.parameters["stroke_steps"] == len(near.phases[2].poses)


def test_sideways_pushes_turn_away_from_the_camera_only():
    """Turned sideways pushes point 90 - turn_deg to 90 degrees from the viewing ray, pushing
    along it (the hand starts on the camera's side); turn 0 is exactly sideways."""
    prism = _box_prism(0.0, 0.0, 0.03, 0.03)
    camera = np.array([0.85, 0.0])
    ray = -camera / np.linalg.norm(camera)  # camera to the object
    rng = np.random.default_rng(0)
    for turn, lo in ((0.0, 90.0), (45.0, 45.0)):
        angles = []
        for _ in range(200):
            cand = make_push(1, prism, rng, camera, None, "sideways", True, turn)
            a = np.deg2rad(cand.parameters["direction_deg"])
            d = np.array([np.cos(a), np.sin(a)])
            angles.append(np.rad2deg(np.arccos(np.clip(d @ ray, -1, 1))))
            start = np.asarray(cand.parameters["start"][:2])
            assert (start - prism.centroid_xy) @ (camera - prism.centroid_xy) >= -1e-9
        assert min(angles) >= lo - 1e-6 and max(angles) <= 90.0 + 1e-6
        if turn:
            assert min(angles) < lo + 5.0  # the whole range is drawn


def test_a_mirrored_sideways_push_goes_to_the_other_side_as_far_from_the_ray():
    """sideways_mirror keeps the angle to the viewing ray and flips the side."""
    from cluttersearch.planning.primitives import sideways_mirror

    camera = np.array([0.85, 0.1])
    through = np.array([-0.1, 0.2])
    ray = (through - camera) / np.linalg.norm(through - camera)
    for angle in np.deg2rad([100.0, 60.0, -75.0, 170.0]):
        mirror = sideways_mirror(float(angle), camera, through)
        d = np.array([np.cos(angle), np.sin(angle)])
        m = np.array([np.cos(mirror), np.sin(mirror)])
        assert m @ ray == pytest.approx(d @ ray)
        cross = ray[0] * d[1] - ray[1] * d[0]
        assert ray[0] * m[1] - ray[1] * m[0] == pytest.approx(-cross)


@pytest.mark.parametrize("margin", [0.0, 0.03, 0.1])
def test_a_capped_push_moves_its_object_at_most_its_extent_plus_the_margin(margin):
    """capped_push cuts the stroke (same start, same heading) until the predicted
    displacement is within the cap, and changes nothing when the paper's is already."""
    from cluttersearch.planning.primitives import capped_push

    prism = _box_prism(0.1, 0.0, 0.03, 0.04)
    angle, steps = 0.0, 20
    full = push_candidate(3, prism, angle, steps)
    lo, hi = prism.extent_along(np.array([1.0, 0.0]))
    cap = hi - lo + margin
    cut = capped_push(3, prism, angle, steps, True, cap)
    assert cut.parameters["predicted_displacement_m"] <= cap + 1e-9
    assert cut.parameters["start"] == full.parameters["start"]
    assert cut.parameters["direction_deg"] == full.parameters["direction_deg"]
    if full.parameters["predicted_displacement_m"] > cap:
        assert cut.parameters["stroke_steps"] < full.parameters["stroke_steps"]
        # one step more would exceed the cap: the stroke is cut no shorter than needed
        longer = push_candidate(3, prism, angle, cut.parameters["steps"] + 1)
        assert longer.parameters["predicted_displacement_m"] > cap
    big = capped_push(3, prism, angle, steps, True, 10.0)
    assert big.parameters == full.parameters


def test_push_side_clearer_keeps_the_side_that_sweeps_less_hidden_space(monkeypatch):
    """With push_side "clearer" each sampled sideways push is the one of it and its mirror
    whose hand and object sweep fewer hidden voxels (reward.sweep), the other kept for the
    planner's fallback pass, both saying both counts; "drawn" keeps the push as sampled."""
    from dataclasses import replace

    from cluttersearch.planning import reward

    scene, world, obs, belief, shadows, planner, label, prism = one_box_world()
    camera = obs.camera_position[:2]
    # pretend hidden space lies on the +y side: a push heading there sweeps 50 voxels
    monkeypatch.setattr(reward, "sweep", lambda ctx, cand: 50 if np.sin(np.deg2rad(
        cand.parameters["direction_deg"])) > 0 else 5)
    ctx = object()
    rng = np.random.default_rng(3)
    planner.config = replace(planner.config, push_side="clearer")
    sides = set()
    for _ in range(20):
        drawn = make_push(label, prism, rng, camera, None, "sideways", True, 0.0)
        sides.add(np.sign(np.sin(np.deg2rad(drawn.parameters["direction_deg"]))))
        kept, other = planner._sided_and_cut(drawn, prism, camera, None, ctx)
        assert np.sin(np.deg2rad(kept.parameters["direction_deg"])) < 0
        assert np.sin(np.deg2rad(other.parameters["direction_deg"])) > 0
        assert kept.parameters["side_swept"] == [5, 50]
        assert other.parameters["side_swept"] == [50, 5]
        assert kept.parameters["steps"] == other.parameters["steps"] == drawn.parameters["steps"]
    assert sides == {-1.0, 1.0}  # both sides were drawn
    planner.config = replace(planner.config, push_side_min_swept=60)  # 50 is too few to turn
    for _ in range(10):
        drawn = make_push(label, prism, rng, camera, None, "sideways", True, 0.0)
        kept, other = planner._sided_and_cut(drawn, prism, camera, None, ctx)
        assert kept.parameters["direction_deg"] == drawn.parameters["direction_deg"]
    planner.config = replace(planner.config, push_side="drawn")
    assert planner._sided_and_cut(drawn, prism, camera, None, ctx) == (drawn, None)
    with pytest.raises(ValueError, match="push_side_min_swept"):
        PlannerConfig(push_side_min_swept=-1)
    with pytest.raises(ValueError, match="push_side"):
        PlannerConfig(push_side="left")
    with pytest.raises(ValueError, match="push_reveal_margin"):
        PlannerConfig(push_reveal_margin=-0.1)


def test_seen_grasps_gives_an_object_completed_too_wide_to_grasp_its_sensed_prism_s_grasps():
    """An object seen 4 cm wide that completion fills out to 30 cm admits no grasp of its
    prism; with seen_grasps its Slides grasp its sensed part, and a grasp of it is planned
    where the sensed part stands (the Slide moving the whole object)."""
    from dataclasses import replace

    from cluttersearch.mapping.belief import Belief
    from cluttersearch.mapping.shadows import Shadows
    from cluttersearch.planning.selection import ObjectSelector

    scene, world, obs, _, _, planner, _, _ = one_box_world()
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    belief = Belief(grid)
    i, j, _ = grid.index_of(np.array([[0.0, 0.0, 0.0]]))[0]
    seen = np.array([(a, b, c) for a in range(i - 2, i + 2) for b in range(j - 2, j + 2)
                     for c in range(0, 10)])
    wide = np.array([(a, b, c) for a in range(i - 2, i + 28) for b in range(j - 15, j + 15)
                     for c in range(0, 10)])
    belief.labels[tuple(wide.T)] = 1
    belief.observed[tuple(seen.T)] = True
    belief.log_odds[tuple(seen.T)] = 5.0
    belief.completed[tuple(wide.T)] = True
    belief.completed[tuple(seen.T)] = False
    belief.object_voxels = {1: wide}
    shadow = np.array([(a, b, 12) for a in range(i + 30, i + 33) for b in range(j, j + 3)])
    shadows = Shadows(shadow, np.full(len(shadow), 1, np.int32))
    slides = {}
    for on in (False, True):
        planner.config = replace(planner.config, seen_grasps=on, push_samples=0,
                                 slide_samples=4)
        prisms = planner.prisms(belief)
        slides[on] = planner._sample_candidates(ObjectSelector(belief, shadows), prisms,
                                                np.random.default_rng(0))
    assert slides[False] == []
    assert slides[True] and all(c.primitive == "slide" for c in slides[True])
    assert all(c.parameters["seen_grasp"] for c in slides[True])
    planner._no_seen_grasps = {1}  # a Slide on its sensed part moved nothing: no more
    assert planner._sample_candidates(ObjectSelector(belief, shadows), planner.prisms(belief),
                                      np.random.default_rng(0)) == []
    for cand in slides[True]:
        grasp = np.asarray(cand.parameters["grasp"][:2])
        assert np.linalg.norm(grasp - grid.centers(np.array([[i, j, 0]]))[0, :2]) < 0.04



def test_seen_grasps_close_across_the_camera_s_view_only():
    """A sensed-part grasp takes the width the camera saw: with the camera at -x, a grasp
    closing along y (across the ray) is kept and one closing along x (the depth completion
    guesses) is not; without a camera position both are kept."""
    from cluttersearch.planning.planner import across_view
    from cluttersearch.planning.prism import Grasp, object_prism

    prism = object_prism(np.array([[x, y, 0.05] for x in (0.0, 0.01) for y in (0.0, 0.01)]),
                         0.01)
    along_y = Grasp(np.array([0.005, 0.005, 0.06]), np.pi / 2, 0.02, 0.02)
    along_x = Grasp(np.array([0.005, 0.005, 0.06]), 0.0, 0.02, 0.02)
    tilted = Grasp(np.array([0.005, 0.005, 0.06]), np.deg2rad(65.0), 0.02, 0.02)
    camera = np.array([-1.0, 0.005])
    assert across_view(along_y, prism, camera) and across_view(tilted, prism, camera)
    assert not across_view(along_x, prism, camera)
    assert across_view(along_x, prism, None)


def test_push_side_inward_keeps_the_side_heading_toward_the_workspace_centre():
    """With push_side "inward" each sampled sideways push of an object near the table's +y
    edge is the one of it and its mirror that heads toward the workspace's centre (-y), the
    other kept for the fallback pass; near the -y edge the other way."""
    from dataclasses import replace

    from cluttersearch.planning.prism import object_prism

    scene, world, obs, belief, shadows, planner, label, _ = one_box_world()
    camera = obs.camera_position[:2]
    planner.config = replace(planner.config, push_side="inward")
    rng = np.random.default_rng(5)
    centre_y = sum(planner.workspace.y) / 2
    for y, sign in ((centre_y + 0.3, -1.0), (centre_y - 0.3, 1.0)):
        cube = np.array([[x, y + dy, z] for x in (0.0, 0.03) for dy in (0.0, 0.03)
                         for z in (0.02, 0.08)])
        prism = object_prism(cube, 0.01)
        sides = set()
        for _ in range(20):
            drawn = make_push(label, prism, rng, camera, None, "sideways", True, 0.0)
            sides.add(np.sign(np.sin(np.deg2rad(drawn.parameters["direction_deg"]))))
            kept, other = planner._sided_and_cut(drawn, prism, camera, None, None)
            assert np.sign(np.sin(np.deg2rad(kept.parameters["direction_deg"]))) == sign
            assert np.sign(np.sin(np.deg2rad(other.parameters["direction_deg"]))) == -sign
            assert kept.parameters["steps"] == drawn.parameters["steps"]
        assert sides == {-1.0, 1.0}  # both sides were drawn
