"""Robot models as data: arms (mount pose, joints, limits, parked pose, gripper) and the frame
they stand on. Kinematics, IK, collision spheres, the planner and the simulator all read a
`RobotModel`; one arm or two is a different model, not different code.

Models by name (`robot_model`):
- ``dual-iiwa7`` (the default, the paper's robot): two KUKA LBR iiwa 7 R800 arms with parallel
  grippers, mounted on a frame behind the table's +x edge with their bases horizontal, the
  base z axis pointing toward -x (quaternion w, x, y, z = 0.7071, 0, -0.7071, 0), at
  x = 0.49, y = +-0.30, 0.70 m above the table top; the shoulders sit at x = 0.15. Each stands
  on a post of its own, so the head camera behind them looks between the arms; parked, each arm
  folds up and back over its mount, above the camera's view.
  Measured with `cluttersearch robot reach`: see docs/robot.md.
- ``iiwa7``: one upright arm on a pedestal at the scene's `robot.base` (the model of scene
  files written before the two-arm robot).

Frames: `world_from_base` is the arm's mount in the table frame (metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

from . import iiwa7

DEFAULT_ROBOT = "dual-iiwa7"
FLOOR_Z = -0.75  # metres, the floor below the table top (also world/builder.py)

DUAL_BASE_X = 0.49
DUAL_BASE_Y = 0.30
DUAL_BASE_Z = 0.70
DUAL_MOUNT_QUAT = (0.70710678, 0.0, -0.70710678, 0.0)  # base z toward -x
DUAL_PARKED = np.array([0.0, 1.57, 0.0, -1.57, 0.0, 0.0, 0.0])
"""Folds each arm of the two-arm robot back over its mount, clear of the camera's view."""


FREE_SPEED_FRACTION = 0.5
"""ExecutionConfig.free_speed_fraction's default."""
STALL_CHECKS = ("waypoint", "segment")
"""ExecutionConfig.stall_checks' values (world.sim.SimWorld.follow)."""
FAST_SEGMENTS = ("free", "home", "clear")
"""ExecutionConfig.fast_segments' values."""


@dataclass(frozen=True)
class ExecutionConfig:
    """How the robot runs a planned action's joint paths (the simulation reads it, as a real
    robot's driver would)."""

    free_speed_fraction: float = FREE_SPEED_FRACTION
    """Of the joint speed limits, on the segments in free space (world.sim.FREE_SPACE_SEGMENTS:
    the approach from home and the way home); near objects the arm moves at
    world.sim.SPEED_FRACTION of them. Recorded in episode.json as `free_speed_fraction`."""
    stall_checks: str = "waypoint"
    """When the stall guard checks an arm's lag (world.sim.STALL_CHECKS): "waypoint" (the
    default) every 25 physics steps between two waypoints, never on a path whose waypoints
    lie closer; "segment" every 25 steps of the whole segment, with a lag threshold that
    grows with the speed tracked above half the limits. Recorded as `stall_checks`."""
    fast_segments: str = "free"
    """Which segments run at free_speed_fraction: "free" (the default) every segment in free
    space (world.sim.FREE_SPACE_SEGMENTS), "home" only the way home, the approach from
    home at world.sim.SPEED_FRACTION as near objects, or "clear" the way home and the
    approach's part the planner marked clear of the belief's occupied and hidden space
    (TrajectorySegment.clear_until; needs planner.clear_margin), the rest of it at
    world.sim.SPEED_FRACTION. Recorded as `fast_segments`."""

    def __post_init__(self) -> None:
        if not 0.0 < self.free_speed_fraction <= 1.0:
            raise ValueError(f"ExecutionConfig.free_speed_fraction {self.free_speed_fraction!r}:"
                             " expected a share of the joint speed limits in (0, 1]")
        for name, allowed in (("stall_checks", STALL_CHECKS), ("fast_segments", FAST_SEGMENTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"ExecutionConfig.{name} {getattr(self, name)!r}: expected "
                                 f"one of {', '.join(allowed)}")


@dataclass(frozen=True)
class FrameBox:
    """A static box of the robot's frame: centre and half sizes (metres, world, axis-aligned)."""

    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]
    rgba: str = "0.35 0.35 0.38 1"


@dataclass(frozen=True)
class ArmSpec:
    """One iiwa 7 arm with its gripper. name: unique in the robot ("left", "right", "arm");
    every MJCF name of the arm starts with `prefix`. mount_position (3,) metres and
    mount_quaternion (w, x, y, z) place its base in the table frame. parked: (7,) radians, the
    pose it starts in and returns to after every action. ik_seeds: (K, 7) radians tried first."""

    name: str
    mount_position: tuple[float, float, float]
    mount_quaternion: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    parked: tuple[float, ...] = tuple(iiwa7.HOME_CONFIGURATION)
    color: str = "0.9 0.45 0.1 1"

    @property
    def prefix(self) -> str:
        return f"{self.name}_"

    @property
    def joint_names(self) -> tuple[str, ...]:
        return iiwa7.joint_names(self.prefix)

    @property
    def lower(self) -> np.ndarray:
        """(7,) float64 radians."""
        return -iiwa7.JOINT_LIMITS

    @property
    def upper(self) -> np.ndarray:
        """(7,) float64 radians."""
        return iiwa7.JOINT_LIMITS.copy()

    @property
    def speed_limits(self) -> np.ndarray:
        """(7,) float64 rad/s."""
        return iiwa7.JOINT_SPEED_LIMITS.copy()

    @property
    def parked_q(self) -> np.ndarray:
        return np.array(self.parked, dtype=np.float64)

    @property
    def max_opening(self) -> float:
        """Metres between the finger pads, fully open."""
        return iiwa7.MAX_OPENING

    @property
    def world_from_base(self) -> np.ndarray:
        """(4, 4) float64, the mount pose in the table frame."""
        w, x, y, z = self.mount_quaternion
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
        pose[:3, 3] = self.mount_position
        return pose

    def bodies_xml(self) -> str:
        return iiwa7.arm_bodies_xml(self.prefix, self.mount_position, self.mount_quaternion,
                                    self.color)

    def actuators_xml(self) -> str:
        return iiwa7.actuators_xml(self.prefix)

    def kinematics_xml(self) -> str:
        """A model holding only this arm: its own kinematic model, for IK and planning."""
        return f"""<mujoco model="{self.name}_kinematics">
  <compiler angle="degree" inertiafromgeom="false"/>
  <option gravity="0 0 0"/>
  <default>{iiwa7.robot_defaults_xml()}</default>
  <worldbody>
{self.bodies_xml()}
  </worldbody>
</mujoco>"""


