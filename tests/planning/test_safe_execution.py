"""Grasps whose open fingers or whose arm would hit a neighbour are infeasible, and the way
home is planned around the belief (PlannerConfig.finger_clearance, arm_clearance,
safe_return)."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.belief import Belief
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import Shadows
from cluttersearch.planning.planner import (
    FINGER_DESCENT_STEP,
    ActionPlanner,
    PlannerConfig,
    finger_spheres,
    fingers_collide,
    open_finger_spheres,
)
from cluttersearch.planning.primitives import (
    APPROACH_HEIGHT,
    grasp_opening,
    make_pick,
    slide_candidate,
)
from cluttersearch.planning.prism import Grasp, object_prism
from cluttersearch.robot.model import dual_iiwa7
from cluttersearch.robot.poses import tool_pose_down
from cluttersearch.types import Action, RewardTerms, TrajectorySegment
from cluttersearch.world.scene import Workspace

GRID = VoxelGrid.over_box((-0.4, -0.6, -0.02), (0.4, 0.6, 0.5), 0.01)


def block(x: float, y: float, half: int, top: float) -> np.ndarray:
    """(M, 3) voxels of a square column 2 half voxels wide centred at (x, y) metres, from the
    table up to `top` metres."""
    i, j = GRID.index_of(np.array([[x, y, 0.05]]))[0][:2]
    k_top = GRID.index_of(np.array([[x, y, top]]))[0][2]
    return np.array([(a, b, c) for a in range(i - half, i + half)
                     for b in range(j - half, j + half) for c in range(2, k_top)])


def belief_of(objects: dict[int, np.ndarray]) -> Belief:
    belief = Belief(GRID)
    for label, voxels in objects.items():
        belief.labels[tuple(voxels.T)] = label
        belief.log_odds[tuple(voxels.T)] = 5.0
        belief.observed[tuple(voxels.T)] = True
    belief.object_voxels = objects
    return belief


def test_open_fingers_are_checked_on_their_way_down():
    g = Grasp(np.array([0.0, 0.0, 0.05]), 0.0, 0.06, 0.06)
    spheres = open_finger_spheres(g, grasp_opening(g), APPROACH_HEIGHT)
    heights = np.arange(0.0, APPROACH_HEIGHT + 1e-9, FINGER_DESCENT_STEP)
    assert spheres.shape == (6 * len(heights), 4)
    assert np.allclose(spheres[:6], finger_spheres(g, grasp_opening(g)))
    assert np.allclose(spheres[-6:, 2] - spheres[:6, 2], heights[-1])
    # a neighbour's overhang where the right finger passes 8-12 cm above the grasp
    x = 0.0 + grasp_opening(g) / 2 + 0.006
    overhang = np.array([(i, j, k) for i, j, _ in GRID.index_of(np.array([[x, 0.0, 0.0]]))
                         for k in range(GRID.index_of(np.array([[0, 0, 0.14]]))[0][2],
                                        GRID.index_of(np.array([[0, 0, 0.18]]))[0][2])])
    obstacles = np.zeros(GRID.shape, np.uint8)
    obstacles[tuple(overhang.T)] = 1
    assert not fingers_collide(g, grasp_opening(g), obstacles, GRID)  # at the grasp: clear
    assert fingers_collide(g, grasp_opening(g), obstacles, GRID, APPROACH_HEIGHT)


@pytest.mark.parametrize("clearance", [True, False])
def test_a_slide_whose_finger_lands_on_a_neighbour_is_infeasible(clearance):
    target_box = block(0.0, -0.3, 3, 0.10)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), np.pi / 2, 0.06, 0.06)  # closing along y
    finger_y = -0.3 + grasp_opening(grasp) / 2 + 0.006
    neighbour = block(0.0, finger_y, 1, 0.09)  # low: where a finger lands, below the palm
    belief = belief_of({1: target_box, 2: neighbour})
    planner = ActionPlanner(dual_iiwa7(), Workspace(),
                            PlannerConfig(finger_clearance=clearance, arm_clearance=False))
    prism = object_prism(GRID.centers(target_box), 0.01)
    slide = slide_candidate(1, prism, grasp, np.array([0.1, -0.3]), 0.0)
    feasible, why = planner._feasible(slide, belief, (belief.labels > 0).astype(np.uint8))
    if clearance:
        assert feasible == [] and "open fingers" in why
    else:
        assert "open fingers" not in why


def test_arm_links_that_would_hit_an_object_make_a_candidate_infeasible():
    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    prism = object_prism(GRID.centers(box), 0.01)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), 0.0, 0.06, 0.06)
    slide = slide_candidate(1, prism, grasp, np.array([0.1, -0.3]), 0.0)
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    occupied = (belief.labels > 0).astype(np.uint8)
    feasible, _ = planner._feasible(slide, belief, occupied)
    assert feasible  # reachable, nothing else on the table
    arm, phases = feasible[0]
    links = ~arm.spheres.is_hand
    q = phases[0][0]
    elbow = arm.spheres.at(q)[links][-1]  # a link sphere at the first pose: put a wall there
    wall = np.array([GRID.index_of(elbow[None, :3])[0]])
    belief = belief_of({1: box, 2: wall})
    feasible, why = planner._feasible(slide, belief, (belief.labels > 0).astype(np.uint8))
    assert arm.name not in {a.name for a, _ in feasible} and "links hit an object" in why


def test_the_way_home_goes_around_the_belief_not_through_it():
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    arm = planner.arms[0]
    parked = arm.arm.parked_q
    # a start configuration above the table whose straight line home crosses a wall of voxels
    start = next(q for y in (0.3, -0.3)
                 if (q := arm.reach.solve(tool_pose_down((0.0, y, 0.25), 0.0))) is not None)
    line = np.linspace(start, parked, 40)
    middle = arm.spheres.at(line[5])  # the hand over the far side of the table, 35 cm up
    wall = np.unique(np.vstack([GRID.index_of(middle[:, :3] + d) for d in
                                np.array(np.meshgrid(*[[-0.02, 0, 0.02]] * 3)).reshape(3, -1).T]),
                     axis=0)
    inside = np.all((wall >= 0) & (wall < np.array(GRID.shape)), axis=1)
    belief = belief_of({1: wall[inside]})
    assert not all(arm.motion.config_valid(q, (belief.labels > 0).astype(np.uint8), GRID.origin,
                                           GRID.voxel_size) for q in line)
    action = Action("push", 2, {}, RewardTerms(0, 0, 0, 0, 0),
                    [TrajectorySegment(np.array([start, parked]), None, "return-home")],
                    arm=arm.name)
    how = planner.plan_home(action, belief, Shadows(np.zeros((0, 3), np.int64),
                                                    np.zeros(0, np.int32)),
                            np.random.default_rng(0))
    assert how == "around objects and hidden space" and action.parameters["home_path"] == how
    path = action.segments[0].joint_path
    assert np.allclose(path[0], start) and np.allclose(path[-1], parked) and len(path) > 2
    occupied = (belief.labels > 0).astype(np.uint8)
    assert all(arm.motion.config_valid(q, occupied, GRID.origin, GRID.voxel_size)
               for q in path[1:])


def test_a_target_out_of_reach_is_pushed_toward_the_centre(monkeypatch):
    ball = block(0.1, 0.45, 4, 0.095)
    belief = belief_of({1: block(-0.1, 0.0, 3, 0.10), 2: ball})
    belief.target_label = 2
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    tried = []

    def try_exact(cand, *args):
        tried.append(cand)
        if cand.primitive == "pick":
            return None, "left arm: first pose unreachable; right arm: first pose unreachable"
        return ("pushed", cand), ""

    monkeypatch.setattr(planner, "_try_exact", try_exact)
    monkeypatch.setattr(planner, "_best_feasible", lambda *args: None)
    monkeypatch.setattr("cluttersearch.planning.reward.build_context", lambda *args: None)
    shadows = Shadows(np.zeros((0, 3), np.int64), np.zeros(0, np.int32))
    obs = type("Obs", (), {"joint_positions": {}, "camera_position": np.array([0.85, 0, 0.75])})
    result = planner._plan(belief, shadows, obs, np.random.default_rng(0))
    assert "out of reach: pushed" in result.reason
    push = result.action[1]
    assert push.primitive == "push" and push.label == 2 and push.parameters["steps"] == 15
    centroid = GRID.centers(ball).mean(axis=0)[:2]
    toward = -centroid / np.linalg.norm(centroid)  # the workspace's centre is the origin
    d = np.deg2rad(push.parameters["direction_deg"])
    assert np.dot([np.cos(d), np.sin(d)], toward) > 0.99
    assert all(c.primitive == "pick" for c in tried[:-1])

    monkeypatch.setattr(planner.config, "push_unreachable_target", False)
    tried.clear()
    planner._plan(belief, shadows, obs, np.random.default_rng(0))
    assert not any(c.primitive == "push" and c.label == 2 for c in tried)


def test_when_nothing_clears_the_contact_checks_it_plans_again_without_them(monkeypatch):
    from cluttersearch.planning.planner import PlanResult

    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(safe_return=False))
    calls = []

    def plan_once(*args):
        calls.append(planner._contact_checks and planner._fingers_checked())
        return PlanResult("slide object 1" if len(calls) == 2 else None, "no feasible action")

    monkeypatch.setattr(planner, "_plan", plan_once)
    result = planner.plan(None, None, None, np.random.default_rng(0))
    assert calls == [True, False] and planner._contact_checks  # restored afterwards
    assert result.action == "slide object 1" and "without the open-finger" in result.reason
    assert "with the open-finger and arm-link checks: no feasible action" in result.notes[0]
    calls.clear()
    planner.config.finger_clearance = planner.config.arm_clearance = False
    planner.plan(None, None, None, np.random.default_rng(0))
    assert calls == [False]  # the checks off: planned once


def test_a_slide_that_moved_nothing_is_not_repeated_at_its_grasp():
    from cluttersearch.agent import make_agent

    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    agent = make_agent("baseline", Workspace(), dual_iiwa7())
    prism = object_prism(GRID.centers(box), 0.01)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), 0.0, 0.06, 0.06)
    slide = slide_candidate(1, prism, grasp, np.array([0.1, -0.3]), 0.0)
    action = Action("slide", 1, dict(slide.parameters), RewardTerms(0, 0, 0, 0, 0))
    agent.will_execute(action, {1: 1}, belief)
    agent._note_futile_slide(belief.labels)  # the next frame shows the box where it was
    assert len(agent._futile_grasps) == 1
    agent.planner._futile = np.array(agent._futile_grasps)
    assert agent.planner._is_futile(grasp)
    assert not agent.planner._is_futile(Grasp(np.array([0.0, -0.25, 0.08]), 0.0, 0.06, 0.06))
    agent.will_execute(action, {1: 1}, belief)
    agent._note_futile_slide(np.zeros_like(belief.labels))  # it has gone: the slide worked
    assert len(agent._futile_grasps) == 1
    assert agent._no_seen_grasps == set()  # a grasp of its prism, not of a sensed part
    seen_part = Action("slide", 1, {**slide.parameters, "seen_grasp": True},
                       RewardTerms(0, 0, 0, 0, 0))
    agent.will_execute(seen_part, {1: 7}, belief)
    agent._note_futile_slide(belief.labels)
    assert agent._no_seen_grasps == {7}  # object 7's sensed part does not carry it


def test_a_push_that_moved_its_object_too_little_is_not_repeated():
    """AgentConfig.avoid_futile_pushes: the next frame's segment of the pushed object (same
    id) moved 1 cm of a predicted 8.7: its start and direction are remembered, and a push
    from there the same way (not one turned 90 degrees, or started 10 cm away) is refused;
    a push that moved it 8 cm is not remembered; off, nothing is."""
    from cluttersearch.agent import AgentConfig, make_agent
    from cluttersearch.planning.primitives import push_candidate

    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    prism = object_prism(GRID.centers(box), 0.01)
    push = push_candidate(1, prism, 0.0, 18)  # along +x
    predicted = push.parameters["predicted_displacement_m"]
    assert predicted > 0.05
    action = Action("push", 1, dict(push.parameters), RewardTerms(0, 0, 0, 0, 0))

    def after(shift_m: float) -> dict[int, np.ndarray]:
        return {4: box + [int(round(shift_m / 0.01)), 0, 0]}  # frame label 4

    for on, shift, remembered in ((True, 0.01, 1), (True, 0.08, 0), (False, 0.01, 0)):
        agent = make_agent("baseline", Workspace(), dual_iiwa7(),
                           AgentConfig(avoid_futile_pushes=on))
        agent.will_execute(action, {1: 7}, belief)
        agent._note_futile_push(after(shift), {4: 7})
        assert len(agent._futile_pushes) == remembered, (on, shift)
    agent = make_agent("baseline", Workspace(), dual_iiwa7(),
                       AgentConfig(avoid_futile_pushes=True))
    agent.will_execute(action, {1: 7}, belief)
    agent._note_futile_push(after(0.01), {4: 9})  # another object: this one is not in view
    assert agent._futile_pushes == []
    agent.will_execute(action, {1: 7}, belief)
    agent._note_futile_push(after(0.01), {4: 7})
    planner = agent.planner
    planner._futile_pushes = np.array(agent._futile_pushes)
    assert planner._is_futile_push(push)
    assert planner._is_futile_push(push_candidate(1, prism, np.deg2rad(20.0), 18))
    assert not planner._is_futile_push(push_candidate(1, prism, np.pi / 2, 18))
    moved = object_prism(GRID.centers(box + [0, 10, 0]), 0.01)
    assert not planner._is_futile_push(push_candidate(1, moved, 0.0, 18))


@pytest.mark.parametrize("clearance", ["every", "seen"])
def test_the_targets_fingers_clear_its_neighbours_completed_voxels_only_when_told(clearance):
    """A neighbour whose *completed* voxels stand where a finger of the target's grasp lands:
    "every" drops that grasp, "seen" (the other grasps' rule) keeps it; the neighbour's seen
    voxels there drop it under both."""
    target = block(0.0, -0.3, 3, 0.10)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), np.pi / 2, 0.06, 0.06)  # closing along y
    finger_y = -0.3 + grasp_opening(grasp) / 2 + 0.006
    neighbour = block(0.0, finger_y, 1, 0.09)
    planner = ActionPlanner(dual_iiwa7(), Workspace(),
                            PlannerConfig(target_clearance=clearance))
    rng = np.random.default_rng(0)
    for completed in (True, False):
        belief = belief_of({1: target, 2: neighbour})
        belief.target_label = 1
        if completed:
            belief.completed[tuple(neighbour.T)] = True
        picks = planner.target_picks(belief, planner.prisms(belief), rng, [grasp])
        kept = clearance == "seen" and completed
        assert len(picks) == (1 if kept else 0), (clearance, completed)


@pytest.mark.parametrize("clearance", ["every", "seen"])
def test_the_start_pose_clears_completed_voxels_only_when_told(clearance):
    """A neighbour whose voxels stand where the palm at a Pick's grasp goes (6 cm wide along
    y, 15 cm up): "every" makes the start pose collide whether they are seen or completed,
    "seen" only when they are seen; the grasped object's own voxels never count."""
    target = block(0.0, -0.3, 3, 0.10)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), np.pi / 2, 0.06, 0.06)
    neighbour = block(0.0, -0.37, 1, 0.145)
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(start_clearance=clearance))
    for completed in (True, False):
        belief = belief_of({1: target, 2: neighbour})
        belief.target_label = 1
        if completed:
            belief.completed[tuple(neighbour.T)] = True
        pick = make_pick(1, object_prism(GRID.centers(target), 0.01), grasp, Workspace(),
                         np.random.default_rng(0), True)
        occupied = (belief.labels > 0).astype(np.uint8)
        _, why = planner._feasible(pick, belief, occupied)
        collides = why == "start hand pose collides"
        assert collides == (clearance == "every" or not completed), (clearance, completed)
        alone = belief_of({1: target})
        alone.target_label = 1
        _, why = planner._feasible(pick, alone, (alone.labels > 0).astype(np.uint8))
        assert why != "start hand pose collides"


