"""A cluttersearch `World` for a ROS 2 robot: copy this file into your package and adapt it.

The episode loop (`cluttersearch.experiments.episode.run_episode`) needs four things from a
world: `observe()` (an RGB-D frame with the camera model and every arm's joint state),
`execute(action)` (run the action's joint-space segments on one arm, with its gripper),
`joint_positions()`, and `close()`. This module implements them over ROS 2:

    color image   sensor_msgs/Image        (rgb8 or bgr8)
    depth image   sensor_msgs/Image        (32FC1 metres, or 16UC1 millimetres), registered to
                                           the colour image
    camera info   sensor_msgs/CameraInfo   (k: the 3x3 intrinsics)
    joint states  sensor_msgs/JointState   (every arm joint, by name)
    camera pose   TF: world_frame <- camera optical frame (OpenCV axes: x right, y down, z ahead)
    each arm      control_msgs/action/FollowJointTrajectory
    each gripper  control_msgs/action/GripperCommand (position: metres between the fingers)

All ROS traffic goes through a small `Transport` (`RclpyTransport` here, made with rclpy): the
conversions and the World itself are plain Python, so they are tested without ROS by feeding
recorded messages (tests/experiments/test_ros2_boundary.py). Run an episode with:

    import rclpy
    from cluttersearch.agent import make_agent
    from cluttersearch.experiments.episode import episode_rngs, run_episode
    from cluttersearch.perception.target_shape import TargetShape
    from cluttersearch.robot.model import robot_model
    from cluttersearch.world.scene import Workspace

    rclpy.init()
    node = rclpy.create_node("cluttersearch")
    robot = robot_model("dual-iiwa7")          # or your own RobotModel: see docs/real-robot.md
    config = Ros2Config()                      # your topic, action and joint names
    world = Ros2World(RclpyTransport(node, config), config, robot)
    shape = TargetShape((0.095, 0.095, 0.095), radius=0.0475)  # what you retrieve: a 9.5 cm ball
    agent = make_agent("baseline", Workspace(), robot, None, shape)
    with world:
        record = run_episode(world, agent, OperatorReferee(), episode_rngs(0)[1],
                             max_actions=30, record={"scene": "lab"},
                             on_decision=BeliefPublisher(world.transport, config))

`BeliefPublisher` publishes every decision's belief as `sensor_msgs/PointCloud2` in the
world frame: `belief_topic` (occupied voxels, fields object_id and kind: 0 seen, 1 completed,
2 remembered) and `shadows_topic` (hidden voxels, field occluder_id). In RViz add a
PointCloud2 display per topic, fixed frame `world_frame`, colour by the field "kind" or
"object_id" (Channel Name) and style Boxes of size 0.01 m: the voxels as the agent sees them.
Where octomap_msgs and pyoctomap are installed it also publishes the belief's occupied and
free voxels as `octomap_msgs/Octomap` on `octomap_topic` (binary, as octomap_server does):
RViz's octomap_rviz_plugins show it as an OccupancyGrid display.

Nothing here is imported by cluttersearch itself; it needs only numpy besides cluttersearch,
and rclpy, tf2_ros, sensor_msgs, control_msgs and trajectory_msgs where it talks to ROS.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cluttersearch.types import Action, Observation, TrajectorySegment

# ----------------------------------------------------------------------------- configuration


@dataclass
class Ros2Config:
    """Names on your robot. joint_names: arm name (as in the RobotModel) -> the robot's 7 joint
    names in the model's order; empty means the model's own names (e.g. left_joint_1...)."""

    color_topic: str = "/camera/color/image_raw"
    depth_topic: str = "/camera/aligned_depth_to_color/image_raw"
    info_topic: str = "/camera/color/camera_info"
    joint_state_topic: str = "/joint_states"
    world_frame: str = "table"
    camera_frame: str = "camera_color_optical_frame"
    trajectory_actions: dict[str, str] = field(default_factory=lambda: {
        "left": "/left_arm_controller/follow_joint_trajectory",
        "right": "/right_arm_controller/follow_joint_trajectory"})
    gripper_actions: dict[str, str] = field(default_factory=lambda: {
        "left": "/left_gripper_controller/gripper_cmd",
        "right": "/right_gripper_controller/gripper_cmd"})
    joint_names: dict[str, tuple[str, ...]] = field(default_factory=dict)
    speed_fraction: float = 0.3
    """Of the model's joint speed limits, when timing a path (the simulator uses 0.5)."""
    min_waypoint_s: float = 0.05
    settle_s: float = 0.5
    """Wait after an action before the next frame (objects come to rest)."""
    frame_timeout_s: float = 5.0
    belief_topic: str = "/cluttersearch/belief"
    shadows_topic: str = "/cluttersearch/shadows"
    octomap_topic: str = "/cluttersearch/octomap"
    """octomap_msgs/Octomap of the belief ("" publishes none)."""


