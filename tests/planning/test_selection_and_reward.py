"""Object selection and the information reward on a two-box belief."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import compute_shadows
from cluttersearch.planning import reward
from cluttersearch.planning.primitives import Candidate
from cluttersearch.planning.selection import ObjectSelector
from tests.mapping.test_belief_and_shadows import box_scene_observation


def two_boxes():
    near = ((0.05, -0.03, 0.0), (0.09, 0.03, 0.15))
    small = ((-0.15, 0.10, 0.0), (-0.11, 0.14, 0.09))
    obs, seg = box_scene_observation([near, small], 320, 240)
    grid = VoxelGrid.over_box((-0.25, -0.25, -0.02), (0.25, 0.25, 0.3), 0.01)
    belief = integrate(Belief(grid), obs, seg)
    return obs, belief, compute_shadows(belief, obs)


def moved(label, dx, dy) -> Candidate:
    T = np.eye(4)
    T[:2, 3] = (dx, dy)
    return Candidate("slide", label, T, [], {}, np.eye(4), True, np.zeros(2))


def test_shadow_sampling_prefers_the_larger_shadow():
    obs, belief, shadows = two_boxes()
    selector = ObjectSelector(belief, shadows)
    rng = np.random.default_rng(0)
    picks = [selector.select(rng) for _ in range(400)]
    assert picks.count(1) > 3 * picks.count(2) > 0


def test_blocked_target_sends_most_picks_to_blockers():
    obs, belief, shadows = two_boxes()
    selector = ObjectSelector(belief, shadows, tau_greedy=0.9, blockers={2: 3.0})
    rng = np.random.default_rng(1)
    picks = [selector.select(rng) for _ in range(1000)]
    assert 0.85 < picks.count(2) / 1000 < 0.97  # 0.9 greedy plus shadow samples of box 2


def test_moving_the_occluder_away_reveals_its_shadow():
    obs, belief, shadows = two_boxes()
    ctx = reward.build_context(belief, shadows, obs)
    stay = reward.information(ctx, moved(1, 0.0, 0.0))
    away = reward.information(ctx, moved(1, 0.0, 0.25))
    small = reward.information(ctx, moved(2, 0.0, -0.2))
    assert stay == 0
    assert away > small > 0
    assert away <= np.count_nonzero(shadows.occluders == 1) + np.count_nonzero(
        shadows.occluders == 0)


def test_dispersion_and_direction_terms():
    obs, belief, shadows = two_boxes()
    ctx = reward.build_context(belief, shadows, obs)
    apart = reward.dispersion(ctx, moved(2, -0.05, 0.05))
    together = reward.dispersion(ctx, moved(2, 0.1, -0.1))
    assert apart > reward.dispersion(ctx, moved(2, 0, 0)) > together
    cand = moved(2, -0.05, 0.05)
    cand.direction_reference = belief.object_centroid(2)[:2]
    assert reward.direction(ctx, cand) > 0
    terms = reward.combine(2000, 0.5, 0.1, 2)
    assert terms.total == 1 + 0.5 + 0.3 - 10


def test_excluded_objects_are_never_selected():
    obs, belief, shadows = two_boxes()
    selector = ObjectSelector(belief, shadows, excluded=frozenset({1}))
    rng = np.random.default_rng(2)
    assert {selector.select(rng) for _ in range(200)} == {2}
    assert ObjectSelector(belief, shadows, excluded=frozenset({1, 2})).select(rng) is None


def stubbed_planner(turn_deg: float):
    """A planner whose stubbed candidates and actions are strings: no way home to plan."""
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    return ActionPlanner(dual_iiwa7(), Workspace(),
                         PlannerConfig(safe_return=False, push_turn_deg=turn_deg))


def test_planner_samples_other_objects_when_none_of_the_first_is_feasible(monkeypatch):
    obs, belief, shadows = two_boxes()
    planner = stubbed_planner(0.0)
    rounds = []

    def one_object_per_round(selector, prisms, rng, camera_xy=None, turn_deg=0.0, ctx=None):
        label = selector.select(rng)
        return [] if label is None else [Candidate("push", label, np.eye(4), [], {},
                                                   np.eye(4), False, np.zeros(2))]

    def only_object_2_can_move(candidates, *args):
        rounds.append({c.label for c in candidates})
        return "push object 2" if rounds[-1] == {2} else None

    monkeypatch.setattr(planner, "_sample_candidates", one_object_per_round)
    monkeypatch.setattr(planner, "_best_feasible", only_object_2_can_move)
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert rounds == [{1}, {2}]  # seed 0 draws box 1 (the larger shadow) first
    assert result.action == "push object 2" and "objects [1] had none" in result.reason

    rounds.clear()
    monkeypatch.setattr(planner, "_best_feasible", lambda *args: None)
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert result.action is None and "on objects [1, 2]" in result.reason


def test_pushes_are_turned_only_when_no_sideways_candidate_is_feasible(monkeypatch):
    obs, belief, shadows = two_boxes()
    planner = stubbed_planner(45.0)
    passes = []

    def sample(selector, prisms, rng, camera_xy=None, turn_deg=0.0, ctx=None):
        passes.append(turn_deg)
        label = selector.select(rng)
        return [Candidate("push", label, np.eye(4), [], {}, np.eye(4), False, np.zeros(2))]

    monkeypatch.setattr(planner, "_sample_candidates", sample)
    monkeypatch.setattr(planner, "_best_feasible",
                        lambda *args: "a turned push" if passes[-1] else None)
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert passes == [0.0, 45.0] and result.action == "a turned push"
    assert "turned up to 45 degrees" in result.reason

    passes.clear()
    monkeypatch.setattr(planner, "_best_feasible", lambda *args: "a sideways push")
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert passes == [0.0] and "turned" not in result.reason


def test_oracle_target_keeps_only_the_shadow_that_holds_the_target():
    from dataclasses import replace

    from cluttersearch.agent import target_shadows

    obs, belief, shadows = two_boxes()
    grid = belief.grid
    centres = grid.centers(shadows.voxels)
    hidden = centres[len(centres) // 2]
    truth = replace(obs, ground_truth_target_points=hidden[None, :])
    kept = target_shadows(shadows, belief, truth)
    assert len(kept.voxels) == 1 and np.array_equal(kept.voxels[0], shadows.voxels[
        len(centres) // 2])
    with pytest.raises(ValueError, match="simulator's target points"):
        target_shadows(shadows, belief, obs)


def test_sensed_prisms_plan_grasps_on_what_the_camera_saw():
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.planning.prism import object_prism
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    obs, belief, shadows = two_boxes()
    seen = belief.object_voxels[1]
    grid = belief.grid
    # completion adds a slab behind box 1 that widens it past the gripper's opening
    behind = seen.copy()
    behind[:, 0] -= np.ptp(seen[:, 0]) + 1
    behind = np.vstack([behind - [k, 0, 0] for k in range(8)])
    behind = behind[grid.inside(behind)]
    belief.completed[tuple(behind.T)] = True
    belief.labels[tuple(behind.T)] = 1
    belief.object_voxels[1] = np.vstack([seen, behind])
    paper = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    sensed = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(sensed_prisms=True))
    whole = paper._prism_voxels(belief, belief.object_voxels[1])
    only_seen = sensed._prism_voxels(belief, belief.object_voxels[1])
    assert len(whole) == len(seen) + len(behind)
    assert {tuple(v) for v in only_seen} == {tuple(v) for v in seen}

    def depth_along_x(voxels):
        lo, hi = object_prism(grid.centers(voxels), grid.voxel_size).extent_along(
            np.array([1.0, 0.0]))
        return hi - lo

    assert depth_along_x(only_seen) < depth_along_x(whole) - 0.05


def test_information_share_weighs_the_share_of_the_shadow_revealed():
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    paper = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    assert paper.weights(500) == reward.WEIGHTS
    share = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(information_share=10.0))
    assert share.weights(500) == (0.02, *reward.WEIGHTS[1:])
    assert share.weights(0)[0] == 10.0  # no shadow: nothing to reveal, no division by zero
    # the same candidate on the same step: its total differs only in the information term
    obs, belief, shadows = two_boxes()
    ctx = reward.build_context(belief, shadows, obs)
    cand = moved(1, 0.0, 0.25)
    a = paper._score(cand, ctx, belief, None, None)
    b = share._score(cand, ctx, belief, None, None)
    assert a.information == b.information > 0
    revealed = a.information / len(shadows.voxels)
    assert b.total - a.total == pytest.approx(10.0 * revealed - a.information / 2000.0)


def test_the_other_sides_of_clearer_pushes_come_before_turned_pushes(monkeypatch):
    """push_side "clearer": when no kept (clearer-side) candidate of a round is feasible, the
    pushes' other sides are tried next, then turned pushes; the reason says which."""
    from dataclasses import replace

    obs, belief, shadows = two_boxes()
    planner = stubbed_planner(45.0)
    planner.config = replace(planner.config, push_side="clearer")
    passes = []

    def push(label, name):
        return Candidate("push", label, np.eye(4), [], {"name": name, "start": [0.0, 0.0, 0.0],
                                                        "direction_deg": 0.0},
                         np.eye(4), False, np.zeros(2))

    def sample(selector, prisms, rng, camera_xy=None, turn_deg=0.0, ctx=None):
        label = selector.select(rng)
        planner._other_sides = [push(label, "other side")]
        return [push(label, "turned" if turn_deg else "clearer side")]

    def feasible_only(name):
        def best(candidates, *args):
            passes.append(candidates[0].parameters["name"])
            return name if passes[-1] == name else None
        return best

    monkeypatch.setattr(planner, "_sample_candidates", sample)
    monkeypatch.setattr(planner, "_best_feasible", feasible_only("other side"))
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert passes == ["clearer side", "other side"] and result.action == "other side"
    assert "other side" in result.reason and "turned" not in result.reason
    passes.clear()
    monkeypatch.setattr(planner, "_best_feasible", feasible_only("turned"))
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert passes == ["clearer side", "other side", "turned"] and result.action == "turned"