def test_a_push_whose_stroke_leaves_the_reach_is_tried_again_shorter():
    """PlannerConfig.shorten_pushes: from the waypoint where IK failed, a shorter push with
    the retreat up and back; none when off, when IK failed before the stroke, or when the
    shorter push would move the object too little."""
    from cluttersearch.planning.planner import MAX_PUSH_SHORTENINGS, MIN_SHORT_PUSH_M
    from cluttersearch.planning.primitives import push_candidate

    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    prism = object_prism(GRID.centers(box), 0.01)
    push = push_candidate(1, prism, 0.0, 20)
    first = len(push.phases[0].poses) + len(push.phases[1].poses)
    fail = f"left arm: waypoint {first + 10}: IK did not converge (position error 1.0 cm)"
    for on in (False, True):
        planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(shorten_pushes=on))
        planner._prisms_now = planner.prisms(belief)
        short = planner._shortened_push(push, fail + "; right arm: first pose unreachable")
        if not on:
            assert short is None
            continue
        assert short.parameters["stroke_steps"] == 9 and short.parameters["shortened"] == 1
        assert short.parameters["predicted_displacement_m"] >= MIN_SHORT_PUSH_M
        end, top = short.phases[3].poses[0][:3, 3], short.phases[3].poses[-1][:3, 3]
        assert top[0] < end[0] and top[2] > end[2]  # up and back along the +x stroke
        assert planner._shortened_push(push, f"left arm: waypoint {first - 1}: IK did not "
                                       "converge") is None  # on the way down: not the stroke
        assert planner._shortened_push(push, f"left arm: waypoint {first + 2}: IK did not "
                                       "converge") is None  # too short to move it
        again = short
        for _ in range(MAX_PUSH_SHORTENINGS - 1):
            again = planner._shortened_push(again, f"left arm: waypoint {first + 30}: IK did "
                                            "not converge") or again
        assert planner._shortened_push(again, fail) is None  # cut often enough


