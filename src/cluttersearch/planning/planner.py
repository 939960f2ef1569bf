"""Action selection (paper Algorithm 1, GenMotion) with lazy feasibility checks.

Candidates (the authors' 25 pushes and 25 slides; non-targets are moved only by Push and
Slide, as in the paper, unless PlannerConfig.pick_place_non_targets adds pick_samples
pick-and-place moves) are scored first with a reward whose collision term counts only the
hand along its Cartesian path: an upper bound, because the arm can only add collisions. They
are then taken best first: the first time a candidate comes up, its start hand pose is checked
against the belief and, for every arm of the robot, IK is solved along its whole path (each
waypoint seeded by the previous) with the arm clear of the table, the robot's frame and the
other, parked arms; each feasible arm gets the candidate's exact reward (arm and hand
collisions) and goes back into the queue. When a candidate comes up with its exact reward,
RRT-Connect (`robot/rrt.py`, seeded from the agent's generator) plans a collision-free path
for that arm to its first pose; success makes it the action. When the target is visible, its
grasps are tried first (Pick: the retrieval) and the first feasible one is executed. When no
candidate is feasible, the objects they acted on are excluded and new candidates are sampled
for the others, up to selection_rounds rounds (denser beliefs, as with shape completion,
leave some objects without any collision-free push or grasp).
"""

from __future__ import annotations

import heapq
import itertools
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..mapping.grid import VoxelGrid
from ..mapping.layers import BeliefLayers
from ..mapping.raycast import first_occupied_toward
from ..mapping.shadows import Shadows
from ..mapping.sweep import dilate, footprint, swept_columns
from ..robot.collision import spheres_hit_voxels
from ..robot.model import ArmSpec, RobotModel
from ..robot.motion import JointSpacePlanner
from ..robot.reach import ArmReach
from ..robot.rrt import RRTConfig
from ..types import Action, Observation, RewardTerms, TrajectorySegment, Workspace
from . import reward
from .clear import NEAR_TABLE_Z, clear_approach
from .primitives import (
    APPROACH_HEIGHT,
    PUSH_STEPS,
    Candidate,
    capped_push,
    grasp_opening,
    make_pick,
    make_push,
    make_slide,
    push_candidate,
    sideways_mirror,
)
from .prism import TIP_TO_TCP, Grasp, Prism, object_prism, prism_grasps
from .selection import ObjectSelector


