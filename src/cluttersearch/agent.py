"""Agents: the stages composed into one `act(observation) -> Action`, selected by name.

An agent is an `AgentSpec` in one registry, AGENT_SPECS, saying which stages it uses: its
completer (none, the network, or the simulator's truth), whether it has memory, and whether
it is told where the target is. Code downstream asks the spec (`describe`), never the name.
- `baseline`: the paper's baseline system: no shape completion, no memory (the belief is
  rebuilt from each observation).
- `memory`: the baseline with volumetric memory (paper section 4.3; `memory/`).
- `completion`: the baseline with the free-space completion network (paper section 4.2).
- `full`: completion and memory, the paper's augmented system.
- `oracle-shape` (a reference that uses the simulator's truth, labelled so everywhere): the
  full system with each segment's true geometry in place of the network's completion.
- `oracle-target` (a reference that uses the simulator's truth): the baseline's planner, told
  where the target is, counts only hidden space that holds the target in its information term;
  its actions measure how hard a scene is.
Every agent tracks object identity across frames (mapping.identity) and reports it; agents
with memory also use the ids as their belief's labels. With memory the planner's belief has
two layers (memory.volumetric): its objects are this frame's segments, its space the memory's
whole map, remembered voxels being occupied space that no object owns.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .completion.registry import CompleterSettings, make_completer
from .mapping.belief import (
    BELIEF_VOXEL_SIZE,
    Belief,
    SensorModel,
    cast_frame,
    frame_labels,
    integrate,
    voxels_by_label,
)
from .mapping.grid import VoxelGrid
from .mapping.identity import ObjectTracker, TrackerConfig
from .mapping.shadows import Shadows, compute_shadows
from .mapping.target_room import in_room, room_radius, target_room
from .memory import MemoryConfig, VolumetricMemory
from .memory.volumetric import MemoryUpdate
from .perception.segmenters import DEFAULT_SEGMENTER, SegmenterContext, make_segmenter
from .perception.target import ColorTargetDetector
from .perception.target_shape import SphereCheck, TargetDetection, TargetShape, verify
from .planning.planner import ActionPlanner, PlannerConfig, PlanResult
from .planning.prism import Grasp, ball_grasps
from .registry import (  # noqa: F401  (re-exported: the registry's home is registry.py)
    AGENT_SPECS,
    AGENTS,
    COMPLETERS,
    AgentNotAvailable,
    AgentSpec,
    check_agent_name,
)
from .robot.model import ExecutionConfig, RobotModel
from .types import Action, Observation, Segmentation, Workspace
from .world.settings import SimulationConfig

FUTILE_STILL_SHARE = 0.7  # of a slid object's seen voxels still occupied: it did not move
FUTILE_PUSH_SHARE = 0.3  # of a push's predicted displacement: moved less, it was futile
DISTURBED_WIDEN = 0.05  # metres: how far around its sweep an action may have moved things,
# when the target's size is not known (else the target's radius)


@dataclass
class AgentConfig:
    segmenter: str = DEFAULT_SEGMENTER
    """"scenecut" (class-agnostic, the default) or "oracle" (the simulator's labels)."""
    voxel_size: float = BELIEF_VOXEL_SIZE  # metres: the belief's voxel edge, the authors'
    sensor: SensorModel = field(default_factory=SensorModel)
    detector: ColorTargetDetector = field(default_factory=ColorTargetDetector)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    completion_model: str | None = None
    """ONNX file; None: completion.AGENT_MODEL, `f_free_scenes.onnx` since 0.18.0 (before,
    `c_free_occluded.onnx`)."""
    completion_threshold: float | None = None
    """On the network output: a hidden voxel is completed occupied at or above it (higher
    completes less). None: infer.AGENT_THRESHOLD, 0.95 (calibrated occupancy probability
    0.77) since 0.10.0; before, 0.85 (infer.THRESHOLD, more likely occupied than not), with
    which the completion agents lost more balls off the table on development scenes."""
    completion_obstacle_threshold: float | None = None
    """On the network output: a completed voxel below it is *doubtful*
    (Belief.doubtful): it still leaves the shadows (the space the target may hide in), but
    is not part of the object acted on (its prism, as planner.sensed_prisms for every
    completed voxel) nor an obstacle to the planner (its collision count, the start-pose
    check, the target's finger clearance). None (the default): every completed voxel is the
    object. The simulator's true shapes (oracle-shape) are never doubtful."""
    completion_max_depth: float | None = None
    """Metres: the network's completed voxels farther than this from every seen voxel of
    their object are left out, so that they stay hidden space where the target may be
    (completion.completer.within_depth). None (the default): the network's whole output,
    within the constraints. The simulator's true shapes (oracle-shape) are never cut."""
    completed_shadow_patience: int | None = None
    """Frames in a row without a target detection after which completed voxels count as
    hidden space again: they are shadows (where the target may be) as for an agent without
    completion, while the objects keep their completed shapes (prisms, collisions, the
    moved voxels of the information term). 0: from the first frame. None (the default):
    completed voxels are never shadows."""
    memory: MemoryConfig = field(default_factory=MemoryConfig)  # agents with memory only
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    target_check: SphereCheck = field(default_factory=SphereCheck)
    """How a target-coloured segment must fit the target's known shape to be the target
    (perception.target_shape); used when the agent is told the shape."""
    failed_pick_radius: float = 0.02
    """Metres: a target Pick that did not lift the target rules out the same grasp direction
    (within failed_pick_yaw) at a ball detected this close to it; once every direction there
    has failed, that detection is not the target until it moves farther."""
    failed_pick_yaw: float = 35.0  # degrees, a closing line and its opposite being one
    target_room: float = 0.0
    """Share of the target's radius; when above 0, shadows count only where the target could
    be: within its radius of a place on the table where a ball of this share of its radius
    fits in unobserved, uncompleted space (mapping.target_room); when no place fits, every
    shadow voxel counts. Not for `oracle-target`, whose shadows are the target's own voxels.
    0 (the default): every shadow voxel counts. Measured at 0.6 on development scenes
    (docs/decision-layer.md): completion, full and oracle-shape then need fewer actions than
    the baseline, but mostly because the baseline and memory need more (memory +0.95
    actions, p = 0.03, against the default), so it is off; measured again in 0.19.0 on a
    dense development set, where it helps the baseline more than full (the completed agents'
    room loses the ball's place on 13-18 % of their hidden steps): off by its rule."""
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    """How the robot runs the planned paths (read by the world, not the agent)."""
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    """How the simulator renders and integrates (read by the simulated world only)."""
    avoid_futile_slides: bool = True
    """A Slide after which the next frame still shows its object where it was (the grasp
    closed on nothing, or the object did not follow) is not repeated: no later Slide grasps
    within planner.FUTILE_GRASP_RADIUS of its grasp point. Off (before 0.5.0): on a scene
    where a grasp closed on a part the belief held and the object lacked, the same Slide was
    chosen until the move limit."""
    avoid_futile_pushes: bool = False
    """A Push after which the next frame shows its object moved along the stroke less than
    FUTILE_PUSH_SHARE of the displacement the push predicted (the centroid of the object's
    seen voxels, before and after) is not repeated: no later Push starts within
    planner.FUTILE_PUSH_RADIUS of its start heading within planner.FUTILE_PUSH_DEG of its
    direction. Off (the default): measured on the development sets devd and devs
    (docs/decision-layer.md), it removes most such repeats (devs: 10-13 to 2) without a
    measured change in actions or successes."""

    def __post_init__(self) -> None:
        if self.completion_model is None:
            from .completion import AGENT_MODEL

            self.completion_model = str(AGENT_MODEL)
        if self.completion_threshold is None:
            from .completion.infer import AGENT_THRESHOLD

            self.completion_threshold = AGENT_THRESHOLD
        if self.execution.fast_segments == "clear" and self.planner.clear_margin is None:
            raise ValueError("execution.fast_segments 'clear' runs the part of the approach "
                             "the planner marks clear: set planner.clear_margin (metres, "
                             "e.g. 0.05) too")


def describe(spec: AgentSpec, config: AgentConfig) -> dict:
    """What an episode record says about the agent (and what a campaign's reuse check
    compares): its stages and the settings that change its behaviour."""
    out = {"agent": spec.name, "uses_simulator_truth": spec.uses_simulator_truth,
           "segmenter": config.segmenter,
           "pick_place_non_targets": config.planner.pick_place_non_targets,
           "sensed_prisms": config.planner.sensed_prisms, "rays": config.sensor.rays,
           "push_directions": config.planner.push_directions,
           "sweep_weight": config.planner.sweep_weight,
           "spare_target": config.planner.spare_target,
           "finger_clearance": config.planner.finger_clearance,
           "arm_clearance": config.planner.arm_clearance,
           "safe_return": config.planner.safe_return,
           "push_unreachable_target": config.planner.push_unreachable_target,
           "near_push_start": config.planner.near_push_start,
           "push_turn_deg": config.planner.push_turn_deg,
           "push_side": config.planner.push_side,
           "push_side_min_swept": config.planner.push_side_min_swept,
           "sweep_completed": config.planner.sweep_completed,
           "seen_grasps": config.planner.seen_grasps,
           "push_reveal_margin": config.planner.push_reveal_margin,
           "information_share": config.planner.information_share,
           "target_hue_range": [float(v) for v in config.detector.hue_range],
           "target_check": {**vars(config.target_check),
                            "failed_pick_radius": config.failed_pick_radius,
                            "failed_pick_yaw": config.failed_pick_yaw},
           "avoid_futile_slides": config.avoid_futile_slides,
           "avoid_futile_pushes": config.avoid_futile_pushes,
           "target_room": config.target_room}
    if spec.completion == "network":
        from .completion import model_name
        from .digest import file_sha256

        out["completion_model"] = model_name(config.completion_model)
        out["completion_model_sha256"] = file_sha256(config.completion_model)
        out["completion_threshold"] = config.completion_threshold
    elif spec.completion == "truth":
        out["completion_from_truth"] = True
    if spec.memory:
        out["memory"] = config.memory.as_dict()
    from .config import resolved

    out["config"] = resolved(config)  # every setting, resolved (config.py)
    return out


@dataclass
class Perception:
    """What the agent made of one frame before planning; timing_s: seconds per stage."""

    segmentation: Segmentation
    belief: Belief
    shadows: Shadows
    timing_s: dict[str, float]
    object_ids: dict[int, int]
    memory: MemoryUpdate | None
    target: TargetDetection = field(default_factory=TargetDetection)
    target_grasps: list[Grasp] | None = None
    room: np.ndarray | None = None
    """(nx, ny, nz) bool: where the target could be (mapping.target_room); None when the
    agent does not restrict its shadows so."""


@dataclass
class Decision:
    """What the agent decided and what it saw; timing_s: seconds per stage. object_ids: the
    belief's label -> object id (identity across the episode); memory: what memory did on
    this frame (None without memory)."""

    action: Action | None
    plan: PlanResult
    segmentation: Segmentation
    belief: Belief
    shadows: Shadows
    timing_s: dict[str, float]
    object_ids: dict[int, int] = field(default_factory=dict)
    memory: MemoryUpdate | None = None
    target: TargetDetection = field(default_factory=TargetDetection)
    """How the target was detected on this frame (its ball fit, the segments refused)."""
    room: np.ndarray | None = None  # Perception.room

    @property
    def action_object_id(self) -> int:
        return self.object_ids.get(self.action.object_label, 0) if self.action else 0


class Agent:
    """Segment, detect the target, cast the frame, follow object identity, build the belief
    (this frame alone, or the episode's memory), complete shapes (if the spec says so),
    compute shadows, plan. robot: a `robot.model.RobotModel`. One Agent serves one episode:
    it assumes the action it returned last was executed (the episode loop does so); call
    `reset` before reusing it."""

    def __init__(self, spec: AgentSpec, workspace: Workspace, robot: RobotModel,
                 config: AgentConfig | None = None, target_shape: TargetShape | None = None):
        """target_shape: what the target is (from the scene); None: the colour test alone
        decides, and the target's grasps are planned on the prism of its voxels."""
        self.spec = spec
        self.target_shape = target_shape
        self.name = spec.name
        self.config = config or AgentConfig()
        self.workspace = workspace
        self.robot = robot
        self.segmenter = make_segmenter(self.config.segmenter, SegmenterContext(
            workspace.lower, workspace.upper, robot))
        self.grid = VoxelGrid.over_box(workspace.lower, workspace.upper, self.config.voxel_size)
        self.planner = ActionPlanner(robot, workspace, self.config.planner)
        self.completer = make_completer(spec.completion, CompleterSettings(
            self.config.completion_model, self.config.completion_threshold,
            self.config.completion_obstacle_threshold, self.config.completion_max_depth))
        self._kinematics: dict = {}
        self.reset()

    def reset(self) -> None:
        """Forget the episode: object ids, memory, the last action."""
        self.tracker = ObjectTracker(self.grid, self.config.tracker)
        self.memory = (VolumetricMemory(self.grid, self.config.sensor, self.config.memory)
                       if self.spec.memory else None)
        self._last: tuple[Action, int] | None = None  # the last action and its object id
        self._target_id = 0  # the object id last classified as the target
        self._failed_picks: list[tuple[np.ndarray, float]] = []  # (ball centre (3,), yaw rad)
        self._disturbed: np.ndarray | None = None  # (nx, ny) columns the last action swept
        self._grasped: tuple[np.ndarray, np.ndarray] | None = None  # the last Slide's object
        # voxels (M, 3) as seen and its grasp point (3,) metres, until the next frame
        self._futile_grasps: list[np.ndarray] = []  # grasp points of Slides that moved nothing
        self._no_seen_grasps: set[int] = set()  # object ids a sensed-part grasp did not move
        self._pushed: tuple[np.ndarray, Action] | None = None  # the last Push's object voxels
        # (M, 3) as seen and the Push, until the next frame
        self._futile_pushes: list[np.ndarray] = []  # (x, y metres, direction radians) of
        # Pushes that moved their object less than FUTILE_PUSH_SHARE of the prediction
        self._frames_without_target = 0  # frames in a row whose detection found no target

    def describe(self) -> dict:
        return describe(self.spec, self.config)

    def _held_motion(self, action: Action) -> np.ndarray | None:
        from .memory.positive import held_motion
        from .robot.kinematics import kinematics_for

        if action.arm not in self._kinematics:
            self._kinematics[action.arm] = kinematics_for(self.robot.arm(action.arm))
        return held_motion(action, self._kinematics[action.arm])

    def act(self, observation: Observation, rng: np.random.Generator) -> Decision:
        """Perceive the frame, plan, and remember the chosen action as the one executed."""
        seen = self.perceive(observation)
        t = time.perf_counter()
        futile = np.array(self._futile_grasps) if self._futile_grasps else None
        futile_pushes = np.array(self._futile_pushes) if self._futile_pushes else None
        no_seen = {k for k, i in seen.object_ids.items() if i and i in self._no_seen_grasps}
        plan = self.planner.plan(seen.belief, seen.shadows, observation, rng, seen.target_grasps,
                                 futile, futile_pushes, no_seen)
        seen.timing_s["plan"] = time.perf_counter() - t
        if plan.action is not None and plan.action.is_target and seen.target.fit is not None:
            plan.action.parameters["ball_centre"] = np.round(seen.target.fit.centre, 4).tolist()
        decision = Decision(plan.action, plan, seen.segmentation, seen.belief, seen.shadows,
                            seen.timing_s, seen.object_ids, seen.memory, seen.target,
                            seen.room)
        self.will_execute(plan.action, seen.object_ids, seen.belief)
        return decision

    def will_execute(self, action: Action | None, object_ids: dict[int, int],
                     belief: Belief | None = None) -> None:
        """Tell the agent which action (planned on the last perceived frame, whose belief
        labels -> object ids are `object_ids`) runs before the next frame: memory and
        identity follow its object, and memory forgets the free space it disturbed (from
        `belief`, the one it was planned on). None: nothing moves."""
        self._last = ((action, object_ids.get(action.object_label, 0))
                      if action is not None else None)
        self._grasped = None
        self._pushed = None
        slide = self.config.avoid_futile_slides and action is not None and (
            action.primitive == "slide")
        push = self.config.avoid_futile_pushes and action is not None and (
            action.primitive == "push")
        if (slide or push) and belief is not None and (
                action.object_label in belief.object_voxels):
            v = belief.object_voxels[action.object_label]
            sensed = v[~belief.completed[tuple(v.T)] & ~belief.remembered[tuple(v.T)]]
            if slide:
                self._grasped = (sensed, np.asarray(action.parameters["grasp"], np.float64))
            elif len(sensed):
                self._pushed = (sensed, action)
        self._disturbed = None
        if action is not None and belief is not None and self.memory is not None:
            from .memory.disturbed import disturbed_columns

            widen = (self.target_shape.radius if self.target_shape is not None
                     and self.target_shape.radius else DISTURBED_WIDEN)
            self._disturbed = disturbed_columns(
                self.grid, action, belief.object_voxels.get(action.object_label), widen)

    def perceive(self, observation: Observation) -> Perception:
        """Everything before planning: segment, map, follow identity, remember, complete,
        shadows (the belief the planner, or a caller choosing its own action, acts on)."""
        timing = {}
        t = time.perf_counter()
        segmentation = self.segmenter.segment(observation)
        timing["segment"] = time.perf_counter() - t
        t = time.perf_counter()
        self._note_failed_pick()
        detection, target_grasps = self._detect_target(observation, segmentation)
        segmentation = Segmentation(segmentation.labels, segmentation.source, detection.label,
                                    segmentation.points)
        self._frames_without_target = 0 if detection.label else self._frames_without_target + 1
        timing["target"] = time.perf_counter() - t

        t = time.perf_counter()
        rays = cast_frame(self.grid, observation, self.config.sensor.rays)
        labels = frame_labels(self.grid, rays, segmentation)
        timing["map"] = time.perf_counter() - t
        self._note_futile_slide(labels)

        t = time.perf_counter()
        held = self._follow_last_action()
        segment_voxels = voxels_by_label(labels)
        ids = self.tracker.assign(segment_voxels)
        self._note_futile_push(segment_voxels, ids)
        timing["track"] = time.perf_counter() - t

        memory_update = None
        completion_free = None
        t = time.perf_counter()
        if self.memory is not None:
            segmentation, belief, target_grasps = self._remember(rays, labels, ids, segmentation,
                                                                 target_grasps, held)
            completion_free = belief.free & rays.carved  # this frame's free space
            memory_update = self.memory.last
            object_ids = {k: k for k in belief.object_voxels}
            timing["memory"] = time.perf_counter() - t
        else:
            belief = integrate(Belief(self.grid, self.config.sensor), observation, segmentation,
                               rays, labels)
            object_ids = dict(ids)
            timing["map"] += time.perf_counter() - t

        if self.completer is not None:
            t = time.perf_counter()
            self.completer.complete(belief, observation, segmentation, completion_free)
            timing["complete"] = time.perf_counter() - t
        t = time.perf_counter()
        shadows, room = self._shadows(belief, observation)
        timing["shadows"] = time.perf_counter() - t
        return Perception(segmentation, belief, shadows, timing, object_ids, memory_update,
                          detection, target_grasps, room)

    def _follow_last_action(self) -> tuple[int, np.ndarray] | None:
        """Move the tracker's copy of the last action's object by its predicted motion;
        (object id, (4, 4) motion) when the hand still holds it, else None."""
        if self._last is None:
            return None
        action, object_id = self._last
        motion = self._held_motion(action)
        predicted = motion if motion is not None else action.predicted_motion
        if predicted is not None:
            self.tracker.move(object_id, predicted)
        return None if motion is None else (object_id, motion)

    def _remember(self, rays, labels: np.ndarray, ids: dict[int, int],
                  segmentation: Segmentation, target_grasps, held):
        """Fold this frame into the volumetric memory, its segments relabelled by object id:
        (segmentation by id, belief, target grasps, None when memory holds a target this
        frame does not show)."""
        lut = np.zeros(max([0, *ids, int(segmentation.labels.max())]) + 1, np.int32)
        for label, object_id in ids.items():
            lut[label] = object_id
        target_id = ids.get(segmentation.target_label, 0)
        if target_id:
            self._target_id = target_id
        if self.config.memory.remember_target and target_id == 0:
            target_id = self._target_id  # the variant that keeps the target out of view
            target_grasps = None
        segmentation = Segmentation(lut[segmentation.labels], segmentation.source,
                                    ids.get(segmentation.target_label, 0))
        belief = self.memory.update(rays, lut[labels], target_id, segmentation.source, held,
                                    self._disturbed)
        return segmentation, belief, target_grasps

    def _shadows(self, belief: Belief, observation: Observation
                 ) -> tuple[Shadows, np.ndarray | None]:
        """The planner's shadows (without completed voxels, unless the target has stayed
        unseen for completed_shadow_patience frames; the target's own for the oracle; within
        the target's room when that is on) and the room ((nx, ny, nz) bool or None)."""
        shadows = compute_shadows(belief, observation)
        patience = self.config.completed_shadow_patience
        keep_completed = patience is not None and self._frames_without_target > patience
        if self.completer is not None and not keep_completed:  # no longer hidden space
            keep = ~belief.completed[tuple(shadows.voxels.T)]
            shadows = Shadows(shadows.voxels[keep], shadows.occluders[keep])
        room = None
        if self.spec.target_oracle:
            shadows = target_shadows(shadows, belief, observation)
        elif self.config.target_room > 0 and self.target_shape is not None:
            room = target_room(belief, room_radius(self.target_shape.radius,
                                                   self.target_shape.extents),
                               self.config.target_room)
            shadows = in_room(shadows, room)
        return shadows, room

    def _note_futile_slide(self, labels: np.ndarray) -> None:
        """A Slide after which this frame still shows its object where it was (at least
        FUTILE_STILL_SHARE of the voxels it was seen at are this frame's object voxels) moved
        nothing: remember its grasp point, so that no Slide grasps there again."""
        if self._grasped is None:
            return
        voxels, grasp = self._grasped
        self._grasped = None
        if len(voxels) and np.mean(labels[tuple(voxels.T)] > 0) >= FUTILE_STILL_SHARE:
            self._futile_grasps.append(grasp)
            if self._last is not None and self._last[0].parameters.get("seen_grasp"):
                self._no_seen_grasps.add(self._last[1])  # its sensed part does not carry it

    def _note_futile_push(self, segment_voxels: dict[int, np.ndarray], ids: dict[int, int]
                          ) -> None:
        """A Push after which this frame's segment of its object (by identity) has its
        centroid moved along the stroke by less than FUTILE_PUSH_SHARE of the predicted
        displacement did not do what it was chosen for: remember its start and direction,
        so that no Push repeats it (AgentConfig.avoid_futile_pushes). segment_voxels: this
        frame's label -> (M, 3) voxel indices; ids: label -> object id. An object the frame
        does not show decides nothing."""
        if self._pushed is None or self._last is None:
            return
        before, action = self._pushed
        self._pushed = None
        object_id = self._last[1]
        after = [segment_voxels[k] for k, i in ids.items() if i == object_id and k]
        if not object_id or not after or not len(after[0]):
            return
        g = self.grid
        params = action.parameters
        angle = float(np.deg2rad(params["direction_deg"]))
        direction = np.array([np.cos(angle), np.sin(angle)])
        moved = float((g.centers(after[0])[:, :2].mean(axis=0)
                       - g.centers(before)[:, :2].mean(axis=0)) @ direction)
        if moved < FUTILE_PUSH_SHARE * float(params["predicted_displacement_m"]):
            self._futile_pushes.append(np.array([*params["start"][:2], angle]))

    def _note_failed_pick(self) -> None:
        """A frame after a target Pick means the Pick did not lift the target (success ends
        the episode): remember where it aimed and how."""
        if self._last is None or not self._last[0].is_target:
            return
        params = self._last[0].parameters
        centre = params.get("ball_centre")
        if centre is None:  # planned on a prism: its grasp point stands for the centre
            centre = params.get("grasp")
        if centre is not None:
            self._failed_picks.append((np.asarray(centre, np.float64),
                                       float(np.deg2rad(params.get("grasp_yaw_deg", 0.0)))))

    def _untried(self, grasps: list[Grasp], centre: np.ndarray) -> list[Grasp]:
        """The grasps no failed target Pick near `centre` (3,) already tried."""
        cfg = self.config
        tried = [yaw for c, yaw in self._failed_picks
                 if np.linalg.norm(c[:2] - centre[:2]) <= cfg.failed_pick_radius]
        limit = np.deg2rad(cfg.failed_pick_yaw)

        def far(yaw: float) -> bool:  # closing directions are the same modulo pi
            return all(abs((yaw - t + np.pi / 2) % np.pi - np.pi / 2) > limit for t in tried)

        return [g for g in grasps if far(g.yaw)]

    def _detect_target(self, observation: Observation, segmentation: Segmentation
                       ) -> tuple[TargetDetection, list[Grasp] | None]:
        """The target in this frame (perception.target_shape.verify) and, for a ball, its
        grasps not yet tried where a Pick failed; a detection whose every grasp failed
        there is refused until it moves."""
        cfg = self.config
        untried: list[Grasp] | None = None

        def reject(label: int, fit) -> str:
            nonlocal untried
            untried = None
            if fit is None or self.target_shape is None:
                return ""
            grasps = ball_grasps(fit.centre, self.target_shape.radius, self.planner.max_opening)
            untried = self._untried(grasps, fit.centre) or None
            if grasps and untried is None:
                return ("every grasp direction of a ball here was tried by a Pick that did "
                        "not lift the target")
            return ""

        detection = verify(observation, segmentation, self.target_shape, cfg.detector,
                           cfg.target_check, reject=reject)
        return detection, (untried if detection.label else None)


def target_shadows(shadows: Shadows, belief: Belief, observation: Observation) -> Shadows:
    """Only the shadow voxels that hold part of the true target (the `oracle-target`
    reference; reads observation.ground_truth_target_points, the simulator's truth)."""
    points = observation.ground_truth_target_points
    if points is None:
        raise ValueError("the oracle-target reference needs the simulator's target points "
                         "(Observation.ground_truth_target_points); a real robot has none")
    grid = belief.grid
    index = grid.index_of(points)
    holds = np.zeros(grid.shape, dtype=bool)
    holds[tuple(index[grid.inside(index)].T)] = True
    keep = holds[tuple(shadows.voxels.T)] if len(shadows.voxels) else np.zeros(0, bool)
    return Shadows(shadows.voxels[keep], shadows.occluders[keep])


def make_agent(name: str, workspace: Workspace, robot: RobotModel,
               config: AgentConfig | None = None, target_shape: TargetShape | None = None
               ) -> Agent:
    """The agent registered as `name` (AGENT_SPECS) for a workspace and a RobotModel;
    target_shape: what the scene says the target is (None: the colour test alone)."""
    return Agent(check_agent_name(name), workspace, robot, config, target_shape)