@pytest.mark.parametrize("open_paths", [False, True])
def test_paths_are_planned_with_the_fingers_the_arm_runs_them_with(monkeypatch, open_paths):
    """PlannerConfig.open_hand_paths: the approach path with the first phase's opening, the
    way home with the last opening the action set (a Slide's release); closed when off."""
    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    prism = object_prism(GRID.centers(box), 0.01)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), 0.0, 0.06, 0.06)
    slide = slide_candidate(1, prism, grasp, np.array([0.1, -0.3]), 0.0)
    planner = ActionPlanner(dual_iiwa7(), Workspace(),
                            PlannerConfig(open_hand_paths=open_paths, closed_hand_paths=False))
    openings = []
    for arm in planner.arms:
        plan = arm.motion.plan

        def recorded(*args, _plan=plan, **kwargs):
            openings.append(args[6] if len(args) > 6 else kwargs.get("finger_opening", 0.0))
            return _plan(*args, **kwargs)

        monkeypatch.setattr(arm.motion, "plan", recorded)
    monkeypatch.setattr(planner, "_score", lambda *args: RewardTerms(1.0, 0, 0, 0, 1.0))
    from cluttersearch.planning.planner import PlanResult

    current = {a.name: a.arm.parked_q.copy() for a in planner.arms}
    action, why = planner._try_exact(slide, None, belief, (belief.labels > 0).astype(np.uint8),
                                     current, PlanResult(None, ""), np.random.default_rng(0))
    assert action is not None, why
    first = slide.phases[0].gripper_opening
    assert first > 0.05  # a Slide's fingers come down open
    assert openings == [first if open_paths else 0.0]
    planner.plan_home(action, belief, Shadows(np.zeros((0, 3), np.int64), np.zeros(0, np.int32)),
                      np.random.default_rng(0))
    released = [s.gripper_opening for s in action.segments[:-1] if s.gripper_opening is not None]
    assert openings[1:] and all(o == (released[-1] if open_paths else 0.0) for o in openings[1:])