@dataclass(frozen=True)
class RobotModel:
    """A robot: its arms and the static frame they are mounted on."""

    name: str
    arms: tuple[ArmSpec, ...]
    frame: tuple[FrameBox, ...] = field(default_factory=tuple)
    description: str = ""

    def __post_init__(self) -> None:
        names = [a.name for a in self.arms]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"robot {self.name!r}: arm names must be unique and non-empty, "
                             f"got {names}")

    def arm(self, name: str) -> ArmSpec:
        for arm in self.arms:
            if arm.name == name:
                return arm
        raise KeyError(f"robot {self.name!r} has no arm {name!r} (arms: "
                       f"{', '.join(a.name for a in self.arms)})")

    @property
    def arm_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.arms)

    def parked(self) -> dict[str, np.ndarray]:
        """arm name -> (7,) parked configuration, radians."""
        return {a.name: a.parked_q for a in self.arms}

    def frame_xml(self) -> str:
        """<geom>s of the frame (class "frame": objects touch it, the robot does not)."""
        return "\n".join(
            f'<geom name="{self.name}_frame_{k}" class="frame" type="box" '
            f'size="{b.half_size[0]} {b.half_size[1]} {b.half_size[2]}" '
            f'pos="{b.centre[0]} {b.centre[1]} {b.centre[2]}" rgba="{b.rgba}"/>'
            for k, b in enumerate(self.frame))

    def worldbody_xml(self) -> str:
        return self.frame_xml() + "\n" + "\n".join(a.bodies_xml() for a in self.arms)

    def actuators_xml(self) -> str:
        return "\n".join(a.actuators_xml() for a in self.arms)

    @cached_property
    def frame_boxes(self) -> np.ndarray:
        """(B, 2, 3) float64: each frame box's lower and upper corner, metres, world."""
        if not self.frame:
            return np.zeros((0, 2, 3))
        c = np.array([b.centre for b in self.frame])
        h = np.array([b.half_size for b in self.frame])
        return np.stack([c - h, c + h], axis=1)


def dual_iiwa7() -> RobotModel:
    """The paper's robot: two iiwa 7 arms on a frame behind the table (module docstring)."""
    x, y, z = DUAL_BASE_X, DUAL_BASE_Y, DUAL_BASE_Z
    arms = tuple(ArmSpec(name, (x, side * y, z), DUAL_MOUNT_QUAT, tuple(DUAL_PARKED), color)
                 for name, side, color in (("left", 1.0, "0.9 0.45 0.1 1"),
                                           ("right", -1.0, "0.85 0.5 0.15 1")))
    frame = []
    for side in (1.0, -1.0):  # a mount plate behind each base and a post under it
        frame.append(FrameBox((x + 0.03, side * y, z), (0.03, 0.09, 0.09)))
        post_top = z - 0.09
        frame.append(FrameBox((x + 0.03, side * y, (FLOOR_Z + post_top) / 2),
                              (0.03, 0.03, (post_top - FLOOR_Z) / 2)))
    return RobotModel("dual-iiwa7", arms, tuple(frame),
                      "two KUKA LBR iiwa 7 R800 arms on a frame behind the table (the paper's)")


def single_iiwa7(base: tuple[float, float, float]) -> RobotModel:
    """One upright iiwa 7 on a pedestal with its base at `base` (metres, table frame)."""
    pedestal_top = base[2]
    frame = (FrameBox((base[0], base[1], (FLOOR_Z + pedestal_top) / 2),
                      (0.1, 0.1, (pedestal_top - FLOOR_Z) / 2), "0.4 0.4 0.4 1"),)
    return RobotModel("iiwa7", (ArmSpec("arm", tuple(float(v) for v in base)),), frame,
                      "one upright KUKA LBR iiwa 7 R800 on a pedestal")


ROBOT_MODELS = ("dual-iiwa7", "iiwa7")


def robot_model(name: str, base: tuple[float, float, float] | None = None) -> RobotModel:
    """A robot model by name (ROBOT_MODELS); `base` places the one-arm model."""
    if name == "dual-iiwa7":
        return dual_iiwa7()
    if name == "iiwa7":
        return single_iiwa7(base if base is not None else (0.5, 0.0, 0.0))
    raise ValueError(f"unknown robot model {name!r} (known: {', '.join(ROBOT_MODELS)})")
