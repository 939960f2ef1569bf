"""The real-robot boundary, as a ROS 2 robot implements it (examples/ros2/ros2_world.py): the
whole episode loop runs on frames recorded from a simulated episode, turned into ROS-shaped
messages, with no simulator behind it, and makes the simulated episode's decisions."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cluttersearch.agent import make_agent
from cluttersearch.experiments.episode import episode_rngs, run_episode, run_sim_episode
from cluttersearch.world.scene import load_scene
from tests.conftest import SCENES

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "ros2" / "ros2_world.py"


def load_example():
    spec = importlib.util.spec_from_file_location("ros2_world", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["ros2_world"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


ros2 = load_example()


def image_msg(array: np.ndarray, encoding: str):
    height, width = array.shape[:2]
    data = np.ascontiguousarray(array).tobytes()
    return SimpleNamespace(height=height, width=width, encoding=encoding, is_bigendian=0,
                           step=len(data) // height, data=data)


def robot_joint_names(robot):
    """The names a real robot's driver might use (not the model's)."""
    return {arm.name: tuple(f"iiwa_{arm.name}_a{i}" for i in range(1, 8)) for arm in robot.arms}


def frame_from(observation, names) -> ros2.Frame:
    """The messages a ROS 2 driver would publish for one simulated frame (joint states
    deliberately in another order than the model's)."""
    joint_names, positions = [], []
    for arm, q in reversed(list(observation.joint_positions.items())):
        joint_names += list(reversed(names[arm]))
        positions += list(reversed(q.tolist()))
    return ros2.Frame(
        color=image_msg(observation.rgb[..., ::-1], "bgr8"),
        depth=image_msg(observation.depth.astype(np.float32), "32FC1"),
        info=SimpleNamespace(k=observation.K.ravel().tolist()),
        joint_state=SimpleNamespace(name=joint_names, position=positions),
        world_from_camera=observation.world_from_camera.copy())


class RecordedTransport:
    """Serves recorded frames in order and keeps every command it is sent."""

    def __init__(self, frames):
        self.frames, self.served = frames, 0
        self.trajectories, self.gripper, self.clouds, self.octomaps = [], [], [], []
        self.closed = False

    def next_frame(self):
        frame = self.frames[self.served]
        self.served += 1
        return frame

    def joint_state(self):
        return self.frames[max(self.served - 1, 0)].joint_state

    def follow_trajectory(self, arm, joint_names, points):
        self.trajectories.append((arm, joint_names, points))

    def command_gripper(self, arm, opening_m):
        self.gripper.append((arm, opening_m))

    def publish_cloud(self, topic, cloud):
        self.clouds.append((topic, cloud))

    def publish_octomap(self, topic, message):
        self.octomaps.append((topic, message))

    def close(self):
        self.closed = True


class ReplayReferee:
    """The target is lifted once the simulated episode's number of actions has run."""

    def __init__(self, transport, actions: int):
        self.transport, self.actions = transport, actions
        self.executed = 0

    def target_lifted(self):
        self.executed += 1
        return self.executed >= self.actions

    def target_in_workspace(self):
        return True


@pytest.fixture(scope="module")
def simulated():
    scene = load_scene(SCENES / "C1.toml")
    frames = []
    record = run_sim_episode(scene, "baseline", seed=0,
                             on_decision=lambda decision, obs: frames.append(obs))
    assert record["success"]
    return scene, record, frames


def test_the_loop_replays_a_simulated_episode_through_the_ros2_boundary(simulated):
    scene, sim_record, observations = simulated
    robot = scene.robot.build()
    names = robot_joint_names(robot)
    config = ros2.Ros2Config(joint_names=names, settle_s=0.0)
    transport = RecordedTransport([frame_from(o, names) for o in observations])
    from cluttersearch.world.sim import scene_target_shape

    agent = make_agent("baseline", scene.workspace, robot, None, scene_target_shape(scene))
    decisions = []
    publish = ros2.BeliefPublisher(transport, config)

    def on_decision(decision, observation):
        decisions.append(decision)
        publish(decision, observation)

    with ros2.Ros2World(transport, config, robot) as world:
        record = run_episode(world, agent, ReplayReferee(transport, sim_record["actions"]),
                             episode_rngs(0)[1], scene.max_actions, {"scene": "replay"},
                             on_decision=on_decision)
    assert transport.closed and record["success"]
    # each decision's belief and shadows went out as PointCloud2 in the world frame
    from cluttersearch.mapping.export import belief_clouds, read_point_cloud2

    assert [t for t, _ in transport.clouds] == [config.belief_topic, config.shadows_topic] * len(
        decisions)
    for decision, k in zip(decisions, range(0, len(transport.clouds), 2), strict=True):
        expected = belief_clouds(decision.belief, decision.shadows, decision.object_ids)
        for (_, cloud), name in zip(transport.clouds[k:k + 2], ("belief", "shadows"),
                                    strict=True):
            assert cloud.frame_id == config.world_frame
            assert cloud.row_step == cloud.point_step * cloud.width
            points, fields = read_point_cloud2(cloud)
            want_points, want_fields = expected[name]
            assert np.allclose(points, want_points, atol=1e-6) and len(points) > 0
            for key, values in want_fields.items():
                assert np.array_equal(fields[key], values), key
    try:  # and, with pyoctomap, as octomap_msgs/Octomap that OctoMap reads back
        import pyoctomap  # noqa: F401
    except ImportError:
        assert not transport.octomaps
    else:
        from cluttersearch.mapping.export import read_octomap_message

        assert [t for t, _ in transport.octomaps] == [config.octomap_topic] * len(decisions)
        for decision, (_, message) in zip(decisions, transport.octomaps, strict=True):
            assert message.frame_id == config.world_frame and message.binary
            tree = read_octomap_message(message)
            grid = decision.belief.grid
            for mask, occupied in ((decision.belief.occupied, True),
                                   (decision.belief.free, False)):
                for point in grid.centers(np.argwhere(mask)[::997]):
                    node = tree.search(point)
                    assert node is not None and tree.isNodeOccupied(node) == occupied
    assert record["actions"] == sim_record["actions"]
    for replayed, simulated_step in zip(record["steps"], sim_record["steps"], strict=True):
        for key in ("primitive", "object", "arm", "parameters", "reward"):
            assert replayed[key] == simulated_step[key], key
    # every segment became a timed trajectory of the acting arm, in the robot's joint names
    assert transport.trajectories
    for arm, joint_names, points in transport.trajectories:
        assert joint_names == names[arm]
        times = [t for _, t in points]
        assert all(b > a for a, b in zip(times, times[1:], strict=False)) and times[0] > 0
    assert any(opening > 0.0 for _, opening in transport.gripper)  # opened to grasp
    assert any(opening == 0.0 for _, opening in transport.gripper)  # closed on the object


def test_messages_convert_to_what_the_loop_expects():
    rgb = np.random.default_rng(0).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    assert np.array_equal(ros2.color_array(image_msg(rgb, "rgb8")), rgb)
    assert np.array_equal(ros2.color_array(image_msg(rgb[..., ::-1], "bgr8")), rgb)
    millimetres = np.array([[0, 1000], [2500, 65535]], np.uint16)
    assert np.allclose(ros2.depth_metres(image_msg(millimetres, "16UC1")),
                       [[0.0, 1.0], [2.5, 65.535]])
    metres = np.array([[np.nan, 1.5], [np.inf, 0.7]], np.float32)
    assert np.allclose(ros2.depth_metres(image_msg(metres, "32FC1")), [[0, 1.5], [0, 0.7]])
    with pytest.raises(ValueError, match="expected 32FC1 or 16UC1"):
        ros2.depth_metres(image_msg(metres, "32FC3"))
    with pytest.raises(ValueError, match="expected rgb8 or bgr8"):
        ros2.color_array(image_msg(rgb, "mono8"))


def test_missing_joint_states_and_bad_names_are_named():
    from cluttersearch.robot.model import robot_model

    robot = robot_model("dual-iiwa7")
    joints = ros2.JointNames(robot, ros2.Ros2Config())
    state = SimpleNamespace(name=list(robot.arms[0].joint_names), position=[0.0] * 7)
    with pytest.raises(ValueError, match="joint states lack .* of arm 'right'"):
        joints.positions(state)
    with pytest.raises(ValueError, match=r"joint_names\['left'\]: 2 names"):
        ros2.JointNames(robot, ros2.Ros2Config(joint_names={"left": ("a", "b")}))


def test_the_operator_referee_asks_and_remembers_the_target_left():
    answers = iter(["n", "y", "anything"])
    referee = ros2.OperatorReferee(ask=lambda prompt: next(answers))
    assert referee.target_in_workspace()
    assert not referee.target_in_workspace()
    assert not referee.target_in_workspace()  # asked no more: it left
    assert not referee.target_lifted()