@pytest.mark.parametrize("closed", [False, True])
def test_closed_hand_paths_carry_the_fingers_closed_and_open_them_at_the_first_pose(closed):
    """PlannerConfig.closed_hand_paths: the approach path and the way home run with the
    fingers closed (as planned) and the first phase opens them, held OPEN_AT_FIRST_POSE_S;
    off, the approach path carries the first phase's opening and the way home keeps the
    last. Both on is a clear error."""
    from cluttersearch.planning.planner import OPEN_AT_FIRST_POSE_S, PlanResult

    box = block(0.0, -0.3, 3, 0.10)
    belief = belief_of({1: box})
    prism = object_prism(GRID.centers(box), 0.01)
    grasp = Grasp(np.array([0.0, -0.3, 0.08]), 0.0, 0.06, 0.06)
    slide = slide_candidate(1, prism, grasp, np.array([0.1, -0.3]), 0.0)
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(closed_hand_paths=closed))
    planner._score = lambda *args: RewardTerms(1.0, 0, 0, 0, 1.0)
    current = {a.name: a.arm.parked_q.copy() for a in planner.arms}
    action, why = planner._try_exact(slide, None, belief, (belief.labels > 0).astype(np.uint8),
                                     current, PlanResult(None, ""), np.random.default_rng(0))
    assert action is not None, why
    first = slide.phases[0].gripper_opening
    path, approach, home = action.segments[0], action.segments[1], action.segments[-1]
    assert (path.label, approach.label, home.label) == ("approach-path", "approach",
                                                        "return-home")
    assert approach.gripper_opening == first > 0.05
    if closed:
        assert path.gripper_opening == 0.0 and home.gripper_opening == 0.0
        assert approach.hold_s >= OPEN_AT_FIRST_POSE_S
    else:
        assert path.gripper_opening == first and home.gripper_opening is None
        assert approach.hold_s == slide.phases[0].hold_s
    with pytest.raises(ValueError, match="closed_hand_paths and open_hand_paths"):
        PlannerConfig(closed_hand_paths=True, open_hand_paths=True)