@dataclass
class Frame:
    """One synchronised set of messages (any objects with the sensor_msgs fields) and the
    camera pose: world_from_camera (4, 4) float64, metres, OpenCV optical frame."""

    color: Any
    depth: Any
    info: Any
    joint_state: Any
    world_from_camera: np.ndarray


class Transport(Protocol):
    """The ROS traffic the world needs."""

    def next_frame(self) -> Frame:
        """The newest colour, depth, info and joint-state messages taken after this call."""
        ...

    def joint_state(self) -> Any:
        """The newest sensor_msgs/JointState."""
        ...

    def follow_trajectory(self, arm: str, joint_names: tuple[str, ...],
                          points: list[tuple[np.ndarray, float]]) -> None:
        """Run (positions (7,) radians, time from start s) points on one arm; block until
        done (raise on a rejected or failed goal)."""
        ...

    def command_gripper(self, arm: str, opening_m: float) -> None:
        """Set the gripper opening (metres between the fingers); block until done."""
        ...

    def publish_cloud(self, topic: str, cloud) -> None:
        """Publish a cluttersearch.mapping.export.Cloud as sensor_msgs/PointCloud2."""
        ...

    def publish_octomap(self, topic: str, message) -> None:
        """Publish a cluttersearch.mapping.export.OctomapMessage as octomap_msgs/Octomap (a
        transport without octomap_msgs drops it)."""
        ...

    def close(self) -> None: ...


# ------------------------------------------------------------------------------- conversions


