"""The arm's speed in free space (`execution.free_speed_fraction`) reaches the simulation and
the record, and is checked."""

from dataclasses import replace

import numpy as np
import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.config import ConfigError, with_settings
from cluttersearch.robot.model import ExecutionConfig
from cluttersearch.types import TrajectorySegment
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def test_free_space_segments_take_the_time_their_speed_says():
    scene = load_scene(find_scene("C1"))
    times = {}
    for fraction in (0.5, 1.0):
        with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                      execution=ExecutionConfig(free_speed_fraction=fraction)) as world:
            arm = world.robot.arms[0]
            start = world.joint_positions()[arm.name].copy()
            goal = start + np.array([0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            before = world.sim_time_s
            world.follow(arm.name, TrajectorySegment(np.array([goal]), None, "approach-path"))
            times[fraction] = world.sim_time_s - before
            assert np.allclose(world.joint_positions()[arm.name], goal, atol=0.02)
    hold = 0.15  # follow's hold after a segment, seconds
    expected = 0.4 / (arm.speed_limits[0] * 0.5)
    assert times[0.5] - hold == pytest.approx(expected, rel=0.02)
    assert times[1.0] - hold == pytest.approx(expected / 2, rel=0.02)


def test_fast_segments_home_runs_only_the_way_home_at_the_free_speed():
    """execution.fast_segments = "home": the approach from home at half the limits, the way
    home at free_speed_fraction; "free" both at free_speed_fraction."""
    scene = load_scene(find_scene("C1"))
    times = {}
    for which in ("free", "home"):
        with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                      execution=ExecutionConfig(free_speed_fraction=1.0, fast_segments=which)
                      ) as world:
            arm = world.robot.arms[0]
            start = world.joint_positions()[arm.name].copy()
            goal = start + np.array([0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            for label, q in (("approach-path", goal), ("return-home", start)):
                before = world.sim_time_s
                world.follow(arm.name, TrajectorySegment(np.array([q]), None, label))
                times[which, label] = world.sim_time_s - before - 0.15  # less the hold
    full = 0.4 / arm.speed_limits[0]
    assert times["free", "approach-path"] == pytest.approx(full, rel=0.02)
    assert times["home", "approach-path"] == pytest.approx(2 * full, rel=0.02)
    assert times["free", "return-home"] == pytest.approx(full, rel=0.02)
    assert times["home", "return-home"] == pytest.approx(full, rel=0.02)
    with pytest.raises(ValueError, match="fast_segments 'fast'"):
        ExecutionConfig(fast_segments="fast")


def test_the_setting_is_checked_and_recorded():
    with pytest.raises(ConfigError, match="execution.free_speed_fraction"):
        with_settings(AgentConfig(), {"execution.free_speed_fraction": "0"}, "--set")
    with pytest.raises(ValueError, match="free_speed_fraction"):
        SimWorld(load_scene(find_scene("C1")), np.random.default_rng(0), renderer="raycast",
                 execution=ExecutionConfig(free_speed_fraction=1.5))
    from cluttersearch.experiments.episode import run_sim_episode

    config = replace(AgentConfig(), execution=ExecutionConfig(free_speed_fraction=0.75))
    record = run_sim_episode(load_scene(find_scene("C1")), "baseline", seed=0, config=config,
                             renderer="raycast", max_actions=1)
    assert record["free_speed_fraction"] == 0.75
    assert record["config"]["execution"]["free_speed_fraction"] == 0.75
    assert record["fast_segments"] == record["config"]["execution"]["fast_segments"] == "free"


def test_fast_segments_clear_runs_the_marked_part_of_the_approach_at_the_free_speed():
    """execution.fast_segments = "clear": waypoints up to the segment's clear_until at
    free_speed_fraction, the rest at half the limits; unmarked, the whole approach slow."""
    scene = load_scene(find_scene("C1"))
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                  execution=ExecutionConfig(free_speed_fraction=1.0, fast_segments="clear",
                                            stall_checks="segment")) as world:
        arm = world.robot.arms[0]
        start = world.joint_positions()[arm.name].copy()
        step = np.array([0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        times = {}
        for clear_until in (None, 0, 1):
            world.follow(arm.name, TrajectorySegment(np.array([start]), None, "return-home"))
            before = world.sim_time_s
            world.follow(arm.name, TrajectorySegment(
                np.array([start + step, start + 2 * step]), None, "approach-path",
                clear_until=clear_until))
            times[clear_until] = world.sim_time_s - before - 0.15  # less the hold
            assert np.allclose(world.joint_positions()[arm.name], start + 2 * step, atol=0.05)
    full = 0.4 / arm.speed_limits[0]
    assert times[None] == pytest.approx(4 * full, rel=0.03)  # both edges at half speed
    assert times[0] == pytest.approx(3 * full, rel=0.03)  # the first edge at full speed
    assert times[1] == pytest.approx(2 * full, rel=0.03)  # both at full speed


def test_fast_segments_clear_needs_the_planner_to_mark_the_approach():
    with pytest.raises(ValueError, match="planner.clear_margin"):
        with_settings(AgentConfig(), {"execution.fast_segments": "clear"}, "--set")
    config = with_settings(AgentConfig(), {"execution.fast_segments": "clear",
                                           "planner.clear_margin": "0.05"}, "--set")
    assert config.planner.clear_margin == 0.05
    with pytest.raises(ConfigError, match="planner.clear_margin"):
        with_settings(AgentConfig(), {"planner.clear_margin": "-0.1"}, "--set")