def _finger_blockers_reference(grasps, obstacles, labels, grid, descent):
    """Obviously correct: every label, every grasp, the whole grid."""
    from cluttersearch.robot.collision import spheres_hit_voxels

    out = {}
    for label in np.unique(labels[labels > 0]):
        mask = ((labels == label) & (obstacles > 0)).astype(np.uint8)
        for grasp in grasps:
            fingers = open_finger_spheres(grasp, grasp_opening(grasp), descent)
            if np.any(spheres_hit_voxels(fingers, mask, grid.origin, grid.voxel_size)):
                out[int(label)] = out.get(int(label), 0) + 1
    return out


def test_finger_blockers_match_the_reference():
    from cluttersearch.planning.planner import finger_blockers

    rng = np.random.default_rng(3)
    for _ in range(5):
        objects = {1: block(0.0, -0.3, 3, 0.10)}
        for label in range(2, 6):
            x, y = rng.uniform(-0.1, 0.1), -0.3 + rng.uniform(-0.1, 0.1)
            objects[label] = block(x, y, int(rng.integers(1, 3)), rng.uniform(0.04, 0.15))
        belief = belief_of(objects)
        obstacles = ((belief.labels > 0) & (belief.labels != 1)).astype(np.uint8)
        grasps = [Grasp(np.array([0.0, -0.3, 0.08]), yaw, 0.06, 0.06)
                  for yaw in np.linspace(0, np.pi, 6, endpoint=False)]
        for descent in (0.0, APPROACH_HEIGHT):
            assert finger_blockers(grasps, obstacles, belief.labels, GRID, descent) == \
                _finger_blockers_reference(grasps, obstacles, belief.labels, GRID, descent)