@dataclass
class PlannerConfig:
    push_samples: int = 25  # Push candidates drawn per selection round
    slide_samples: int = 25  # Slide candidates drawn per selection round
    pick_place_non_targets: bool = False  # the opt-in variant: also pick-and-place clutter
    pick_samples: int = 5  # pick-and-place samples per step when that variant is on
    tau_greedy: float = 0.9  # the paper's tau: chance of the object with the most shadow
    weights: tuple[float, float, float, float] = reward.WEIGHTS
    """The paper's w: information (per voxel), dispersion, direction, collision (per
    colliding waypoint)."""
    max_ik_checks: int = 40  # candidates whose feasibility (IK, RRT) is checked per step, at most
    grasps_per_slide: int = 3  # grasp points tried per sampled Slide
    motion: RRTConfig = field(default_factory=RRTConfig)  # approach paths (RRT-Connect)
    selection_rounds: int = 3  # when no candidate is feasible, resample without those objects
    push_directions: str = "sideways"
    """primitives.PUSH_DIRECTIONS: "sideways" to the viewing ray through the sampled shadow
    point (the authors'), or "uniform" (before 0.2.0)."""
    sweep_weight: float = 0.0
    """Weight of the reward's sweep term (planning.reward.sweep: hidden voxels a candidate
    drags its object or the hand through), per voxel, negative to penalise; 0 (the default)
    leaves the term out (it is then neither computed nor recorded: `sweep` reads 0). On
    the development set -1/2000 (a hidden voxel swept costs what a revealed one gains) and
    -1/500 changed neither successes nor actions measurably (docs/decision-layer.md)."""
    push_side: str = "drawn"
    """Which side a sideways push goes (PUSH_SIDES): "drawn" (the authors'), either side at
    random; "clearer": of the drawn push and its mirror about the viewing ray (same steps,
    same turn), the one whose hand and object sweep fewer hidden voxels below 10 cm
    (planning.reward.sweep; a tie keeps the drawn one), so that the hand does not stroke
    into the hidden space beside the object (where the ball may lie); the other sides are
    tried, as a pass of their own, only when no kept candidate of a round is feasible
    (before turned pushes). "inward": of the two, the one heading more toward the
    workspace's centre (the other tried as with "clearer"): where the cluster stands near the
    table's edge, a push toward it can throw a ball hidden on that side off the table."""
    push_side_min_swept: int = 0
    """With push_side "clearer": a drawn push is put on its other side only when it sweeps at
    least this many hidden voxels (and the other side fewer); 0: whenever the other side
    sweeps fewer. About 450 is the target ball's volume (9.5 cm) at 1 cm voxels."""
    sweep_completed: bool = False
    """Whether the hidden voxels a candidate sweeps (planning.reward.sweep: push_side
    "clearer", push_side_min_swept and sweep_weight read it) include completed ones:
    completion's guess of an object's unseen back is space no camera saw, where the ball may
    lie, and without this a completed agent's sweep counts none of the ball's place that the
    network filled. Off (the default, before 0.16.0): shadow voxels only."""
    push_reveal_margin: float | None = None
    """Metres: when set, a push's stroke is cut (primitives.capped_push) so that its object
    moves at most its own extent along the push plus this much: just beside where it stood,
    which uncovers its shadow, instead of up to the paper's 0.2-0.3 m into whatever lies
    beyond. None (the default): the paper's stroke of PUSH_STEPS steps."""
    spare_target: bool = False
    """When the target is visible but no grasp of it is feasible, drop the pushes and slides
    of other objects whose hand or object would sweep its columns (widened by SPARE_MARGIN),
    unless none is left: moving a blocker should not knock the target away. Off (the
    default): as the paper. Dropping them without that fallback ended 9 and 11 of 60
    development episodes (completion, full) with no feasible action (docs/decision-layer.md)."""
    finger_clearance: bool = True
    """Every grasp (Slide, Pick) is feasible only when its open fingers clear the table and
    the other objects' seen voxels (completion's left out) at the grasp and on the way down
    to it (open_finger_spheres; the target's grasps: every voxel of its neighbours): the
    paper's "initial pose of the hand must be free from collisions", with the hand open.
    Off (before 0.5.0): the target's grasps were checked at the grasp only, other grasps only
    with the hand closed. When no candidate passes this and arm_clearance, `plan` tries again
    without both (touching a neighbour beats giving up the episode)."""
    push_unreachable_target: bool = True
    """When the target is visible and every grasp of it that clears its neighbours is out of
    every arm's reach, push it toward the workspace's centre (the first feasible of
    REACH_PUSH_TURNS, a short push) before acting on anything else. Off (before 0.5.0): the
    blockers were moved, which cannot bring it within reach; on a development scene the ball,
    knocked onto a box at the table's edge, was seen and not picked for 12 actions."""
    arm_clearance: bool = True
    """A candidate is feasible only when the arm's links (the hand left out: the reward counts
    its collisions) touch no other object's seen voxels at any waypoint of its hand path. Off
    (before 0.5.0): the links were checked against the table, the frame and the other arm
    only. Relaxed with finger_clearance when nothing passes both."""
    safe_return: bool = True
    """The way home after an action is planned (RRT-Connect) around the belief's occupied
    voxels, the acted-on object at its predicted place, and its hidden space (without the
    hidden space when the hand starts inside it); a straight joint-space line only when no
    path is found. Off (before 0.5.0): always the straight line, which swept clutter and the
    hidden ball off the table on development scenes."""
    clear_margin: float | None = None
    """Metres: when set, the approach path from home is marked clear up to where the arm,
    its spheres grown by this much, first meets an occupied or hidden voxel of the belief
    above the table (`clear_approach`; a waypoint is inserted there), so that the robot may
    run that part at its free-space speed (execution.fast_segments "clear" needs it). None
    (the default): not marked, the path as planned."""
    push_turn_deg: float = 45.0
    """When no candidate of a selection round is feasible, the round is drawn again with its
    sideways pushes turned away from the camera (toward pushing the object along the viewing
    ray) by an angle drawn uniformly in [0, push_turn_deg] degrees, the hand still starting on
    the seen side. 0 (before 0.6.0): never; on development scenes a pitcher wedged between two
    neighbours hid the ball, both of its sideways pushes started on a neighbour at every step,
    and `oracle-target` reached the move limit. Turned pushes for every candidate lost more
    balls (they push the object into its own shadow), so they are only the fallback."""
    near_push_start: bool = True
    """A push's hand comes down PUSH_START_CLEARANCE behind the object's hull, on the paper's
    stroke, which it follows to the paper's end (primitives.push_candidate): the same push
    without the first steps in free space. Off (before 0.6.0): 22.5 cm behind the centroid
    (PUSH_BACKOFF), where on development scenes both sideways pushes of a pitcher landed on a
    neighbour or out of reach at every step, and a wide object could not be pushed at all."""
    information_share: float = 0.0
    """When above 0, the information term weighs the share of this step's shadow voxels
    (those the planner counts) a candidate reveals, by this much: weights[0] becomes
    information_share / (shadow voxels), so revealing all of them is worth information_share
    whatever their number. 0 (the paper's): weights[0] per voxel. With shadows counted only
    where the target fits (AgentConfig.target_room) there are fewer of them, and per voxel
    the term's spread over a step's candidates fell below the direction term's on
    development scenes (docs/decision-layer.md)."""
    sensed_prisms: bool = False
    """Plan the primitives (grasps, push contact) on each object's sensed voxels only; its
    completed voxels still count as obstacles and as known space. Off: the paper's way, the
    completed object is the object."""
    seen_grasps: bool = False
    """An object whose prism (with its completion) admits no grasp (wider than the hand
    opens, along every closing direction) gets the grasps of the prism of its sensed voxels
    that close across the camera's view of it (across_view: the width the camera saw, not
    the depth completion guesses) for its Slides (and pick-and-place): where the network
    overfills an occluder's back, the object the baseline slides away is otherwise left to
    Pushes alone. Such a grasp doubts the completion, so the candidate's information counts
    what moving the sensed part reveals, its completed voxels left standing
    (reward.information_of_seen_part; the candidate's parameters say "seen_grasp"); after
    one such Slide moved nothing (the agent's avoid_futile_slides test), the object gets
    none again. Off (the default, before 0.16.0): no grasp, no Slide. Since 0.17.0 only the
    grasps across the view (on devd the earlier forms' sensed-part Slides cost 1.1-1.3
    actions, docs/decision-layer.md)."""
    shorten_pushes: bool = True
    """A Push whose stroke or retreat leaves every arm's reach (IK fails there) is tried
    again cut short (ActionPlanner._shortened_push: ending before the farthest waypoint an
    arm reached, the hand leaving up and back along the stroke), at most
    MAX_PUSH_SHORTENINGS times, while it still moves the object MIN_SHORT_PUSH_M (its
    reward scored anew, in the same best-first order). On by default since 0.10.0. Off
    (the paper's, and the default before): such a push is infeasible; on development scenes
    the pushes of an object near the reach's edge all failed so at waypoint 15-22 and the
    planner moved other objects."""
    blockers_first: bool = True
    """When the visible target cannot be picked and has blockers, an extra first selection
    round draws every candidate from its blockers (as if tau_greedy were 1); the paper's
    selection_rounds follow, without them, only when no blocker has a feasible action. On by
    default since 0.20.0 (chosen on devd, confirmed on devv: docs/decision-layer.md, "The
    ball's blockers first"). Off (the paper's, and before 0.20.0): each sample is a blocker
    with probability tau_greedy, and all compete on reward, which ranks revealing hidden
    space above freeing the ball (0.19.0's test, read from the episodes: the blockers named
    and another object moved)."""
    finger_blockers: bool = True
    """When the visible target's grasps are dropped because its open fingers would hit a
    neighbour (target_clearance), the neighbours they would hit are its blockers, each
    weighed by the number of dropped grasps it blocks (with the objects its hand hits and
    those hiding it, as always): the planner moves what keeps the fingers from the ball.
    On by default since 0.19.0 (chosen on two development sets, docs/decision-layer.md, "The
    objects the target's fingers hit are its blockers"). Off (before 0.19.0): only the
    objects the hand itself would hit or that hide the ball are blockers; in 0.18.0's test a
    ball resting on other objects had all 12 grasps dropped by its fingers, no blocker, and
    the agent pushed other objects for ten actions."""
    open_hand_paths: bool = False
    """The approach path from home to a candidate's first pose, and the way home after it,
    are planned (RRT-Connect) with the fingers as far apart as the arm carries them there:
    the first phase's opening on the way out (the fingers open as the arm leaves home), the
    last opening the action set on the way home. Off (the default, and before 0.19.0):
    both were planned with the fingers closed, while the arm ran them open; on development
    scenes an open finger of a Pick touched a neighbour on the way to above the ball,
    which knocked the ball away before the hand came down (tools/trace_episode.py
    --contacts)."""
    closed_hand_paths: bool = True
    """The arm carries its fingers closed along the planned paths (the approach from home
    to a candidate's first pose, and the way home), as RRT-Connect checked them, and opens
    them at the first pose, held there OPEN_AT_FIRST_POSE_S. On by default since 0.19.0
    (chosen on one development set, confirmed on another: target Picks lift the ball 95 % of
    the time against 89-91 %, docs/decision-layer.md, "The fingers closed on the planned
    paths"). Off (before 0.19.0): the fingers open as the arm leaves home and stay as the
    action left them on the way home, while both paths were checked with the fingers closed;
    an open finger of a Pick touched a neighbour on the way to above the ball (tools/
    trace_episode.py --contacts). open_hand_paths plans around the open fingers instead; the
    two are exclusive (turn this off to use it)."""
    target_clearance: str = "every"
    """What the target's open fingers must clear besides the table (TARGET_CLEARANCE):
    "every" voxel of its neighbours, completed ones included (the default), or the voxels the
    sensor "seen" of them, as every other grasp (finger_clearance)."""
    start_clearance: str = "every"
    """What the hand at a candidate's start pose (a Pick's or Slide's grasp, a Push's first
    pose down) must clear besides the table: "every" occupied voxel (the default; a grasp's
    own object left out), or the voxels the sensor "seen" (completion's guesses left out, as
    the open-finger and arm-link checks)."""

    def __post_init__(self) -> None:
        from .primitives import PUSH_DIRECTIONS

        if self.push_side_min_swept < 0:
            raise ValueError(f"PlannerConfig.push_side_min_swept {self.push_side_min_swept!r}: "
                             "expected voxels >= 0")
        if self.push_reveal_margin is not None and not 0.0 <= self.push_reveal_margin <= 0.5:
            raise ValueError(f"PlannerConfig.push_reveal_margin {self.push_reveal_margin!r}: "
                             "expected metres in [0, 0.5] or None")
        if self.closed_hand_paths and self.open_hand_paths:
            raise ValueError("PlannerConfig.closed_hand_paths and open_hand_paths: at most one "
                             "can be on (closed fingers on the paths, or paths planned open); "
                             "closed_hand_paths is on by default: set it false to plan open")
        for name, allowed in (("push_directions", PUSH_DIRECTIONS), ("push_side", PUSH_SIDES),
                              ("target_clearance", TARGET_CLEARANCE),
                              ("start_clearance", TARGET_CLEARANCE)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"PlannerConfig.{name} {getattr(self, name)!r}: expected one "
                                 f"of {', '.join(allowed)}")


PUSH_SIDES = ("drawn", "clearer", "inward")
"""PlannerConfig.push_side's values."""
MIN_SHORT_PUSH_M = 0.05  # metres a shortened push must still move its object
MAX_PUSH_SHORTENINGS = 4  # times one push is cut shorter (shorten_pushes)
TARGET_CLEARANCE = ("every", "seen")
"""PlannerConfig.target_clearance's and start_clearance's values."""
REACH_PUSH_TURNS = tuple(np.deg2rad([0.0, 25.0, -25.0, 50.0, -50.0]))  # radians, in order
FIRST_POSE_MEMO = 4096  # first poses whose reach an ArmPlanner remembers
OPEN_AT_FIRST_POSE_S = 0.2  # seconds held at the first pose while the fingers open
FUTILE_GRASP_RADIUS = 0.03  # metres around a grasp that moved nothing
FUTILE_PUSH_RADIUS = 0.05  # metres around the start of a push that did not move its object
FUTILE_PUSH_DEG = 30.0  # degrees around its direction
SPARE_MARGIN = 0.03  # metres around the visible target's columns that spare_target keeps clear
FINGER_HALF_THICKNESS = 0.006  # metres: a finger's half size along the closing direction
FINGER_SPHERE_RADIUS = 0.012  # metres: spheres covering a finger's cross-section
FINGER_SPHERE_HEIGHTS = (0.008, 0.03, 0.052)  # metres above the fingertips