def color_array(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB from a sensor_msgs/Image in rgb8 or bgr8."""
    if msg.encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"colour image encoding {msg.encoding!r}: expected rgb8 or bgr8")
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)
    image = rows[:, : msg.width * 3].reshape(msg.height, msg.width, 3)
    return np.ascontiguousarray(image[..., ::-1] if msg.encoding == "bgr8" else image)


def depth_metres(msg) -> np.ndarray:
    """(H, W) float32 metres, 0 = no return, from a sensor_msgs/Image in 32FC1 (metres; NaN and
    inf become 0) or 16UC1 (millimetres)."""
    dtypes = {"32FC1": np.float32, "16UC1": np.uint16}
    if msg.encoding not in dtypes:
        raise ValueError(f"depth image encoding {msg.encoding!r}: expected 32FC1 or 16UC1")
    dtype = np.dtype(dtypes[msg.encoding]).newbyteorder(">" if msg.is_bigendian else "<")
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)
    depth = rows[:, : msg.width * dtype.itemsize].copy().view(dtype).reshape(msg.height,
                                                                             msg.width)
    depth = depth.astype(np.float32)
    if msg.encoding == "16UC1":
        depth /= 1000.0
    depth[~np.isfinite(depth)] = 0.0
    return depth


def intrinsics(info) -> np.ndarray:
    """(3, 3) float64 K from a sensor_msgs/CameraInfo."""
    return np.asarray(info.k, dtype=np.float64).reshape(3, 3)


class JointNames:
    """The robot's joint names of every arm of a RobotModel (Ros2Config.joint_names, or the
    model's own)."""

    def __init__(self, robot, config: Ros2Config):
        self.by_arm = {arm.name: tuple(config.joint_names.get(arm.name, arm.joint_names))
                       for arm in robot.arms}
        for arm, names in self.by_arm.items():
            if len(names) != 7:
                raise ValueError(f"Ros2Config.joint_names[{arm!r}]: {len(names)} names, "
                                 "expected 7")

    def positions(self, joint_state) -> dict[str, np.ndarray]:
        """arm -> (7,) float64 radians from a sensor_msgs/JointState (a missing joint is an
        error naming it)."""
        index = {name: i for i, name in enumerate(joint_state.name)}
        out = {}
        for arm, names in self.by_arm.items():
            missing = [n for n in names if n not in index]
            if missing:
                raise ValueError(f"joint states lack {missing} of arm {arm!r}")
            out[arm] = np.array([joint_state.position[index[n]] for n in names], np.float64)
        return out


def timed_points(segment: TrajectorySegment, start: np.ndarray, speed_limits: np.ndarray,
                 min_waypoint_s: float) -> list[tuple[np.ndarray, float]]:
    """(positions, time from start) for every waypoint of a segment, each waypoint reached at
    the speed its slowest joint allows (speed_limits (7,) rad/s, already scaled)."""
    points, t, current = [], 0.0, np.asarray(start, np.float64)
    for waypoint in np.asarray(segment.joint_path, np.float64):
        t += max(float(np.max(np.abs(waypoint - current) / speed_limits)), min_waypoint_s)
        points.append((waypoint.copy(), t))
        current = waypoint
    return points


def observation_from_frame(frame: Frame, joints: JointNames) -> Observation:
    """The loop's Observation from one frame of messages."""
    rgb, depth = color_array(frame.color), depth_metres(frame.depth)
    if rgb.shape[:2] != depth.shape:
        raise ValueError(f"colour {rgb.shape[:2]} and depth {depth.shape} images differ in "
                         "size: register the depth image to the colour camera")
    return Observation(rgb=rgb, depth=depth, K=intrinsics(frame.info),
                       world_from_camera=np.asarray(frame.world_from_camera, np.float64),
                       joint_positions=joints.positions(frame.joint_state))


# ------------------------------------------------------------------------------------ world


class Ros2World:
    """cluttersearch's World over a Transport. robot: the RobotModel the planner uses (its
    arm names key the config's actions; its speed limits time the paths)."""

    def __init__(self, transport: Transport, config: Ros2Config, robot):
        self.transport, self.config, self.robot = transport, config, robot
        self.joints = JointNames(robot, config)

    def observe(self) -> Observation:
        return observation_from_frame(self.transport.next_frame(), self.joints)

    def joint_positions(self) -> dict[str, np.ndarray]:
        return self.joints.positions(self.transport.joint_state())

    def execute(self, action: Action) -> None:
        arm = self.robot.arm(action.arm)
        names = self.joints.by_arm[arm.name]
        limits = arm.speed_limits * self.config.speed_fraction
        for segment in action.segments:
            if segment.gripper_opening is not None:
                self.transport.command_gripper(arm.name, segment.gripper_opening)
            start = self.joint_positions()[arm.name]
            points = timed_points(segment, start, limits, self.config.min_waypoint_s)
            if points:
                self.transport.follow_trajectory(arm.name, names, points)
            if segment.hold_s:
                threading.Event().wait(segment.hold_s)
        threading.Event().wait(self.config.settle_s)

    def close(self) -> None:
        self.transport.close()

    def __enter__(self) -> Ros2World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class BeliefPublisher:
    """An `on_decision` callback for run_episode: publishes each decision's belief and
    shadows (mapping.export.belief_clouds, ids as in episode.json) as PointCloud2 in the
    world frame."""

    def __init__(self, transport: Transport, config: Ros2Config):
        self.transport, self.config = transport, config

    def __call__(self, decision, observation) -> None:
        from cluttersearch.mapping.export import belief_clouds, point_cloud2

        clouds = belief_clouds(decision.belief, decision.shadows, decision.object_ids)
        topics = {"belief": self.config.belief_topic, "shadows": self.config.shadows_topic}
        for name, (points, fields) in clouds.items():
            self.transport.publish_cloud(topics[name],
                                         point_cloud2(points, fields, self.config.world_frame))
        if self.config.octomap_topic and self._octomap_available():
            from cluttersearch.mapping.export import octomap_message

            self.transport.publish_octomap(self.config.octomap_topic, octomap_message(
                decision.belief, self.config.world_frame))

    def _octomap_available(self) -> bool:
        """pyoctomap is installed (said once when it is not)."""
        if not hasattr(self, "_octomap"):
            try:
                import pyoctomap  # noqa: F401
                self._octomap = True
            except ImportError:
                print("note: no pyoctomap (pip install 'cluttersearch[bench]'): the belief "
                      "goes out as PointCloud2 only")
                self._octomap = False
        return self._octomap


class OperatorReferee:
    """Success and failure asked of the person at the robot after every action (a real robot
    has no simulator to judge; replace this with a tracker or the gripper's width if you have
    one)."""

    def __init__(self, ask=input):
        self.ask = ask
        self._left = False

    def target_lifted(self) -> bool:
        return self.ask("Is the target held and lifted clear of the table? [y/N] ").strip(
        ).lower().startswith("y")

    def target_in_workspace(self) -> bool:
        if not self._left:
            self._left = self.ask("Has the target left the table? [y/N] ").strip().lower(
            ).startswith("y")
        return not self._left


# ----------------------------------------------------------------------- rclpy transport


class RclpyTransport:
    """The Transport over rclpy: subscriptions keep the newest messages, tf2 gives the camera
    pose, action clients run trajectories and gripper commands. The node is spun in a
    background thread."""

    def __init__(self, node, config: Ros2Config):
        from control_msgs.action import FollowJointTrajectory, GripperCommand
        from rclpy.action import ActionClient
        from rclpy.executors import MultiThreadedExecutor
        from sensor_msgs.msg import CameraInfo, Image, JointState
        from tf2_ros import Buffer, TransformListener

        self.node, self.config = node, config
        self._latest: dict[str, Any] = {}
        self._lock = threading.Condition()
        for key, kind, topic in (("color", Image, config.color_topic),
                                 ("depth", Image, config.depth_topic),
                                 ("info", CameraInfo, config.info_topic),
                                 ("joints", JointState, config.joint_state_topic)):
            node.create_subscription(kind, topic, self._keeper(key), 10)
        self._tf = Buffer()
        self._tf_listener = TransformListener(self._tf, node)
        self._arms = {arm: ActionClient(node, FollowJointTrajectory, name)
                      for arm, name in config.trajectory_actions.items()}
        self._grippers = {arm: ActionClient(node, GripperCommand, name)
                          for arm, name in config.gripper_actions.items()}
        self._FollowJointTrajectory, self._GripperCommand = FollowJointTrajectory, GripperCommand
        self._publishers: dict[str, Any] = {}
        self._executor = MultiThreadedExecutor()
        self._executor.add_node(node)
        self._spin = threading.Thread(target=self._executor.spin, daemon=True)
        self._spin.start()

    def _keeper(self, key: str):
        def keep(msg):
            with self._lock:
                self._latest[key] = (self.node.get_clock().now(), msg)
                self._lock.notify_all()
        return keep

    def next_frame(self) -> Frame:
        asked = self.node.get_clock().now()
        with self._lock:
            fresh = self._lock.wait_for(lambda: all(
                key in self._latest and self._latest[key][0] > asked
                for key in ("color", "depth", "info", "joints")),
                timeout=self.config.frame_timeout_s)
            if not fresh:
                missing = [k for k in ("color", "depth", "info", "joints")
                           if k not in self._latest or self._latest[k][0] <= asked]
                raise TimeoutError(f"no new {missing} message within "
                                   f"{self.config.frame_timeout_s} s")
            msgs = {k: v[1] for k, v in self._latest.items()}
        return Frame(msgs["color"], msgs["depth"], msgs["info"], msgs["joints"],
                     self._world_from_camera(msgs["color"].header.stamp))

    def _world_from_camera(self, stamp) -> np.ndarray:
        from rclpy.duration import Duration
        from rclpy.time import Time
        from scipy.spatial.transform import Rotation

        t = self._tf.lookup_transform(self.config.world_frame, self.config.camera_frame,
                                      Time.from_msg(stamp), timeout=Duration(seconds=1.0))
        q, p = t.transform.rotation, t.transform.translation
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        pose[:3, 3] = (p.x, p.y, p.z)
        return pose

    def joint_state(self):
        with self._lock:
            if "joints" not in self._latest:
                self._lock.wait_for(lambda: "joints" in self._latest,
                                    timeout=self.config.frame_timeout_s)
            return self._latest["joints"][1]

    def _run_goal(self, client, goal, what: str) -> None:
        if not client.wait_for_server(timeout_sec=self.config.frame_timeout_s):
            raise TimeoutError(f"{what}: action server not available")
        handle = client.send_goal_async(goal)
        while not handle.done():
            threading.Event().wait(0.01)
        if not handle.result().accepted:
            raise RuntimeError(f"{what}: goal rejected")
        result = handle.result().get_result_async()
        while not result.done():
            threading.Event().wait(0.01)

    def follow_trajectory(self, arm, joint_names, points) -> None:
        from builtin_interfaces.msg import Duration as DurationMsg
        from trajectory_msgs.msg import JointTrajectoryPoint

        goal = self._FollowJointTrajectory.Goal()
        goal.trajectory.joint_names = list(joint_names)
        for positions, t in points:
            point = JointTrajectoryPoint()
            point.positions = [float(v) for v in positions]
            point.time_from_start = DurationMsg(sec=int(t), nanosec=int((t % 1.0) * 1e9))
            goal.trajectory.points.append(point)
        self._run_goal(self._arms[arm], goal, f"{arm} arm trajectory")

    def publish_cloud(self, topic, cloud) -> None:
        from sensor_msgs.msg import PointCloud2, PointField

        if topic not in self._publishers:
            self._publishers[topic] = self.node.create_publisher(PointCloud2, topic, 1)
        msg = PointCloud2()
        msg.header.frame_id = cloud.frame_id
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.height, msg.width = cloud.height, cloud.width
        msg.fields = [PointField(name=f.name, offset=f.offset, datatype=f.datatype,
                                 count=f.count) for f in cloud.fields]
        msg.is_bigendian, msg.is_dense = cloud.is_bigendian, cloud.is_dense
        msg.point_step, msg.row_step = cloud.point_step, cloud.row_step
        msg.data = cloud.data
        self._publishers[topic].publish(msg)

    def publish_octomap(self, topic, message) -> None:
        try:
            from octomap_msgs.msg import Octomap
        except ImportError:  # octomap_msgs is not installed: nothing to publish it as
            return
        if topic not in self._publishers:
            self._publishers[topic] = self.node.create_publisher(Octomap, topic, 1)
        msg = Octomap()
        msg.header.frame_id = message.frame_id
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.binary, msg.id, msg.resolution = message.binary, message.id, message.resolution
        msg.data = np.frombuffer(message.data, np.int8).tolist()
        self._publishers[topic].publish(msg)

    def command_gripper(self, arm, opening_m) -> None:
        goal = self._GripperCommand.Goal()
        goal.command.position = float(opening_m)
        goal.command.max_effort = 40.0
        self._run_goal(self._grippers[arm], goal, f"{arm} gripper")

    def close(self) -> None:
        self._executor.shutdown()
        self.node.destroy_node()
