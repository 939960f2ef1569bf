"""The episode loop behind the real-robot boundary: it drives any World through observe,
execute and its joint state, asks a Referee for the outcome, and never builds a simulator."""

from __future__ import annotations

import json

import numpy as np

from cluttersearch.agent import Decision
from cluttersearch.experiments.episode import run_episode
from cluttersearch.planning.planner import PlanResult
from cluttersearch.types import Action, RewardTerms, Segmentation, TrajectorySegment
from tests.synthetic import render_boxes


class StandInWorld:
    """A world that replays one synthetic frame and logs what it is asked to do."""

    def __init__(self):
        self.frame = render_boxes([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.1), (200, 40, 40), 1)])
        self.executed: list[Action] = []
        self.closed = False

    def observe(self):
        return self.frame

    def execute(self, action):
        self.executed.append(action)

    def joint_positions(self):
        return dict(self.frame.joint_positions)

    def close(self):
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class CountingReferee:
    def __init__(self, world, lift_after: int | None, leave_after: int | None = None):
        self.world, self.lift_after, self.leave_after = world, lift_after, leave_after

    def target_lifted(self):
        return self.lift_after is not None and len(self.world.executed) >= self.lift_after

    def target_in_workspace(self):
        return self.leave_after is None or len(self.world.executed) < self.leave_after


class PushingAgent:
    """Pushes object 1, then picks the target (label 2), whatever it sees."""

    def act(self, observation, rng):
        picks = len(self.seen) >= 1
        self.seen.append(observation)
        action = Action("pick" if picks else "push", 2 if picks else 1, {"n": len(self.seen)},
                        RewardTerms(1.0, 0.0, 0.0, 0.0, 1.0), [], picks, "left")
        seg = Segmentation(np.zeros(observation.depth.shape, np.int32), "stand-in")

        class _Belief:
            target_label = 2
            object_voxels = {1: None}

        return Decision(action, PlanResult(action, "stand-in", 1, 1), seg, _Belief(), None,
                        {"plan": 0.0})

    def __init__(self):
        self.seen = []


def test_the_loop_runs_on_a_stand_in_world_until_the_referee_says_lifted(tmp_path):
    with StandInWorld() as world:
        agent = PushingAgent()
        record = run_episode(world, agent, CountingReferee(world, lift_after=2),
                             np.random.default_rng(0), 5, {"scene": "stand-in"},
                             tmp_path / "episode.json")
    assert world.closed
    assert record["success"] and record["actions"] == 2 and record["failure"] is None
    assert [a.primitive for a in world.executed] == ["push", "pick"]
    assert [s["arm"] for s in record["steps"]] == ["left", "left"]
    written = json.loads((tmp_path / "episode.json").read_text())
    assert written["success"] and len(written["steps"]) == 2
    assert len(agent.seen) == 2  # one frame per decision; none after the success


def test_the_loop_stops_at_the_move_limit_and_when_the_target_leaves():
    world = StandInWorld()
    record = run_episode(world, PushingAgent(), CountingReferee(world, None), None, 3, {})
    assert not record["success"] and record["actions"] == 3
    assert record["failure"] == "move limit reached (3 actions)"
    world = StandInWorld()
    record = run_episode(world, PushingAgent(), CountingReferee(world, None, leave_after=1),
                         None, 3, {})
    assert record["failure"] == "target left the workspace" and record["actions"] == 1


class PickingAgent(PushingAgent):
    """Picks the target every time; each pick carries its recovery (let go, go home)."""

    def act(self, observation, rng):
        decision = super().act(observation, rng)
        action = decision.action
        action.primitive, action.object_label, action.is_target = "pick", 2, True
        action.recover = [TrajectorySegment(np.zeros((1, 7)), 0.08, "release")]
        return decision


def test_a_target_pick_that_does_not_lift_it_is_followed_by_its_recovery():
    world = StandInWorld()
    record = run_episode(world, PickingAgent(), CountingReferee(world, lift_after=3), None, 5,
                         {})
    # the first pick does not lift it (1 executed): recover; the second does (3 executed)
    assert [a.primitive for a in world.executed] == ["pick", "pick", "pick"]
    assert [seg.label for seg in world.executed[1].segments] == ["release"]  # the recovery
    assert record["success"] and record["actions"] == 2
    assert [s["recovered"] for s in record["steps"]] == [True, False]
    from cluttersearch.cli import _format_step
    from cluttersearch.types import StepRecord

    lines = [_format_step(StepRecord(**s)) for s in record["steps"]]
    assert lines[0].endswith("not lifted: let go, arm home")
    assert "not lifted" not in lines[1]
