"""The three primitives as Cartesian hand paths plus the object motion they should cause.

Push (authors' parameters): a palm push in the table plane along a direction, in 1.5 cm
steps, 15 to 20 steps, starting 22.5 cm behind the object's centroid; the object is predicted
to move by the part of the stroke left after the hand reaches it. Slide: grasp, drag in the
table plane to a goal drawn uniformly on the table (0.20 m border) with a random yaw, release.
Pick: grasp, lift clear; for non-targets, carry to a goal drawn like Slide's and place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..robot.iiwa7 import MAX_OPENING
from ..robot.poses import tool_pose_down, tool_poses_down, tool_poses_down_at
from ..types import Workspace
from .prism import GRASP_MARGIN, Grasp, Prism

PUSH_STEP = 0.015
PUSH_STEPS = (15, 20)
PUSH_BACKOFF = 0.225
PUSH_HAND_HALF_DEPTH = 0.012  # metres from the TCP to the finger face that pushes
PUSH_START_CLEARANCE = 0.05  # metres from the TCP to the object's hull at a near push start
PUSH_HEIGHT = (0.04, 0.08)  # TCP height range, metres
APPROACH_HEIGHT = 0.12  # metres above a start pose, for the collision-free approach
SLIDE_STEP = 0.015
SLIDE_LIFT = 0.01
SLIDE_BORDER = 0.20
SLIDE_MAX_YAW = np.pi / 2
PICK_LIFT = 0.20  # metres, a pick-and-place of clutter
TARGET_PICK_LIFT = 0.15  # metres: the retrieval needs the target 10 cm clear; lower lifts
# reach farther (at the table's corners a 20 cm lift left IK, on development scenes)


@dataclass
class Phase:
    """A stretch of Cartesian poses ((4, 4) world_from_tool each) run with one gripper command."""

    poses: list[np.ndarray]
    gripper_opening: float | None
    label: str
    hold_s: float = 0.0


@dataclass
class Candidate:
    """A primitive applied to one object: its hand path and the predicted object motion."""

    primitive: str
    label: int
    motion: np.ndarray  # (4, 4) world_from_world rigid motion predicted for the object
    phases: list[Phase]
    parameters: dict[str, Any]
    start_check: np.ndarray  # (4, 4) hand pose that must be collision-free
    start_check_excludes_object: bool
    direction_reference: np.ndarray  # (2,) point whose offset from the scene centroid is "out"
    grasp: Grasp | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _planar_motion(pivot_xy: np.ndarray, goal_xy: np.ndarray, dyaw: float) -> np.ndarray:
    """(4, 4) rotation by dyaw about the vertical through pivot, then pivot -> goal."""
    c, s = np.cos(dyaw), np.sin(dyaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = goal_xy - T[:2, :2] @ pivot_xy
    return T


def _line(a: np.ndarray, b: np.ndarray, step: float) -> list[np.ndarray]:
    n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
    return [a + (b - a) * (k / n) for k in range(1, n + 1)]


PUSH_DIRECTIONS = ("sideways", "uniform")
"""How a push's direction is drawn: "sideways" (the default, as the authors' code): across
the camera's viewing ray through the sampled shadow point (or the object's centroid), to
either side, so the object uncovers its shadow instead of being shoved into it; "uniform":
any direction in the table plane (before 0.2.0)."""


def make_push(label: int, prism: Prism, rng: np.random.Generator,
              camera_xy: np.ndarray | None = None, shadow_point: np.ndarray | None = None,
              directions: str = "sideways", near_start: bool = True,
              turn_deg: float = 0.0) -> Candidate:
    """A push of PUSH_STEPS steps drawn uniformly, its direction drawn as `directions` says
    (PUSH_DIRECTIONS; sideways needs camera_xy (2,) metres, table frame): sideways, turned
    away from the camera by an angle drawn uniformly in [0, turn_deg] degrees (0: exactly
    sideways, the authors'), so that the hand starts on the object's seen side, never in
    its shadow; near_start as push_candidate."""
    if directions == "sideways" and camera_xy is not None:
        through = shadow_point if shadow_point is not None else prism.centroid_xy
        side = 1.0 if rng.random() < 0.5 else -1.0
        turn = float(np.deg2rad(rng.uniform(0.0, turn_deg))) if turn_deg > 0.0 else 0.0
        angle = float(viewing_ray_angle(camera_xy, through) + side * (np.pi / 2 - turn))
    else:
        angle = float(rng.uniform(-np.pi, np.pi))
    steps = int(rng.integers(PUSH_STEPS[0], PUSH_STEPS[1] + 1))
    return push_candidate(label, prism, angle, steps, near_start)


def viewing_ray_angle(camera_xy: np.ndarray, through_xy: np.ndarray) -> float:
    """Heading (radians, table frame) of the camera's viewing ray from camera_xy through
    through_xy ((2,) metres each, or longer: the first two taken)."""
    ray = np.asarray(through_xy, np.float64)[:2] - np.asarray(camera_xy, np.float64)[:2]
    return float(np.arctan2(ray[1], ray[0]))


def sideways_mirror(angle: float, camera_xy: np.ndarray, through_xy: np.ndarray) -> float:
    """The heading (radians, table frame) mirrored about the camera's viewing ray through
    `through_xy` (2,) metres: a sideways push's other side, turned as much from the ray."""
    return float(2.0 * viewing_ray_angle(camera_xy, through_xy) - angle)


def capped_push(label: int, prism: Prism, angle: float, steps: int, near_start: bool,
                max_displacement: float) -> Candidate:
    """push_candidate with its steps cut, one at a time, until the predicted displacement is
    at most `max_displacement` metres (or one stroke step is left)."""
    cand = push_candidate(label, prism, angle, steps, near_start)
    while (cand.parameters["predicted_displacement_m"] > max_displacement
           and cand.parameters["stroke_steps"] > 1):
        steps -= 1
        cand = push_candidate(label, prism, angle, steps, near_start)
    return cand


def push_candidate(label: int, prism: Prism, angle: float, steps: int,
                   near_start: bool = True, retreat_back: bool = False) -> Candidate:
    """A push of the object along `angle` (radians, table frame) for `steps` PUSH_STEP steps
    from PUSH_BACKOFF metres behind its centroid (the paper's push).

    near_start: the hand comes down on the stroke's lattice just PUSH_START_CLEARANCE behind
    the object's hull instead (the steps before it are left out), so that the push ends where
    the paper's would and moves the object as far, but its start does not land on a
    neighbour 22 cm away or out of reach, and a wide object (more than PUSH_BACKOFF behind
    its centroid) can be pushed at all; the stroke is then longer by the steps added.
    retreat_back: the hand leaves the stroke's end up and back along the stroke, at 45
    degrees (APPROACH_HEIGHT up), instead of straight up: nearer the arm where the stroke
    ends at the edge of its reach."""
    d = np.array([np.cos(angle), np.sin(angle)])
    c = prism.centroid_xy
    lo, _ = prism.extent_along(d)
    behind = float(c @ d) - lo
    skip = 0  # PUSH_STEPs of the paper's stroke left out (negative: added before it)
    if near_start:
        skip = int(np.floor((PUSH_BACKOFF - behind - PUSH_START_CLEARANCE) / PUSH_STEP))
        skip = min(skip, steps - 1)
    back = PUSH_BACKOFF - skip * PUSH_STEP
    start_xy = c - back * d
    z = float(np.clip(0.5 * prism.zmax, *PUSH_HEIGHT))
    yaw = angle + np.pi / 2  # fingers side by side across the push
    start = np.array([*start_xy, z])
    above = start + [0, 0, APPROACH_HEIGHT]
    stroke = [np.array([*(start_xy + d * PUSH_STEP * k), z]) for k in range(1, steps - skip + 1)]
    end = stroke[-1]
    contact_travel = back - behind - PUSH_HAND_HALF_DEPTH
    displacement = max(0.0, (steps - skip) * PUSH_STEP - contact_travel)
    motion = np.eye(4)
    motion[:2, 3] = d * displacement

    def poses(points):
        return tool_poses_down_at(points, yaw)

    phases = [
        Phase(poses([above]), 0.0, "approach"),
        Phase(poses(_line(above, start, 0.03)), 0.0, "descend"),
        Phase(poses(stroke), 0.0, "push"),
        Phase(poses(_line(end, end + ([*(-d * APPROACH_HEIGHT), APPROACH_HEIGHT] if retreat_back
                                      else [0, 0, APPROACH_HEIGHT]), 0.03)), 0.0, "retreat"),
    ]
    return Candidate("push", label, motion, phases,
                     {"direction_deg": float(np.rad2deg(angle)), "steps": steps,
                      "stroke_steps": steps - skip,
                      "step_m": PUSH_STEP, "start": start.round(4).tolist(),
                      "predicted_displacement_m": round(displacement, 4)},
                     tool_pose_down(start, yaw), False, start_xy)


def sample_table_goal(workspace: Workspace, rng: np.random.Generator) -> np.ndarray:
    """(2,) a goal drawn uniformly on the table with SLIDE_BORDER metres of border."""
    x = rng.uniform(workspace.x[0] + SLIDE_BORDER, workspace.x[1] - SLIDE_BORDER)
    y = rng.uniform(workspace.y[0] + SLIDE_BORDER, workspace.y[1] - SLIDE_BORDER)
    return np.array([x, y])


def grasp_opening(grasp: Grasp) -> float:
    """Metres between the fingers as they descend to a grasp: its width plus a margin each
    side, at most the gripper's opening."""
    return min(grasp.width + GRASP_MARGIN * 2, MAX_OPENING)


def _grasp_phases(grasp: Grasp) -> tuple[list[Phase], float]:
    opening = grasp_opening(grasp)
    g = grasp.position
    above = g + [0, 0, APPROACH_HEIGHT]
    phases = [
        Phase([tool_pose_down(above, grasp.yaw)], opening, "approach"),
        Phase([tool_pose_down(p, grasp.yaw) for p in _line(above, g, 0.03)], opening, "descend"),
        Phase([tool_pose_down(g, grasp.yaw)], 0.0, "close", hold_s=0.5),
    ]
    return phases, opening


def make_slide(label: int, prism: Prism, grasp: Grasp, workspace: Workspace,
               rng: np.random.Generator) -> Candidate:
    """A slide to a goal drawn on the table (sample_table_goal) with a yaw drawn uniformly."""
    goal_xy = sample_table_goal(workspace, rng)
    dyaw = float(rng.uniform(-SLIDE_MAX_YAW, SLIDE_MAX_YAW))
    return slide_candidate(label, prism, grasp, goal_xy, dyaw)


def slide_candidate(label: int, prism: Prism, grasp: Grasp, goal_xy: np.ndarray, dyaw: float
                    ) -> Candidate:
    """Grasp, drag to goal_xy (2,) metres turning by dyaw radians, release."""
    goal_xy = np.asarray(goal_xy, np.float64)
    phases, opening = _grasp_phases(grasp)
    g = grasp.position
    lifted = g + [0, 0, SLIDE_LIFT]
    n = max(1, int(np.ceil(np.linalg.norm(goal_xy - g[:2]) / SLIDE_STEP)))
    s = np.arange(1, n + 1) / n  # the drag's waypoints, all at once
    drag_xy = g[:2] + (goal_xy - g[:2]) * s[:, None]
    drag = list(tool_poses_down(np.column_stack([drag_xy, np.full(n, lifted[2])]),
                                grasp.yaw + dyaw * s))
    end = np.array([*goal_xy, lifted[2]])
    phases += [
        Phase([tool_pose_down(lifted, grasp.yaw)], None, "lift"),
        Phase(drag, None, "drag"),
        Phase([tool_pose_down(end, grasp.yaw + dyaw)], opening, "release", hold_s=0.3),
        Phase([tool_pose_down(p, grasp.yaw + dyaw)
               for p in _line(end, end + [0, 0, APPROACH_HEIGHT], 0.03)], None, "retreat"),
    ]
    return Candidate("slide", label, _planar_motion(g[:2], goal_xy, dyaw), phases,
                     {"goal": goal_xy.round(4).tolist(), "yaw_deg": float(np.rad2deg(dyaw)),
                      "grasp": g.round(4).tolist(), "grasp_width_m": round(grasp.width, 4)},
                     tool_pose_down(g, grasp.yaw), True, prism.centroid_xy, grasp)


def make_pick(label: int, prism: Prism, grasp: Grasp, workspace: Workspace,
              rng: np.random.Generator, is_target: bool) -> Candidate:
    phases, opening = _grasp_phases(grasp)
    g = grasp.position
    top = g + [0, 0, TARGET_PICK_LIFT if is_target else PICK_LIFT]
    phases.append(Phase([tool_pose_down(p, grasp.yaw) for p in _line(g, top, 0.03)], None,
                        "lift"))
    params: dict[str, Any] = {"grasp": g.round(4).tolist(), "grasp_width_m": round(grasp.width, 4),
                              "grasp_yaw_deg": round(float(np.rad2deg(grasp.yaw)), 1)}
    motion = np.eye(4)
    motion[2, 3] = top[2] - g[2]
    if not is_target:
        goal_xy = sample_table_goal(workspace, rng)
        dyaw = float(rng.uniform(-SLIDE_MAX_YAW, SLIDE_MAX_YAW))
        over = np.array([*goal_xy, top[2]])
        place = np.array([*goal_xy, g[2] + 0.01])
        carry = []
        n = max(1, int(np.ceil(np.linalg.norm(over - top) / 0.04)))
        for k in range(1, n + 1):
            s = k / n
            carry.append(tool_pose_down(top + (over - top) * s, grasp.yaw + dyaw * s))
        yaw = grasp.yaw + dyaw
        phases += [
            Phase(carry, None, "carry"),
            Phase([tool_pose_down(p, yaw) for p in _line(over, place, 0.03)], None, "lower"),
            Phase([tool_pose_down(place, yaw)], opening, "release", hold_s=0.3),
            Phase([tool_pose_down(p, yaw) for p in _line(place, place + [0, 0, APPROACH_HEIGHT],
                                                         0.03)], None, "retreat"),
        ]
        motion = _planar_motion(g[:2], goal_xy, dyaw)
        params.update({"goal": goal_xy.round(4).tolist(), "yaw_deg": float(np.rad2deg(dyaw))})
    return Candidate("pick", label, motion, phases, params, tool_pose_down(g, grasp.yaw), True,
                     prism.centroid_xy, grasp)
