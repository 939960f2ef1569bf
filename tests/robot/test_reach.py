"""Where the robot reaches: the default two-arm robot covers the table pointing down, the
one-arm model keeps loading, seed tables are deterministic, and `robot reach` reports it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cluttersearch.cli import main
from cluttersearch.robot.model import dual_iiwa7, robot_model, single_iiwa7
from cluttersearch.robot.poses import tool_pose_down
from cluttersearch.robot.reach import ArmReach, reach_map


@pytest.fixture(scope="module")
def dual():
    return dual_iiwa7()


def test_two_arms_reach_the_whole_table_pointing_down(dual):
    xs = np.linspace(-0.4, 0.4, 5)
    result = reach_map(dual, xs, xs, np.array([0.03, 0.20]))
    assert result.fraction() >= 0.95  # the goal, on a coarse grid
    assert result.fraction("left") < 1.0 and result.fraction("right") < 1.0  # both are needed


def test_one_upright_arm_reaches_less(dual):
    single = single_iiwa7((0.5, 0.0, 0.0))
    xs = np.linspace(-0.4, 0.4, 5)
    one = reach_map(single, xs, xs, np.array([0.03]))
    assert one.fraction() < 0.8
    assert robot_model("iiwa7", (0.5, 0.0, 0.0)).arm_names == ("arm",)


def test_parked_arms_clear_the_table_frame_and_each_other(dual):
    for arm in dual.arms:
        reach = ArmReach(dual, arm)
        assert reach.clear_of_table_and_frame(reach.spheres.at(arm.parked_q))


def test_a_solution_meets_the_pose_and_clears_the_table(dual):
    reach = ArmReach(dual, dual.arm("left"))
    pose = tool_pose_down((-0.3, 0.25, 0.05), 0.3)
    q = reach.solve(pose)
    assert q is not None
    assert np.linalg.norm(reach.kin.tool_pose(q)[:3, 3] - pose[:3, 3]) < 0.003
    assert reach.solve(tool_pose_down((-1.2, 0.0, 0.05), 0.0)) is None  # beyond any arm


def test_robot_reach_command_writes_the_map_and_fractions(tmp_path, capsys):
    png, js = tmp_path / "reach.png", tmp_path / "reach.json"
    assert main(["robot", "reach", "--out", str(png), "--json", str(js), "--step", "0.4"]) == 0
    summary = json.loads(js.read_text())
    assert summary["robot_arms"] == ["left", "right"] and summary["reached_any_arm"] >= 0.95
    assert png.stat().st_size > 5_000
    assert "reached by at least one arm" in capsys.readouterr().out


def test_the_compiled_clearance_test_matches_the_numpy_reference():
    """ArmReach.clear_of_table_and_frame (collision.spheres_clear) against its reference on
    random configurations of each arm, clear and not, at two table heights."""
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.robot.reach import ArmReach

    robot = dual_iiwa7()
    rng = np.random.default_rng(3)
    for arm in robot.arms:
        reach = ArmReach(robot, arm, with_seeds=False)
        outcomes = set()
        for _ in range(400):
            spheres = reach.spheres.at(rng.uniform(arm.lower, arm.upper))
            for table_z in (0.0, 0.2):
                fast = reach.clear_of_table_and_frame(spheres, table_z)
                assert fast == reach.clear_of_table_and_frame_reference(spheres, table_z)
                outcomes.add(fast)
        assert outcomes == {True, False}
