"""Segmenters turn an observation into object segments (0 = table, background, robot).

Every segmenter implements :class:`Segmenter` and is registered by name in SEGMENTERS, so a
class-agnostic segmenter can replace the `oracle` without touching the rest of the loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..sensing.camera import valid_depth
from ..types import Observation, Segmentation


class Segmenter(Protocol):
    name: str

    def segment(self, observation: Observation) -> Segmentation:
        """-> labels (H, W) int32: 0 for table/background/robot, 1..K for object segments."""
        ...


class PerceptionError(RuntimeError):
    """The observation cannot be segmented (for example: no ground truth for `oracle`)."""


class OracleSegmenter:
    """The simulator's ground-truth segmentation (labelled "oracle" in every output).

    Pixels without a depth return are set to 0: they give no 3-D point for any segment.
    """

    name = "oracle"

    def segment(self, observation: Observation) -> Segmentation:
        labels = observation.ground_truth_labels
        if labels is None:
            raise PerceptionError("the oracle segmenter needs the simulator's ground-truth "
                                  "segmentation; on a real robot use another segmenter")
        labels = np.where(valid_depth(observation.depth), labels, 0).astype(np.int32)
        return Segmentation(labels=labels, source=self.name)


@dataclass(frozen=True)
class SegmenterContext:
    """What a segmenter may know besides the image: the workspace box (table frame, metres)
    and the robot model (`robot.model.RobotModel`), whose own kinematics give the robot's
    shape at the frame's joint state."""

    workspace_lower: tuple[float, float, float]
    workspace_upper: tuple[float, float, float]
    robot: object | None = None


def robot_spheres_function(robot) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
    """joint state (arm name -> (7,) radians) -> (S, 4) spheres covering every arm, world
    frame, metres, with its fingers both closed and fully open (the joint state does not say
    how far they are open). An arm missing from the joint state is taken at its parked pose."""
    from ..robot.collision import RobotSpheres
    from ..robot.kinematics import kinematics_for

    arms = [(arm, RobotSpheres(kinematics_for(arm))) for arm in robot.arms]

    def spheres(joint_positions: dict[str, np.ndarray]) -> np.ndarray:
        out = []
        for arm, s in arms:
            q = joint_positions.get(arm.name, arm.parked_q)
            out += [s.at(q), s.at(q, arm.max_opening)[s.is_hand]]
        return np.vstack(out)

    return spheres


def _scenecut(context: SegmenterContext) -> Segmenter:
    from .scenecut import SceneCutSegmenter

    spheres = robot_spheres_function(context.robot) if context.robot is not None else None
    return SceneCutSegmenter(context.workspace_lower, context.workspace_upper, spheres)


SEGMENTERS: dict[str, Callable[[SegmenterContext], Segmenter]] = {
    "scenecut": _scenecut,
    "oracle": lambda context: OracleSegmenter(),
}
DEFAULT_SEGMENTER = "scenecut"


def make_segmenter(name: str, context: SegmenterContext) -> Segmenter:
    if name not in SEGMENTERS:
        raise ValueError(f"unknown segmenter {name!r} (available: {', '.join(SEGMENTERS)})")
    return SEGMENTERS[name](context)