FINGER_DESCENT_STEP = 0.03  # metres between the finger checks on the way down to a grasp


def open_finger_spheres(grasp: Grasp, opening: float, descent: float = 0.0) -> np.ndarray:
    """(6 K, 4) finger_spheres at the grasp and raised by FINGER_DESCENT_STEP up to `descent`
    metres above it (K heights): the open fingers on their way down."""
    base = finger_spheres(grasp, opening)
    lifts = np.arange(0.0, descent + 1e-9, FINGER_DESCENT_STEP)
    out = np.repeat(base[None], len(lifts), axis=0)
    out[:, :, 2] += lifts[:, None]
    return out.reshape(-1, 4)


def finger_blockers(grasps: list[Grasp], obstacles: np.ndarray, labels: np.ndarray, grid,
                    descent: float = 0.0) -> dict[int, int]:
    """label -> how many of `grasps` its voxels block: the obstacle voxels (uint8 grid) of
    that object label (labels: int grid on `grid`) that the grasp's open fingers, on their
    way down from `descent` metres above it, overlap (fingers_collide, per object; the
    table blocks no object's count)."""
    out: dict[int, int] = {}
    masks: dict[int, np.ndarray] = {}
    shape = np.array(grid.shape)
    for grasp in grasps:
        fingers = open_finger_spheres(grasp, grasp_opening(grasp), descent)
        lo = np.floor((fingers[:, :3] - fingers[:, 3:] - grid.origin) / grid.voxel_size)
        hi = np.floor((fingers[:, :3] + fingers[:, 3:] - grid.origin) / grid.voxel_size)
        lo = np.clip(lo.min(axis=0).astype(int) - 1, 0, shape)
        hi = np.clip(hi.max(axis=0).astype(int) + 2, 0, shape)
        box = tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))
        near = np.unique(labels[box][obstacles[box] > 0])
        for label in (int(v) for v in near if v > 0):
            if label not in masks:
                masks[label] = ((labels == label) & (obstacles > 0)).astype(np.uint8)
            if np.any(spheres_hit_voxels(fingers, masks[label], grid.origin, grid.voxel_size)):
                out[label] = out.get(label, 0) + 1
    return out


def fingers_collide(grasp: Grasp, opening: float, obstacles: np.ndarray, grid,
                    descent: float = 0.0) -> bool:
    """Whether the open fingers at `grasp` (and on the way down from `descent` metres above
    it) dip below the table top or overlap an obstacle voxel (uint8 grid on `grid`)."""
    fingers = open_finger_spheres(grasp, opening, descent)
    return bool(np.any(fingers[:, 2] - fingers[:, 3] < 0.0) or np.any(
        spheres_hit_voxels(fingers, obstacles, grid.origin, grid.voxel_size)))


SEEN_GRASP_MAX_RAY_COS = 0.5  # |cos| of the angle between a sensed-part grasp's closing
# direction and the camera's ray through the object: at most 0.5, within 30 degrees of across


def across_view(grasp: Grasp, prism: Prism, camera_xy: np.ndarray | None) -> bool:
    """Whether `grasp` closes across the camera's view of `prism` (within 30 degrees of
    perpendicular to the ray from camera_xy (2,) metres, table frame, to the prism's
    centroid): the width the fingers take there is the one the camera saw, not the depth
    that completion guesses. True without a camera position."""
    if camera_xy is None:
        return True
    ray = prism.centroid_xy - np.asarray(camera_xy, np.float64)
    norm = float(np.linalg.norm(ray))
    if norm < 1e-9:
        return True
    closing = np.array([np.cos(grasp.yaw), np.sin(grasp.yaw)])
    return abs(float(closing @ ray)) / norm <= SEEN_GRASP_MAX_RAY_COS


def inward_component(push: Candidate, to_centre: np.ndarray) -> float:
    """How far a push's heading points along `to_centre` (2,) (from its object toward the
    workspace's centre, table frame): the cosine's numerator, metres."""
    angle = np.deg2rad(push.parameters["direction_deg"])
    return float(np.cos(angle) * to_centre[0] + np.sin(angle) * to_centre[1])


def finger_spheres(grasp: Grasp, opening: float) -> np.ndarray:
    """(6, 4) spheres (x, y, z, r metres, table frame) covering both open fingers of a
    top-down grasp at `opening` metres, before they close."""
    d = np.array([np.cos(grasp.yaw), np.sin(grasp.yaw)])
    tip_z = grasp.position[2] - TIP_TO_TCP
    out = []
    for side in (-1.0, 1.0):
        xy = grasp.position[:2] + side * d * (opening / 2 + FINGER_HALF_THICKNESS)
        out += [[xy[0], xy[1], tip_z + h, FINGER_SPHERE_RADIUS] for h in FINGER_SPHERE_HEIGHTS]
    return np.array(out, dtype=np.float64)


TARGET_OUT_OF_REACH = ("the target is visible but out of the robot's reach (no grasp of it has an "
                       "IK solution for any arm)")


WHY_KINDS = (("start hand pose collides", "start pose collides"),
             ("open fingers collide", "open fingers collide"),
             ("first pose unreachable", "first pose unreachable"),
             ("pose unreachable", "a waypoint unreachable"),
             ("joint jump", "IK branch switch"),
             ("hits the table", "arm hits the table, frame or other arm"),
             ("links hit an object", "arm links hit an object"),
             ("goal configuration collides", "approach goal collides"),
             ("no collision-free path", "no approach path"))


def why_kinds(why: str) -> list[str]:
    """The kinds (WHY_KINDS' short names, "other" when none fits) of a candidate's reasons for
    being infeasible: one per arm for arm reasons ("; "-joined), one for the hand's checks."""
    return [next((kind for key, kind in WHY_KINDS if key in part), "other")
            for part in why.split("; ")]


def _out_of_reach(why: str) -> bool:
    """True when every arm's reason ("; "-joined) says IK found no solution."""
    return all("unreachable" in part for part in why.split("; "))


@dataclass
class ScoredCandidate:
    """A candidate the planner scored, with its reward (exact once the arm's path is known,
    else the hand-path estimate used to order the feasibility checks)."""

    candidate: Candidate
    reward: RewardTerms


@dataclass
class PlanResult:
    """action: the chosen one (None with `reason` when none is feasible); scored / checked:
    candidates scored and IK-checked; candidates: every scored one, in the order scored."""

    action: Action | None
    reason: str
    scored: int = 0
    checked: int = 0
    notes: list[str] = field(default_factory=list)
    candidates: list[ScoredCandidate] = field(default_factory=list)
    target_unpicked: dict | None = None
    """When the target was visible and no Pick of it was feasible: its grasps, those dropped
    because the open fingers would hit a neighbour or the table, the objects blocking them
    (label -> grasps), why the others were infeasible (`why_kinds` -> count over the grasps
    and arms), and the blockers the selector was given (label -> weight); None otherwise."""


class ArmPlanner:
    """One arm's share of planning: its reach (IK, spheres, static obstacles) and its
    joint-space motion planner."""

    def __init__(self, robot: RobotModel, arm: ArmSpec, motion: RRTConfig):
        self.arm = arm
        self.name = arm.name
        self.reach = ArmReach(robot, arm)
        self.kin = self.reach.kin
        self.spheres = self.reach.spheres
        self.motion = JointSpacePlanner(self.spheres, arm.lower, arm.upper, config=motion,
                                        static_valid=self.reach.clear_of_table_and_frame)
        self._first: dict[bytes, np.ndarray | None] = {}  # first_pose's answers

    def first_pose(self, pose: np.ndarray) -> np.ndarray | None:
        """`ArmReach.solve` of a (4, 4) pose, remembered: it depends on the pose alone (the
        arm's seed table is fixed), and a step's candidates share their first poses (the
        Slides of one grasp to different goals); at most FIRST_POSE_MEMO poses are kept."""
        key = np.ascontiguousarray(pose, np.float64).tobytes()
        if key not in self._first:
            if len(self._first) >= FIRST_POSE_MEMO:
                self._first.clear()
            self._first[key] = self.reach.solve(pose)
        q = self._first[key]
        return None if q is None else q.copy()

    def solve(self, candidate: Candidate, objects: np.ndarray | None = None,
              grid: VoxelGrid | None = None) -> tuple[list[np.ndarray] | None, str]:
        """Joint paths (one (N_k, 7) array per phase) of this arm along the candidate's hand
        path, or (None, why not). objects: uint8 voxels on `grid` that the arm's links (the
        hand left out: the reward counts its collisions) must not touch at any waypoint."""
        poses = [p for phase in candidate.phases for p in phase.poses]
        first = self.first_pose(poses[0])
        if first is None:
            return None, f"{self.name} arm: first pose unreachable"
        path, reason = self.kin.solve_path(poses, first)
        if path is None:
            return None, f"{self.name} arm: {reason}"
        links = ~self.spheres.is_hand
        for k, q in enumerate(path):
            spheres = self.spheres.at(q)
            if not self.reach.clear_of_table_and_frame(spheres):
                return None, (f"{self.name} arm: waypoint {k} hits the table, the frame or "
                              "the other arm")
            if objects is not None and np.any(spheres_hit_voxels(
                    spheres[links], objects, grid.origin, grid.voxel_size)):
                return None, f"{self.name} arm: its links hit an object at waypoint {k}"
        out, k = [], 0
        for phase in candidate.phases:
            out.append(path[k:k + len(phase.poses)])
            k += len(phase.poses)
        return out, ""