def test_the_neighbours_the_targets_fingers_hit_are_its_blockers():
    """PlannerConfig.finger_blockers: a box whose every grasp is dropped because a finger
    would land on a low neighbour beside it names those neighbours as blockers, weighed by
    the grasps each blocks; without it they count only as what the hand hits or what hides
    the box."""
    from cluttersearch.planning.planner import PlanResult

    target = block(0.0, -0.3, 3, 0.10)
    # low columns where the fingers land on each side, along x and along y
    neighbours = {2: block(0.055, -0.3, 1, 0.06), 3: block(-0.055, -0.3, 1, 0.06),
                  4: block(0.0, -0.245, 1, 0.06), 5: block(0.0, -0.355, 1, 0.06)}
    belief = belief_of({1: target, **neighbours})
    belief.target_label = 1
    found = {}
    for on in (False, True):
        planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(finger_blockers=on))
        prisms = planner.prisms(belief)
        notes = []
        picks = planner.target_picks(belief, prisms, np.random.default_rng(0), None, notes)
        assert picks == [] and "grasps dropped" in notes[0]
        assert ("blocked by" in notes[0]) == on
        dropped = int(notes[0].split()[0])
        done, found[on] = planner._plan_target(1, belief, prisms, None, None, {},
                                               PlanResult(None, ""), np.random.default_rng(0),
                                               np.random.default_rng(0), None)
        assert done is None
    counts = {k: found[True].get(k, 0.0) - found[False].get(k, 0.0) for k in neighbours}
    assert dropped >= 2 and sum(counts.values()) >= dropped  # each blocked by one at least
    assert all(c >= 0 for c in counts.values())


