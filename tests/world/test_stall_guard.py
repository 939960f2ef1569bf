"""The stall guard: an arm that cannot follow its path stops and gives up the primitive."""

import numpy as np
import pytest

from cluttersearch.robot.kinematics import RobotKinematics
from cluttersearch.robot.model import ExecutionConfig
from cluttersearch.robot.poses import tool_pose_down
from cluttersearch.types import Action, RewardTerms, TrajectorySegment
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import STALL_LIFT, SimWorld


def _into_the_table(world: SimWorld, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """(above, below): joint configurations with the hand 10 cm above an empty corner of the
    table and 10 cm below its top."""
    kin = RobotKinematics(world.robot.arm(arm))
    seed = world.joint_positions()[arm]
    above = kin.solve(tool_pose_down((0.25, 0.45, 0.10), 0.0), seed)
    assert above.ok
    below = kin.solve(tool_pose_down((0.25, 0.45, -0.10), 0.0), above.q)
    assert below.ok
    return above.q, below.q


@pytest.mark.parametrize("guard", [True, False])
def test_a_blocked_arm_stops_and_lifts_from_where_it_stopped(guard):
    scene = load_scene(find_scene("C1"))
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                  stall_guard=guard) as world:
        arm = world.robot.arms[0].name
        above, below = _into_the_table(world, arm)
        home = world.robot.arm(arm).parked_q
        action = Action("push", 0, {}, RewardTerms(0, 0, 0, 0, 0), [
            TrajectorySegment(np.array([above]), None, "approach"),
            TrajectorySegment(np.linspace(above, below, 8), None, "push"),
            TrajectorySegment(np.array([below, above]), None, "retreat"),
            TrajectorySegment(np.array([above, home]), None, "return-home")], arm=arm)
        kin = RobotKinematics(world.robot.arm(arm))
        lifted = []
        follow = world.follow

        def watch(arm_name, segment):
            stalled = follow(arm_name, segment)
            lifted.append((segment.label, kin.tool_pose(world.joint_positions()[arm_name])))
            return stalled

        world.follow = watch
        world.execute(action)
        labels = [label for label, _ in lifted]
        if guard:
            assert world.stalls == ["push"]  # the table stops the hand
            assert labels == ["approach", "push", "retreat", "return-home"]
            stop_z, retreat_z = lifted[1][1][2, 3], lifted[2][1][2, 3]
            assert stop_z > -0.05  # stopped at the table, not 10 cm into it
            assert retreat_z == pytest.approx(stop_z + STALL_LIFT, abs=0.02)
        else:
            assert world.stalls == []
        assert np.allclose(world.joint_positions()[arm], home, atol=0.05)


@pytest.mark.parametrize("checks", ["waypoint", "segment"])
def test_at_full_speed_free_motion_is_not_a_stall_and_the_table_is_one_per_segment(checks):
    """With stall checks over the whole segment and a threshold scaled with the tracked speed
    (sim.stall_threshold), an arm moving freely at its speed limits is not stopped and one
    driven into the table is; with checks between waypoints (the default) a path of short
    waypoints is never checked, so the table does not stop it."""
    from cluttersearch.world.sim import SPEED_FRACTION, stall_threshold

    assert stall_threshold(SPEED_FRACTION) == stall_threshold(0.2) == pytest.approx(0.1)
    assert stall_threshold(1.0) == pytest.approx(0.2)
    scene = load_scene(find_scene("C1"))
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                  execution=ExecutionConfig(free_speed_fraction=1.0, stall_checks=checks)
                  ) as world:
        arm = world.robot.arms[0].name
        above, below = _into_the_table(world, arm)
        home = world.robot.arm(arm).parked_q
        for q in (above, home, above):
            world.follow(arm, TrajectorySegment(np.array([q]), None, "approach-path"))
        assert world.stalls == []
        world.follow(arm, TrajectorySegment(np.linspace(above, below, 8), None, "return-home"))
        assert world.stalls == (["return-home"] if checks == "segment" else [])


def test_an_unknown_stall_check_is_refused():
    from cluttersearch.agent import AgentConfig
    from cluttersearch.config import ConfigError, with_settings

    with pytest.raises(ConfigError, match="stall_checks 'often'"):
        with_settings(AgentConfig(), {"execution.stall_checks": "often"}, "--set")
