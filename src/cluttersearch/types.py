"""The data that crosses stage boundaries.

Frames: the world frame is the table frame (origin at the centre of the table top, z up, robot
on the +x side). Camera frames follow the OpenCV convention (x right, y down, z forward).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np

DEFAULT_WORKSPACE = ((-0.4, 0.4), (-0.6, 0.6), (-0.02, 0.5))  # metres, the table frame


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box in the table frame, metres: ((xmin, xmax), (ymin, ymax), (zmin, zmax))."""

    x: tuple[float, float] = DEFAULT_WORKSPACE[0]
    y: tuple[float, float] = DEFAULT_WORKSPACE[1]
    z: tuple[float, float] = DEFAULT_WORKSPACE[2]

    def contains_xy(self, x: float, y: float) -> bool:
        return self.x[0] <= x <= self.x[1] and self.y[0] <= y <= self.y[1]

    @property
    def lower(self) -> tuple[float, float, float]:
        return (self.x[0], self.y[0], self.z[0])

    @property
    def upper(self) -> tuple[float, float, float]:
        return (self.x[1], self.y[1], self.z[1])


@dataclass(frozen=True)
class Observation:
    """One RGB-D frame and the robot's joint state when it was taken.

    rgb: (H, W, 3) uint8. depth: (H, W) float32, metres along the optical axis, 0 = no return.
    K: (3, 3) float64 pinhole intrinsics. world_from_camera: (4, 4) float64, OpenCV camera frame.
    joint_positions: arm name -> (7,) float64 radians, every arm's configuration when the frame
    was taken (the robot knows its own state).
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    world_from_camera: np.ndarray
    joint_positions: Mapping[str, np.ndarray]
    ground_truth_labels: np.ndarray | None = None
    """(H, W) int32 simulator segmentation (0 = table/robot/background); only the `oracle`
    segmenter and tests may read it. None on a real robot."""
    ground_truth_target_points: np.ndarray | None = None
    """(N, 3) float64 points inside the target's true shape, metres, world frame; only the
    references that say they use the simulator's truth (`oracle-target`) and tests may read
    it. None on a real robot."""
    ground_truth_object_points: Mapping[int, np.ndarray] | None = None
    """ground-truth label (as in ground_truth_labels) -> (N, 3) float64 points inside that
    object's true shape at its current pose, metres, world frame; only `oracle-shape` and
    tests may read it. None on a real robot."""

    @property
    def camera_position(self) -> np.ndarray:
        """(3,) float64, metres, world frame."""
        return self.world_from_camera[:3, 3]


@dataclass(frozen=True)
class Segmentation:
    """labels: (H, W) int32; 0 = table/background/robot, 1..K = object segments.

    source names the segmenter that produced it (for example "oracle").
    target_label: the segment classified as the target, or 0 when none is.
    points: (H, W, 3) float64 world points of the frame's pixels (NaN where the depth has no
    return), when the segmenter computed them on the way (perception.geometry
    .organized_points of the observation); None otherwise.
    """

    labels: np.ndarray
    source: str
    target_label: int = 0
    points: np.ndarray | None = None

    @property
    def segment_ids(self) -> list[int]:
        """The labels present other than 0, ascending."""
        flat = self.labels.ravel()
        if flat.size and flat.min() >= 0:  # counting is faster than np.unique's sort
            ids = np.flatnonzero(np.bincount(flat))
        else:
            ids = np.unique(flat)
        return [int(i) for i in ids if i != 0]


@dataclass(frozen=True)
class RewardTerms:
    """The four heuristic values of paper eq. 2, this project's sweep term (hidden voxels the
    candidate drags its object or the hand through; planning.reward.sweep) and their weighted
    sum nu."""

    information: float
    dispersion: float
    direction: float
    collision: float
    total: float
    sweep: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class TrajectorySegment:
    """A joint-space path and the gripper command held while it runs.

    joint_path: (N, 7) float64 radians. gripper_opening: metres between the fingers; None keeps
    the current command (set when the segment starts).
    """

    joint_path: np.ndarray
    gripper_opening: float | None = None
    label: str = ""
    hold_s: float = 0.0
    """Seconds to hold the last waypoint after the path (lets the gripper close)."""
    clear_until: int | None = None
    """Index of a waypoint up to which the path, edges included, keeps the planner's
    `clear_margin` from every occupied or hidden voxel of the belief (planner
    `clear_approach`); a driver may run that part at its free-space speed
    (ExecutionConfig.fast_segments "clear"). None: not marked."""


@dataclass
class Action:
    """A chosen primitive with everything needed to execute it and to report it."""

    primitive: str
    """"push", "slide" or "pick": what the planner chose (`recovery()` keeps its action's)."""
    object_label: int
    parameters: dict[str, Any]
    reward: RewardTerms
    segments: list[TrajectorySegment] = field(default_factory=list)
    is_target: bool = False
    arm: str = ""
    """The arm that runs every segment (a name of the robot model)."""
    predicted_motion: np.ndarray | None = None
    """(4, 4) world_from_world rigid motion the planner predicts for the object."""
    recover: list[TrajectorySegment] = field(default_factory=list)
    """Segments to run after a target Pick that did not lift the target: open the hand where it
    stopped and go home (empty for every other action, which ends at home)."""

    def __repr__(self) -> str:
        """One line: the primitive, its object and arm, the reward, the path's length."""
        waypoints = sum(len(seg.joint_path) for seg in self.segments)
        target = ", target" if self.is_target else ""
        return (f"Action({self.primitive} object {self.object_label}{target}, {self.arm} arm, "
                f"reward {self.reward.total:+.3f}, {len(self.segments)} segments, "
                f"{waypoints} waypoints)")

    def recovery(self) -> Action | None:
        """The same primitive on the same arm and object with `recover` as its segments
        (what a world executes after a target Pick that did not lift the target), or None
        when there is none."""
        if not self.recover:
            return None
        return Action(self.primitive, self.object_label, {}, self.reward, self.recover, False,
                      self.arm)


@dataclass
class StepRecord:
    """One executed action in an episode, as written to episode.json."""

    index: int
    primitive: str
    object: int
    object_is_target: bool
    arm: str
    reward: dict[str, float]
    parameters: dict[str, Any]
    timing_s: dict[str, float]
    candidates_scored: int
    candidates_checked: int
    object_id: int = 0
    """The object's identity across the episode (mapping.identity); `object` is the label
    the planner used, the same as object_id for agents with memory."""
    objects_seen: list[int] = field(default_factory=list)
    """Ids of the objects segmented in the frame the decision was made on."""
    memory: dict[str, int] | None = None
    """What memory did on that frame (voxels moved, removed, remembered); None without."""
    recovered: bool = False
    """A target Pick that did not lift the target, after which the hand let go and went home
    (Action.recover)."""
    target_pick: dict[str, Any] | None = None
    """For a target Pick: its grasp, what it was planned on (a ball fit or the prism), whether
    it was aimed at the true target (simulator truth, evaluation only) and whether it lifted."""
    target_refused: dict[str, str] = field(default_factory=dict)
    """Target-coloured segments (labels) of the frame that were not taken for the target, and
    why (their geometry does not fit the target, or a Pick there already failed)."""
    plan_reason: str = ""
    """Why the planner chose this action ("best feasible candidate", "target visible: pick",
    "target visible but out of reach: pushed toward the table's centre", and whether it was
    planned without the open-finger and arm-link checks)."""
    target_unpicked: dict[str, Any] | None = None
    """When the frame showed the target and no Pick of it was feasible: its grasps, those
    the open fingers' clearance dropped, the objects blocking them, and the kinds of reasons
    the others were infeasible (planning.planner.PlanResult.target_unpicked); None else."""
    mechanisms: dict[str, Any] | None = None
    """Evaluation only, from the simulator's truth (experiments.mechanisms): the share of the
    true target believed free, ghost voxels, shadow blamed on unseen objects, each reward
    term's spread over the step's candidates. None on a real robot."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class World(Protocol):
    """What the episode loop needs from a world: the simulator implements it, and so can a
    real robot (observe from its RGB-D camera, execute joint trajectories with its grippers).
    It is a context manager: `with world:` closes it however the episode ends.

    Success and failure are not the world's to say: a `Referee` judges them (the simulator
    has one; on a real robot an operator or an external tracker does).
    """

    def observe(self) -> Observation:
        """The next RGB-D frame with every arm's joint state."""
        ...

    def execute(self, action: Action) -> None:
        """Run every segment of the action on action.arm, then let the scene come to rest."""
        ...

    def joint_positions(self) -> dict[str, np.ndarray]:
        """arm name -> (7,) float64 radians, now."""
        ...

    def close(self) -> None: ...

    def __enter__(self) -> World: ...

    def __exit__(self, *exc: object) -> None: ...


class Referee(Protocol):
    """Judges an episode from outside the agent: only a simulator (or an external tracker)
    knows where the target really is."""

    def target_lifted(self) -> bool:
        """True when the target is held and lifted clear of the table (success)."""
        ...

    def target_in_workspace(self) -> bool:
        """False once the target has left the workspace or fallen off the table (failure)."""
        ...