def test_a_visible_target_with_no_feasible_pick_says_why():
    """PlanResult.target_unpicked: the box of the test above, every grasp dropped by the
    fingers' clearance, records its grasps, the dropped ones and the neighbours blocking
    them (the same counts the blockers gained)."""
    from cluttersearch.planning.planner import PlanResult

    target = block(0.0, -0.3, 3, 0.10)
    neighbours = {2: block(0.055, -0.3, 1, 0.06), 3: block(-0.055, -0.3, 1, 0.06),
                  4: block(0.0, -0.245, 1, 0.06), 5: block(0.0, -0.355, 1, 0.06)}
    belief = belief_of({1: target, **neighbours})
    belief.target_label = 1
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(finger_blockers=True))
    prisms = planner.prisms(belief)
    result = PlanResult(None, "")
    done, blockers = planner._plan_target(1, belief, prisms, None, None, {}, result,
                                          np.random.default_rng(0), np.random.default_rng(0),
                                          None)
    unpicked = result.target_unpicked
    assert done is None and unpicked is not None
    assert unpicked["grasps"] == unpicked["dropped"] > 0 and unpicked["infeasible"] == {}
    assert set(unpicked["blocked_by"]) <= set(neighbours) and unpicked["blocked_by"]
    assert all(blockers[k] >= n for k, n in unpicked["blocked_by"].items())
    assert unpicked["blockers"] == {k: round(v, 1) for k, v in blockers.items()}


def test_why_kinds_names_each_arms_reason():
    from cluttersearch.planning.planner import why_kinds

    assert why_kinds("left arm: first pose unreachable; right arm: waypoint 3: IK did not "
                     "converge (error 2 mm, 1 deg): pose unreachable") == [
        "first pose unreachable", "a waypoint unreachable"]
    assert why_kinds("the open fingers collide on the way down to the grasp") == [
        "open fingers collide"]
    assert why_kinds("left arm: RRT-Connect found no collision-free path in 4000 samples; "
                     "right arm: its links hit an object at waypoint 2") == [
        "no approach path", "arm links hit an object"]
    assert why_kinds("something new") == ["other"]