class ActionPlanner:
    """Plans one action for a robot (every arm is tried) in a workspace."""

    def __init__(self, robot: RobotModel, workspace: Workspace, config: PlannerConfig):
        self.robot = robot
        self.arms = [ArmPlanner(robot, arm, config.motion) for arm in robot.arms]
        self.workspace = workspace
        self.config = config
        self.max_opening = min(a.max_opening for a in robot.arms)
        self._obstacles_for: BeliefLayers | None = None  # the belief _obstacles was built from
        self._obstacles: dict[int, np.ndarray] = {}
        self._collision: dict[int, np.ndarray] = {}  # _collision_obstacles, same belief
        self._seen: dict[int, np.ndarray] = {}  # _seen_obstacles_except, same belief
        self._start_all: np.ndarray | None = None  # _start_obstacles of a whole object
        self._prisms_now: dict[int, Prism] | None = None  # this step's prisms (_plan)
        self._seen_prisms: dict[int, Prism] = {}  # label -> its sensed voxels' (seen_grasps)
        self._no_seen_grasps: set[int] = set()  # `plan`'s no_seen_grasps
        self._target_zone_for: BeliefLayers | None = None  # the belief _target_zone was made from
        self._target_zone = np.zeros((0, 0), bool)  # (nx, ny) the visible target's columns
        self._contact_checks = True  # off while `plan` tries again without them
        self._futile = np.zeros((0, 3))  # `plan`'s futile_grasps
        self._futile_pushes = np.zeros((0, 3))  # `plan`'s futile_pushes
        self._other_sides: list[Candidate] = []  # _sample_candidates' pushes not kept
        first = self.arms[0]
        q = first.arm.parked_q
        tool_from_world = np.linalg.inv(first.kin.tool_pose(q))
        hand_world = first.spheres.at(q)[first.spheres.is_hand]
        self._hand_local = np.column_stack([
            hand_world[:, :3] @ tool_from_world[:3, :3].T + tool_from_world[:3, 3],
            hand_world[:, 3]])

    # ----------------------------------------------------------- geometry
    def hand_spheres(self, pose: np.ndarray) -> np.ndarray:
        """(S, 4) hand spheres at a (4, 4) world_from_tool pose (fingers closed)."""
        c = self._hand_local[:, :3] @ pose[:3, :3].T + pose[:3, 3]
        return np.column_stack([c, self._hand_local[:, 3]])

    def hand_sphere_sets(self, poses: list[np.ndarray]) -> np.ndarray:
        """(W, S, 4) hand spheres at each of W (4, 4) world_from_tool poses (fingers closed)."""
        local = self._hand_local
        out = np.empty((len(poses), len(local), 4))
        if poses:
            P = np.asarray(poses)
            out[:, :, :3] = np.matmul(local[None, :, :3], P[:, :3, :3].transpose(0, 2, 1)
                                      ) + P[:, None, :3, 3]
            out[:, :, 3] = local[:, 3]
        return out

    def _path_opening(self, opening: float | None) -> float:
        """Metres between the fingers that a planned path (approach, way home) is checked
        with: `opening` under PlannerConfig.open_hand_paths, else closed (0)."""
        return float(opening or 0.0) if self.config.open_hand_paths else 0.0

    def _fingers_checked(self) -> bool:
        """Whether the open fingers are checked on the way down (finger_clearance, unless
        `plan` is trying again without the contact checks)."""
        return self.config.finger_clearance and self._contact_checks

    def _prism_voxels(self, belief: BeliefLayers, voxels: np.ndarray) -> np.ndarray:
        """(M, 3) the voxels an object's primitives are planned on (PlannerConfig.sensed_prisms;
        never the completer's doubtful ones, BeliefLayers.doubtful)."""
        drop = (belief.completed if self.config.sensed_prisms else belief.doubtful)[
            tuple(voxels.T)]
        if not drop.any():
            return voxels
        kept = voxels[~drop]
        return kept if len(kept) else voxels

    # ----------------------------------------------------------- planning
    def prisms(self, belief: BeliefLayers) -> dict[int, Prism]:
        """Segment label -> the convex prism the primitives are built on, for the objects
        this frame shows: an object is what the current frame confirms of it, plus its
        completion (remembered voxels are space, not part of the object acted on, as the
        authors'); an object memory alone holds is not acted on."""
        out = {}
        self._seen_prisms = {}
        g = belief.grid
        for k, v in belief.object_voxels.items():
            current = v[~belief.remembered[tuple(v.T)]]
            if len(current):
                out[k] = object_prism(g.centers(self._prism_voxels(belief, current)),
                                      g.voxel_size)
                if self.config.seen_grasps and k not in self._no_seen_grasps:
                    seen = current[~belief.completed[tuple(current.T)]]
                    if 0 < len(seen) < len(current):
                        self._seen_prisms[k] = object_prism(g.centers(seen), g.voxel_size)
        return out

    def target_picks(self, belief: BeliefLayers, prisms: dict[int, Prism], rng: np.random.Generator,
                     target_grasps: list[Grasp] | None, notes: list[str] | None = None,
                     blockers: dict[int, float] | None = None,
                     tally: dict | None = None) -> list[Candidate]:
        """The target's Pick candidates: on `target_grasps` (the known shape fitted to the
        detection) when given, else on the prism of its voxels; grasps whose open fingers
        would hit the table or a neighbour's voxels (PlannerConfig.target_clearance) are
        dropped (and noted); under PlannerConfig.finger_blockers, `blockers` (label ->
        weight) gains the dropped grasps each neighbour blocks; `tally` gains "grasps",
        "dropped" and "blocked_by" (label -> dropped grasps it blocks)."""
        target = belief.target_label
        grasps = (prism_grasps(prisms[target], self.max_opening) if target_grasps is None
                  else target_grasps)
        g = belief.grid
        obstacles = (self._seen_obstacles_except(belief, target)
                     if self.config.target_clearance == "seen"
                     else self._obstacles_except(belief, target))
        descent = APPROACH_HEIGHT if self._fingers_checked() else 0.0
        clear, dropped = [], []
        for grasp in grasps:
            hit = fingers_collide(grasp, grasp_opening(grasp), obstacles, g, descent)
            (dropped if hit else clear).append(grasp)
        hit_by_fingers = (finger_blockers(dropped, obstacles, belief.labels, g, descent)
                          if self.config.finger_blockers and dropped else {})
        if tally is not None:
            tally.update(grasps=len(grasps), dropped=len(dropped),
                         blocked_by={int(k): int(v) for k, v in hit_by_fingers.items()})
        if blockers is not None:
            for label, count in hit_by_fingers.items():
                blockers[label] = blockers.get(label, 0.0) + float(count)
        if notes is not None and dropped:
            notes.append(f"{len(dropped)} of the target's {len(grasps)} grasps "
                         "dropped: the open fingers would hit a neighbour or the table"
                         + (f" (blocked by {hit_by_fingers})" if hit_by_fingers else ""))
        return [make_pick(target, prisms[target], grasp, self.workspace, rng, True)
                for grasp in clear]

    def scored_candidates(self, belief: BeliefLayers, shadows: Shadows, observation: Observation,
                          rng: np.random.Generator, target_grasps: list[Grasp] | None = None
                          ) -> list[ScoredCandidate]:
        """One round of the planner's candidates (the target's picks when it is seen, then
        the sampled pushes and slides of objects the selector draws), each scored by its
        hand-path estimate, best first; none is checked for feasibility yet (see `exact`)."""
        if not belief.object_voxels:
            return []
        cfg = self.config
        ctx = reward.build_context(belief, shadows, observation, self.config.sweep_completed)
        prisms = self.prisms(belief)
        candidates = []
        if belief.target_label in prisms:
            candidates += self.target_picks(belief, prisms, rng, target_grasps)
        selector = ObjectSelector(belief, shadows, cfg.tau_greedy, None,
                                  frozenset(set(belief.object_voxels) - set(prisms)))
        candidates += self._sample_candidates(selector, prisms, rng,
                                              observation.camera_position[:2])
        scored = [ScoredCandidate(c, self._score(c, ctx, belief, None, None))
                  for c in candidates]
        return sorted(scored, key=lambda s: -s.reward.total)

    def exact(self, candidate: Candidate, belief: BeliefLayers, shadows: Shadows,
              observation: Observation, rng: np.random.Generator
              ) -> tuple[Action | None, str]:
        """(the executable action for one candidate, "") when an arm can run it and reach its
        start, else (None, why not); its reward is exact for that arm's path."""
        return next(self.exact_each([candidate], belief, shadows, observation, rng))

    def exact_each(self, candidates: list[Candidate], belief: BeliefLayers, shadows: Shadows,
                   observation: Observation, rng: np.random.Generator):
        """`exact` for each candidate in turn, lazily, with the reward context and obstacle
        grid of the belief made once: yields (action or None, why not)."""
        ctx = reward.build_context(belief, shadows, observation, self.config.sweep_completed)
        occupied_all = (belief.labels > 0).astype(np.uint8)
        for candidate in candidates:
            yield self._try_exact(candidate, ctx, belief, occupied_all,
                                  observation.joint_positions, PlanResult(None, ""),
                                  rng.spawn(1)[0])

    def plan(self, belief: BeliefLayers, shadows: Shadows, observation: Observation,
             rng: np.random.Generator, target_grasps: list[Grasp] | None = None,
             futile_grasps: np.ndarray | None = None,
             futile_pushes: np.ndarray | None = None,
             no_seen_grasps: set[int] | None = None) -> PlanResult:
        """The action for this belief (module docstring), with its way home planned
        (PlannerConfig.safe_return). target_grasps: the target's grasps from its known shape
        (None: planned on the prism of its voxels); futile_grasps: (K, 3) metres, grasp points
        of earlier Slides that did not move their object: no Slide or Pick of another object
        grasps within FUTILE_GRASP_RADIUS of one; futile_pushes: (K, 3), start (x, y metres,
        table frame) and direction (radians) of earlier Pushes that did not move their
        object: no Push starts within FUTILE_PUSH_RADIUS of one heading within
        FUTILE_PUSH_DEG of its direction; no_seen_grasps: labels of objects a Slide on a
        grasp of their sensed part did not move (seen_grasps gives them no more such grasps)."""
        self._no_seen_grasps = set(no_seen_grasps or ())
        self._futile = (np.zeros((0, 3)) if futile_grasps is None
                        else np.asarray(futile_grasps, np.float64).reshape(-1, 3))
        self._futile_pushes = (np.zeros((0, 3)) if futile_pushes is None
                               else np.asarray(futile_pushes, np.float64).reshape(-1, 3))
        result = self._plan(belief, shadows, observation, rng, target_grasps)
        cfg = self.config
        if result.action is None and (cfg.finger_clearance or cfg.arm_clearance):
            strict = result.reason  # nothing passes the checks: touching beats giving up
            self._contact_checks = False
            try:
                result = self._plan(belief, shadows, observation, rng, target_grasps)
            finally:
                self._contact_checks = True
            result.notes.insert(0, f"with the open-finger and arm-link checks: {strict}; "
                                "planned again without them")
            if result.action is not None:
                result.reason += " (without the open-finger and arm-link checks)"
        if result.action is not None and self.config.safe_return:
            self.plan_home(result.action, belief, shadows, rng.spawn(1)[0])
        return result

    def _home_obstacles(self, belief: BeliefLayers, shadows: Shadows, action: Action
                        ) -> tuple[np.ndarray, np.ndarray]:
        """(occupied, occupied and hidden): uint8 (nx, ny, nz) grids of the belief after the
        action, its object's voxels moved by the predicted motion (a target Pick that did not
        lift it leaves it where it was)."""
        g = belief.grid
        occupied = belief.labels > 0
        voxels = belief.object_voxels.get(action.object_label)
        motion = action.predicted_motion
        if not action.is_target and motion is not None and voxels is not None and len(voxels):
            occupied = occupied.copy()
            occupied[tuple(voxels.T)] = False
            centres = g.centers(voxels) @ motion[:3, :3].T + motion[:3, 3]
            moved = g.index_of(centres)
            occupied[tuple(moved[g.inside(moved)].T)] = True
        hidden = occupied.copy()
        if len(shadows.voxels):
            hidden[tuple(shadows.voxels.T)] = True
        return occupied.astype(np.uint8), hidden.astype(np.uint8)

    def plan_home(self, action: Action, belief: BeliefLayers, shadows: Shadows,
                  rng: np.random.Generator) -> str:
        """Replace the action's return-home segment (and its recovery's) by a path planned
        around the belief after the action (_home_obstacles: first with its hidden space,
        then without it when the hand starts inside it), or keep the straight line when
        none is found; records how in action.parameters["home_path"] and returns it."""
        arm = next(a for a in self.arms if a.name == action.arm)
        g = belief.grid
        occupied, hidden = self._home_obstacles(belief, shadows, action)
        how = "none"
        opening = 0.0  # the fingers' opening in effect, segment by segment
        for segments in (action.segments, action.recover):
            for k, seg in enumerate(segments):
                if seg.gripper_opening is not None:
                    opening = seg.gripper_opening
                if seg.label != "return-home":
                    continue
                start, goal = seg.joint_path[0], seg.joint_path[-1]
                path, how = None, "straight: no collision-free path found"
                width = self._path_opening(opening)
                for obstacles, name in ((hidden, "around objects and hidden space"),
                                        (occupied, "around objects")):
                    if not arm.motion.config_valid(start, obstacles, g.origin, g.voxel_size,
                                                   width):
                        continue
                    path, _ = arm.motion.plan(start, goal, obstacles, g.origin, g.voxel_size,
                                              rng, width)
                    if path is not None:
                        how = name
                        break
                if path is not None:
                    segments[k] = TrajectorySegment(path, seg.gripper_opening, seg.label,
                                                    seg.hold_s)
        action.parameters["home_path"] = how
        return how

    def _plan(self, belief: BeliefLayers, shadows: Shadows, observation: Observation,
              rng: np.random.Generator, target_grasps: list[Grasp] | None = None) -> PlanResult:
        """`plan` without the way home."""
        cfg = self.config
        current = observation.joint_positions
        motion_rng = rng.spawn(1)[0]  # approach paths; leaves rng's own stream as it is
        if not belief.object_voxels:
            return PlanResult(None, "the belief holds no object segments")
        ctx = reward.build_context(belief, shadows, observation, self.config.sweep_completed)
        prisms = self.prisms(belief)
        self._prisms_now = prisms  # for _shortened_push
        occupied_all = (belief.labels > 0).astype(np.uint8)
        result = PlanResult(None, "")
        blockers = None
        target = belief.target_label if belief.target_label in prisms else 0
        if target:
            done, blockers = self._plan_target(target, belief, prisms, ctx, occupied_all,
                                               current, result, rng, motion_rng, target_grasps)
            if done is not None:
                return done
        unseen = set(belief.object_voxels) - set(prisms)  # objects memory alone holds
        excluded: set[int] = set(unseen)
        # turned pushes only when no sideways candidate is feasible; with push_side
        # "clearer" or "inward", the pushes' other sides before them
        passes = [(0.0, False)] + ([(0.0, True)] if cfg.push_side != "drawn" else [])
        passes += [(cfg.push_turn_deg, False)] if cfg.push_turn_deg > 0 else []
        first_blockers = bool(cfg.blockers_first and blockers)  # an extra first round
        for round_index in range(cfg.selection_rounds + first_blockers):
            remaining = {k: w for k, w in (blockers or {}).items() if k not in excluded}
            only_blockers = first_blockers and round_index == 0 and bool(remaining)
            selector = ObjectSelector(belief, shadows, 1.0 if only_blockers else cfg.tau_greedy,
                                      remaining or None, frozenset(excluded))
            tried: set[int] = set()
            for turn, other_sides in passes:
                if other_sides:
                    candidates = [c for c in self._other_sides if not self._is_futile_push(c)]
                    if not candidates:
                        continue
                else:
                    candidates = self._sample_candidates(selector, prisms, rng,
                                                         observation.camera_position[:2],
                                                         turn, ctx)
                if target and cfg.spare_target:
                    candidates = self._sparing(candidates, belief, target, result.notes)
                if not candidates:
                    break
                # the first pass's IK budget counts the target's picks too; later ones get
                # their own
                budget = cfg.max_ik_checks + (result.checked if result.scored else 0)
                result.scored += len(candidates)
                action = self._best_feasible(candidates, ctx, belief, occupied_all, current,
                                             result, budget, motion_rng)
                if action is not None:
                    reason = "best feasible candidate"
                    if turn:
                        reason += f" (pushes turned up to {turn:g} degrees: no sideways one was)"
                    if other_sides:
                        reason += " (pushes on their other side: no clearer one was feasible)"
                    if only_blockers:
                        reason += " (the visible target's blockers first)"
                    if excluded - unseen:
                        reason += f" (objects {sorted(excluded - unseen)} had none)"
                    return PlanResult(action, reason, result.scored, result.checked,
                                      result.notes, result.candidates, result.target_unpicked)
                tried |= {c.label for c in candidates}
            if only_blockers:  # none of the blockers can be moved: the paper's rounds
                tried |= set(remaining)
            if not tried:
                break
            result.notes.append(f"no feasible action on objects {sorted(tried)}; sampling "
                                "others")
            excluded.update(tried)
        if not excluded - unseen:
            return PlanResult(None, "no movable object to act on",
                              target_unpicked=result.target_unpicked)
        return PlanResult(None, f"no feasible action among {result.scored} candidates "
                          f"({result.checked} checked) on objects {sorted(excluded - unseen)}",
                          result.scored, result.checked, result.notes, result.candidates,
                          result.target_unpicked)

    def _plan_target(self, target: int, belief: BeliefLayers, prisms: dict[int, Prism], ctx,
                     occupied_all: np.ndarray, current: np.ndarray, result: PlanResult,
                     rng: np.random.Generator, motion_rng: np.random.Generator,
                     target_grasps: list[Grasp] | None
                     ) -> tuple[PlanResult | None, dict[int, float] | None]:
        """The visible target: a feasible Pick (or a push toward reach, or the verdict that it
        is out of reach) as a finished PlanResult, else None and the objects blocking it."""
        cfg = self.config
        by_fingers: dict[int, float] = {}  # PlannerConfig.finger_blockers
        tally: dict = {}
        picks = self.target_picks(belief, prisms, rng, target_grasps, result.notes, by_fingers,
                                  tally)
        whys = []
        for cand in picks:
            action, why = self._try_exact(cand, ctx, belief, occupied_all, current, result,
                                          motion_rng)
            if action is not None:
                return PlanResult(action, "target visible: pick", result.scored,
                                  result.checked, result.notes, result.candidates), None
            whys.append(why)
        tally["infeasible"] = dict(Counter(k for why in whys for k in why_kinds(why)))
        blockers = self._blockers(belief, prisms[target], picks)
        for label, count in by_fingers.items():
            blockers[label] = blockers.get(label, 0.0) + count
        tally["blockers"] = {int(k): round(float(v), 1) for k, v in blockers.items()}
        result.target_unpicked = tally
        if whys and cfg.push_unreachable_target and all(_out_of_reach(why) for why in whys):
            action = self._push_within_reach(target, prisms[target], ctx, belief,
                                             occupied_all, current, result, motion_rng)
            if action is not None:
                return PlanResult(action, "target visible but out of reach: pushed toward "
                                  "the table's centre", result.scored, result.checked,
                                  result.notes, result.candidates, tally), blockers
        if whys and not blockers and all(_out_of_reach(why) for why in whys):
            # nothing is in the way: moving other objects cannot make it reachable
            return PlanResult(None, TARGET_OUT_OF_REACH, result.scored, result.checked,
                              result.notes, result.candidates, tally), blockers
        result.notes.append(f"target visible but not graspable; blockers {blockers}")
        return None, blockers

    def _sparing(self, candidates: list, belief: BeliefLayers, target: int, notes: list[str]
                 ) -> list:
        """The candidates that do not sweep the visible target (all when none does)."""
        kept = [c for c in candidates if self._spares(c, belief, target)]
        if kept and len(kept) < len(candidates):
            notes.append(f"{len(candidates) - len(kept)} candidates dropped: they would sweep "
                         "the visible target")
            return kept
        if not kept:  # none spares it: moving nothing would end the episode
            notes.append("no candidate spares the visible target; all kept")
        return candidates

    def _push_within_reach(self, target: int, prism: Prism, ctx, belief: BeliefLayers,
                           occupied_all: np.ndarray, current: np.ndarray, result: PlanResult,
                           motion_rng: np.random.Generator) -> Action | None:
        """The first feasible of the short pushes (PUSH_STEPS[0] steps) of the target toward
        the workspace's centre, straight or turned by REACH_PUSH_TURNS, or None."""
        ws = self.workspace
        centre = np.array([np.mean(ws.x), np.mean(ws.y)])
        to_centre = centre - prism.centroid_xy
        if np.linalg.norm(to_centre) < 1e-6:
            return None
        heading = float(np.arctan2(to_centre[1], to_centre[0]))
        for turn in REACH_PUSH_TURNS:
            cand = push_candidate(target, prism, heading + turn, PUSH_STEPS[0],
                                  self.config.near_push_start)
            action, _ = self._try_exact(cand, ctx, belief, occupied_all, current, result,
                                        motion_rng)
            if action is not None:
                return action
        result.notes.append("the target is out of reach and no push brings it nearer")
        return None

    def _spares(self, cand: Candidate, belief: BeliefLayers, target: int) -> bool:
        """Whether a push or slide of another object keeps its hand and its object out of the
        visible target's columns (widened by SPARE_MARGIN)."""
        g = belief.grid
        if self._target_zone_for is not belief:
            self._target_zone_for = belief
            self._target_zone = dilate(footprint(g, belief.object_voxels[target]), g,
                                       SPARE_MARGIN)
        swept = swept_columns(g, cand.primitive, cand.parameters, cand.motion,
                              belief.object_voxels.get(cand.label), 0.0, from_step=1,
                              lifted_clear=True)
        return not np.any(swept & self._target_zone)

    def _sample_candidates(self, selector: ObjectSelector, prisms: dict[int, Prism],
                           rng: np.random.Generator, camera_xy: np.ndarray | None = None,
                           turn_deg: float = 0.0, ctx=None) -> list[Candidate]:
        """The authors' samples: push_samples pushes and slide_samples slides (each over the
        first grasps_per_slide grasps), plus pick_samples pick-and-place moves when the
        pick-and-place variant is on, each of an object drawn by the selector; sideways pushes
        turned as make_push's turn_deg, then sided and cut as push_side and
        push_reveal_margin say (ctx, reward.build_context's, for push_side "clearer")."""
        cfg = self.config
        candidates: list[Candidate] = []
        self._other_sides = []  # push_side "clearer": the sides not kept, for _plan's pass
        grasps_of: dict[int, list[Grasp]] = {}  # label -> its prism's grasps, this step
        seen_grasp: set[int] = set()  # labels whose grasps came from their sensed prism
        kinds = [("push", cfg.push_samples), ("slide", cfg.slide_samples)]
        if cfg.pick_place_non_targets:
            kinds.append(("pick", cfg.pick_samples))
        for kind, count in kinds:
            for _ in range(count):
                label = selector.select(rng)
                if label is None:
                    break
                prism = prisms[label]
                if kind == "push":
                    push = make_push(label, prism, rng, camera_xy, selector.last_point,
                                     cfg.push_directions, cfg.near_push_start, turn_deg)
                    push, other = self._sided_and_cut(push, prism, camera_xy,
                                                      selector.last_point, ctx)
                    if other is not None:
                        self._other_sides.append(other)
                    if not self._is_futile_push(push):
                        candidates.append(push)
                    continue
                if label not in grasps_of:
                    grasps_of[label] = prism_grasps(prism, self.max_opening)
                    if not grasps_of[label] and label in self._seen_prisms:  # seen_grasps
                        seen_prism = self._seen_prisms[label]
                        grasps_of[label] = [
                            grasp for grasp in prism_grasps(seen_prism, self.max_opening)
                            if across_view(grasp, seen_prism, camera_xy)]
                        seen_grasp.add(label)
                grasps = [g for g in grasps_of[label]
                          if not self._is_futile(g)][: cfg.grasps_per_slide]
                if not grasps:
                    continue
                seed = int(rng.integers(2**31))
                for g in grasps:  # same goal for every grasp of this sample
                    sub = np.random.default_rng(seed)
                    if kind == "slide":
                        cand = make_slide(label, prism, g, self.workspace, sub)
                    else:
                        cand = make_pick(label, prism, g, self.workspace, sub, False)
                    if label in seen_grasp:  # the grasp doubts the completion: its part moves
                        cand.parameters["seen_grasp"] = True
                    candidates.append(cand)
        return candidates

    def _sided_and_cut(self, push: Candidate, prism: Prism, camera_xy: np.ndarray | None,
                       shadow_point: np.ndarray | None, ctx
                       ) -> tuple[Candidate, Candidate | None]:
        """The sampled push, cut to PlannerConfig.push_reveal_margin and put on the side
        push_side says (the push itself when both are at their defaults), and with
        "clearer" or "inward" the other side (None otherwise), which `_plan` tries only when
        no kept one is feasible. With "clearer" both record the hidden voxels each side
        sweeps as parameters["side_swept"] (this one's, the other's)."""
        cfg = self.config
        margin, clearer = cfg.push_reveal_margin, cfg.push_side == "clearer"
        inward = cfg.push_side == "inward"
        if margin is None and not (clearer or inward):
            return push, None
        angle = float(np.deg2rad(push.parameters["direction_deg"]))
        steps = int(push.parameters["steps"])

        def build(heading: float) -> Candidate:
            if margin is None:
                return push_candidate(push.label, prism, heading, steps, cfg.near_push_start)
            lo, hi = prism.extent_along(np.array([np.cos(heading), np.sin(heading)]))
            return capped_push(push.label, prism, heading, steps, cfg.near_push_start,
                               hi - lo + margin)

        kept = build(angle) if margin is not None else push
        if not ((inward or (clearer and ctx is not None)) and camera_xy is not None
                and cfg.push_directions == "sideways"):
            return kept, None
        through = shadow_point if shadow_point is not None else prism.centroid_xy
        other = build(sideways_mirror(angle, camera_xy, through))
        if inward:
            w = self.workspace
            to_centre = (np.array([(w.x[0] + w.x[1]) / 2, (w.y[0] + w.y[1]) / 2])
                         - prism.centroid_xy)
            if inward_component(other, to_centre) > inward_component(kept, to_centre):
                kept, other = other, kept
            return kept, other
        swept = (int(reward.sweep(ctx, kept)), int(reward.sweep(ctx, other)))
        if swept[1] < swept[0] and swept[0] >= cfg.push_side_min_swept:
            kept, other, swept = other, kept, swept[::-1]
        kept.parameters["side_swept"] = [swept[0], swept[1]]
        other.parameters["side_swept"] = [swept[1], swept[0]]
        return kept, other

    def _is_futile(self, grasp: Grasp) -> bool:
        """Whether a grasp lies within FUTILE_GRASP_RADIUS of a Slide's grasp that did not move
        its object (`plan`'s futile_grasps)."""
        return bool(len(self._futile) and np.min(np.linalg.norm(
            self._futile - grasp.position, axis=1)) < FUTILE_GRASP_RADIUS)

    def _is_futile_push(self, push: Candidate) -> bool:
        """Whether a push starts within FUTILE_PUSH_RADIUS of an earlier push that did not move
        its object, heading within FUTILE_PUSH_DEG of its direction (`plan`'s futile_pushes)."""
        if not len(self._futile_pushes):
            return False
        start = np.asarray(push.parameters["start"][:2], np.float64)
        angle = np.deg2rad(push.parameters["direction_deg"])
        near = np.linalg.norm(self._futile_pushes[:, :2] - start, axis=1) < FUTILE_PUSH_RADIUS
        turn = np.abs((self._futile_pushes[:, 2] - angle + np.pi) % (2 * np.pi) - np.pi)
        return bool(np.any(near & (turn < np.deg2rad(FUTILE_PUSH_DEG))))

    def _best_feasible(self, candidates: list[Candidate], ctx, belief: BeliefLayers,
                       occupied_all: np.ndarray, current: np.ndarray, result: PlanResult,
                       check_budget: int, motion_rng: np.random.Generator) -> Action | None:
        """Lazy best-first feasibility over the candidates (IK checks until result.checked
        reaches check_budget); the first reachable candidate with its exact reward, or None."""
        grid = belief.grid
        counter = itertools.count()
        queue = []
        for cand in candidates:
            terms = self._score(cand, ctx, belief, None, None)
            result.candidates.append(ScoredCandidate(cand, terms))
            heapq.heappush(queue, (-terms.total, next(counter), False, cand, terms, None))
        while queue:
            _, _, exact, cand, terms, arm_plan = heapq.heappop(queue)
            if not exact:
                if result.checked >= check_budget:
                    continue
                result.checked += 1
                feasible, why = self._feasible(cand, belief, occupied_all)
                for arm, joint_phases in feasible:
                    terms = self._score(cand, ctx, belief, arm, joint_phases)
                    heapq.heappush(queue, (-terms.total, next(counter), True, cand, terms,
                                           (arm, joint_phases)))
                short = None if feasible else self._shortened_push(cand, why)
                if short is not None:
                    terms = self._score(short, ctx, belief, None, None)
                    result.candidates.append(ScoredCandidate(short, terms))
                    heapq.heappush(queue, (-terms.total, next(counter), False, short, terms,
                                           None))
                continue
            arm, joint_phases = arm_plan
            approach, why = arm.motion.plan(current[arm.name], joint_phases[0][0], occupied_all,
                                            grid.origin, grid.voxel_size, motion_rng,
                                            self._path_opening(cand.phases[0].gripper_opening))
            if approach is None:
                result.notes.append(f"{cand.primitive} on {cand.label} ({arm.name} arm): {why}")
                continue
            return self._action(cand, terms, arm, approach, joint_phases, belief)
        return None

    def _try_exact(self, cand, ctx, belief, occupied_all, current, result,
                   motion_rng: np.random.Generator) -> tuple[Action | None, str]:
        """(the action for one candidate, "") if it is feasible and reachable, else
        (None, why not)."""
        result.checked += 1
        feasible, why = self._feasible(cand, belief, occupied_all)
        if not feasible:
            return None, why
        g = belief.grid
        scored = sorted(((self._score(cand, ctx, belief, arm, phases), arm, phases)
                         for arm, phases in feasible), key=lambda t: -t[0].total)
        result.candidates.append(ScoredCandidate(cand, scored[0][0]))
        whys = []
        for terms, arm, joint_phases in scored:
            approach, why = arm.motion.plan(current[arm.name], joint_phases[0][0], occupied_all,
                                            g.origin, g.voxel_size, motion_rng,
                                            self._path_opening(cand.phases[0].gripper_opening))
            if approach is not None:
                return self._action(cand, terms, arm, approach, joint_phases, belief), ""
            whys.append(f"{arm.name} arm: {why}")
        return None, "; ".join(whys)

    def _shortened_push(self, cand: Candidate, why: str) -> Candidate | None:
        """PlannerConfig.shorten_pushes: the push `cand` ending one step before the farthest
        stroke waypoint an arm's IK reached (from `why`, _feasible's reasons; when that was
        in the retreat, two steps shorter), leaving up and back along the stroke
        (push_candidate's retreat_back), or None when it is off, `cand` is not a push, has
        been shortened MAX_PUSH_SHORTENINGS times, no arm's IK failed on its stroke or
        retreat, or the shorter push would move the object less than MIN_SHORT_PUSH_M."""
        if (not self.config.shorten_pushes or cand.primitive != "push"
                or cand.parameters.get("shortened", 0) >= MAX_PUSH_SHORTENINGS
                or self._prisms_now is None or cand.label not in self._prisms_now):
            return None
        first = len(cand.phases[0].poses) + len(cand.phases[1].poses)  # the stroke's index
        reached = [int(part.split("waypoint ")[1].split(":")[0]) for part in why.split("; ")
                   if "waypoint " in part and "IK did not converge" in part]
        stroke_reached = max((k - first for k in reached), default=-1)  # waypoints before k
        params = cand.parameters
        stroke = min(stroke_reached - 1, params["stroke_steps"] - 2)
        if stroke_reached < 1 or stroke < 1:
            return None
        steps = params["steps"] - (params["stroke_steps"] - stroke)
        short = push_candidate(cand.label, self._prisms_now[cand.label],
                               float(np.deg2rad(params["direction_deg"])), steps,
                               self.config.near_push_start, retreat_back=True)
        if short.parameters["stroke_steps"] != stroke or (
                short.parameters["predicted_displacement_m"] < MIN_SHORT_PUSH_M
                or self._is_futile_push(short)):
            return None
        short.parameters["shortened"] = params.get("shortened", 0) + 1
        return short

    def _feasible(self, cand: Candidate, belief: BeliefLayers, occupied_all: np.ndarray
                  ) -> tuple[list[tuple[ArmPlanner, list[np.ndarray]]], str]:
        """Every arm that can run the candidate with its joint paths, and why the others
        cannot ("; "-joined)."""
        g = belief.grid
        obstacles = self._start_obstacles(cand, belief, occupied_all)
        start = self.hand_spheres(cand.start_check)
        if np.any(start[:, 2] - start[:, 3] < 0.0) or np.any(
                spheres_hit_voxels(start, obstacles, g.origin, g.voxel_size)):
            return [], "start hand pose collides"
        fingers = self._fingers_checked() and cand.grasp is not None
        links = self.config.arm_clearance and self._contact_checks
        seen = self._seen_obstacles_except(belief, cand.label) if fingers or links else None
        if fingers and fingers_collide(cand.grasp, grasp_opening(cand.grasp), seen, g,
                                       APPROACH_HEIGHT):
            return [], "the open fingers collide on the way down to the grasp"
        objects = seen if links else None
        feasible, whys = [], []
        for arm in self.arms:
            phases, why = arm.solve(cand, objects, g)
            if phases is None:
                whys.append(why)
            else:
                feasible.append((arm, phases))
        return feasible, "; ".join(whys)

    def _start_obstacles(self, cand: Candidate, belief: BeliefLayers, occupied_all: np.ndarray
                         ) -> np.ndarray:
        """The uint8 voxels the hand at the candidate's start pose must clear
        (PlannerConfig.start_clearance): a grasp's own object left out."""
        seen = self.config.start_clearance == "seen"
        if cand.start_check_excludes_object:
            return (self._seen_obstacles_except(belief, cand.label) if seen
                    else self._obstacles_except(belief, cand.label))
        self._reset_cache(belief)
        if self._start_all is None:  # once per belief: the same for every candidate
            drop = belief.completed if seen else belief.doubtful
            self._start_all = ((occupied_all.astype(bool) & ~drop).astype(np.uint8)
                               if seen or drop.any() else occupied_all)
        return self._start_all

    def _score(self, cand: Candidate, ctx, belief: BeliefLayers, arm: ArmPlanner | None,
               joint_phases) -> RewardTerms:
        """The candidate's reward. The collision term counts the waypoints at which the hand
        (as the authors: the gripper only; the arm's clearance is feasibility's job) overlaps
        voxels of this frame's other objects (remembered voxels left out: memory feeds the
        shadows, not the objects acted on); with joint_phases, the hand at the arm's IK
        solution."""
        obstacles = self._collision_obstacles(belief, cand.label)
        if joint_phases is None:
            sets = self.hand_sphere_sets([p for phase in cand.phases for p in phase.poses])
        else:
            sets = [arm.spheres.at(q)[arm.spheres.is_hand] for phase in joint_phases
                    for q in phase]
        collisions = reward.count_colliding(sets, obstacles, belief)
        cfg = self.config
        swept = reward.sweep(ctx, cand) if cfg.sweep_weight else 0
        info = (reward.information_of_seen_part(ctx, cand) if cand.parameters.get("seen_grasp")
                else reward.information(ctx, cand))
        return reward.combine(info, reward.dispersion(ctx, cand),
                              reward.direction(ctx, cand), collisions,
                              self.weights(len(ctx.shadows.voxels)), swept, cfg.sweep_weight)

    def weights(self, shadow_voxels: int) -> tuple[float, ...]:
        """The reward's four weights on a step with this many shadow voxels
        (PlannerConfig.information_share)."""
        cfg = self.config
        if cfg.information_share > 0:
            return (cfg.information_share / max(1, shadow_voxels), *cfg.weights[1:])
        return tuple(cfg.weights)

    def _collision_obstacles(self, belief: BeliefLayers, label: int) -> np.ndarray:
        """The collision term's obstacles: other objects' voxels this frame confirms."""
        self._reset_cache(belief)
        if label not in self._collision:
            self._collision[label] = (self._obstacles_except(belief, label)
                                      & ~belief.remembered).astype(np.uint8)
        return self._collision[label]

    def _seen_obstacles_except(self, belief: BeliefLayers, label: int) -> np.ndarray:
        """The open-finger and arm-link checks' obstacles: other objects' voxels the sensor
        saw (completion's guesses left out: on the development set, checking them too cost
        the completion agent 1.6 actions an episode, docs/decision-layer.md)."""
        self._reset_cache(belief)
        if label not in self._seen:
            self._seen[label] = (self._obstacles_except(belief, label)
                                 & ~belief.completed).astype(np.uint8)
        return self._seen[label]

    def _obstacles_except(self, belief: BeliefLayers, label: int) -> np.ndarray:
        """reward.obstacles_except, computed once per label and belief, without the
        completer's doubtful voxels (BeliefLayers.doubtful)."""
        self._reset_cache(belief)
        if label not in self._obstacles:
            obstacles = reward.obstacles_except(belief, label)
            if belief.doubtful.any():
                obstacles[belief.doubtful] = 0
            self._obstacles[label] = obstacles
        return self._obstacles[label]

    def _near_grid(self, belief: BeliefLayers) -> np.ndarray:
        """(nx, ny, nz) uint8: occupied or hidden voxels whose centre is above the table."""
        g = belief.grid
        above = g.origin[2] + (np.arange(g.shape[2]) + 0.5) * g.voxel_size > NEAR_TABLE_Z
        return ((belief.occupied | belief.unknown) & above[None, None, :]).astype(np.uint8)

    def _reset_cache(self, belief: BeliefLayers) -> None:
        """Forget the obstacle grids of another belief."""
        if self._obstacles_for is not belief:
            self._obstacles_for = belief
            self._obstacles, self._collision, self._seen = {}, {}, {}
            self._start_all = None

    def _blockers(self, belief: BeliefLayers, prism: Prism, picks: list[Candidate]
                  ) -> dict[int, float]:
        """label -> (gripper poses it blocks + target voxels it hides)."""
        g = belief.grid
        weights: dict[int, float] = {}
        for cand in picks:
            for phase in cand.phases[:2]:
                for pose in phase.poses:
                    s = self.hand_spheres(pose)
                    for label in belief.object_voxels:
                        if label == belief.target_label:
                            continue
                        obs = (belief.labels == label).astype(np.uint8)
                        if np.any(spheres_hit_voxels(s, obs, g.origin, g.voxel_size)):
                            weights[label] = weights.get(label, 0.0) + 1.0
        target_vox = belief.object_voxels[belief.target_label]
        occupied = ((belief.labels > 0) & (belief.labels != belief.target_label)).astype(np.uint8)
        flat = first_occupied_toward(g.centers(target_vox), belief.camera_position, occupied,
                                     g.origin, g.voxel_size, g.shape)
        hiders = belief.labels.ravel()[flat[flat >= 0]]
        for label in hiders[hiders > 0]:
            weights[int(label)] = weights.get(int(label), 0.0) + 1.0
        return weights

    def _action(self, cand: Candidate, terms: RewardTerms, arm: ArmPlanner,
                approach: np.ndarray, joint_phases: list[np.ndarray], belief: BeliefLayers
                ) -> Action:
        first_opening = cand.phases[0].gripper_opening
        closed = self.config.closed_hand_paths
        path_opening = 0.0 if closed else first_opening  # what the approach path carries
        clear_until = None
        if self.config.clear_margin is not None:
            approach, clear_until = clear_approach(
                approach, lambda q: arm.spheres.at(q, path_opening or 0.0),
                self._near_grid(belief), belief.grid, self.config.clear_margin)
        segments = [TrajectorySegment(approach, path_opening, "approach-path",
                                      clear_until=clear_until)]
        for k, (phase, q) in enumerate(zip(cand.phases, joint_phases, strict=True)):
            hold = phase.hold_s
            if k == 0 and closed and phase.gripper_opening:  # the fingers open here
                hold = max(hold, OPEN_AT_FIRST_POSE_S)
            segments.append(TrajectorySegment(q, phase.gripper_opening, phase.label, hold))
        is_target = cand.label == belief.target_label and cand.primitive == "pick"
        last = joint_phases[-1][-1]
        home = TrajectorySegment(np.array([last.copy(), arm.arm.parked_q]),
                                 0.0 if closed else None, "return-home")
        recover = []
        if is_target:  # it ends holding the target up; when it did not lift it, let go, go home
            recover = [TrajectorySegment(np.array([last.copy()]), first_opening, "release",
                                         hold_s=0.3), home]
        else:
            segments.append(home)
        params = dict(cand.parameters)
        return Action(cand.primitive, cand.label, params, terms, segments, is_target, arm.name,
                      predicted_motion=cand.motion.copy(), recover=recover)