def test_blockers_first_draws_only_the_blockers_in_an_extra_first_round(monkeypatch):
    """PlannerConfig.blockers_first: with the visible target blocked, the first round's
    selector draws blockers only (tau_greedy 1); when they give nothing to try, the paper's
    rounds follow without them. Off: one round with tau_greedy 0.9 and the blockers."""
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    obs, belief, shadows = two_boxes()
    belief.target_label = 2  # box 2 is the target, in view, blocked by box 1
    seen = {}
    for first in (False, True):
        planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig(
            safe_return=False, finger_clearance=False, arm_clearance=False,
            blockers_first=first))
        rounds = seen[first] = []

        def nothing_to_try(selector, prisms, rng, camera_xy=None, turn_deg=0.0, ctx=None,
                           rounds=rounds):
            rounds.append((selector.tau_greedy, dict(selector.blockers or {})))
            return []

        monkeypatch.setattr(planner, "_plan_target", lambda *args: (None, {1: 3.0}))
        monkeypatch.setattr(planner, "_sample_candidates", nothing_to_try)
        assert planner.plan(belief, shadows, obs, np.random.default_rng(0)).action is None
    assert seen[False] == [(0.9, {1: 3.0})]
    assert seen[True] == [(1.0, {1: 3.0}), (0.9, {})]
    monkeypatch.setattr(planner, "_best_feasible", lambda *args: "push box 1")
    monkeypatch.setattr(planner, "_sample_candidates", lambda *args, **kw: [
        Candidate("push", 1, np.eye(4), [], {}, np.eye(4), False, np.zeros(2))])
    result = planner.plan(belief, shadows, obs, np.random.default_rng(0))
    assert result.action == "push box 1" and "blockers first" in result.reason
