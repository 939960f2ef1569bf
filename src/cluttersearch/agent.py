"""Agents: the stages composed into one `act(observation) -> Action`, selected by name.

An agent is an `AgentSpec` in one registry, AGENT_SPECS, saying which stages it uses; code
downstream asks the spec (`describe`), never the name. Built:
- `baseline`: the paper's baseline system: no shape completion, no memory (the belief is
  rebuilt from each observation).
- `completion`: the baseline with the free-space completion network (paper section 4.2).
- `oracle-target` (a reference that uses the simulator's truth, labelled so everywhere): the
  baseline's planner, told where the target is, counts only hidden space that holds the
  target in its information term; its actions measure how hard a scene is.
The other names of DESIGN.md are reserved and rejected until they are built.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .mapping.belief import Belief, SensorModel, integrate
from .mapping.grid import VoxelGrid
from .mapping.shadows import Shadows, compute_shadows
from .perception.segmenters import DEFAULT_SEGMENTER, SegmenterContext, make_segmenter
from .perception.target import ColorTargetDetector
from .planning.planner import ActionPlanner, PlannerConfig, PlanResult
from .types import Action, Observation, Segmentation


@dataclass(frozen=True)
class AgentSpec:
    """Which stages an agent uses. completion: the completion network fills in each object's
    hidden geometry. target_oracle: the information term counts only hidden voxels that hold
    the true target (simulator truth). uses_simulator_truth: labelled as a reference."""

    name: str
    description: str
    completion: bool = False
    target_oracle: bool = False

    @property
    def uses_simulator_truth(self) -> bool:
        return self.target_oracle


AGENT_SPECS: dict[str, AgentSpec] = {spec.name: spec for spec in (
    AgentSpec("baseline", "no shape completion, no memory (the paper's baseline)"),
    AgentSpec("completion", "the baseline with shape completion (free-space network)",
              completion=True),
    AgentSpec("oracle-target", "reference (simulator truth): the baseline told where the "
              "target is; information counts only hidden space holding the target",
              target_oracle=True),
)}
AGENTS = tuple(AGENT_SPECS)
NOT_BUILT = {
    "memory": "volumetric memory is not built yet",
    "full": "volumetric memory is not built yet",
    "oracle-shape": "the ground-truth-geometry reference is not built yet",
}


class AgentNotAvailable(ValueError):
    pass


def check_agent_name(name: str) -> AgentSpec:
    if name in AGENT_SPECS:
        return AGENT_SPECS[name]
    if name in NOT_BUILT:
        raise AgentNotAvailable(f"agent {name!r} is not available: {NOT_BUILT[name]} "
                                f"(available: {', '.join(AGENTS)})")
    raise AgentNotAvailable(f"unknown agent {name!r} (available: {', '.join(AGENTS)}; "
                            f"planned: {', '.join(NOT_BUILT)})")


@dataclass
class AgentConfig:
    segmenter: str = DEFAULT_SEGMENTER
    resolution: float = 0.01  # metres, the authors' voxel size
    sensor: SensorModel = field(default_factory=SensorModel)
    detector: ColorTargetDetector = field(default_factory=ColorTargetDetector)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    completion_model: str | None = None  # ONNX file; None = the shipped free-space model
    completion_threshold: float | None = None  # on the network output; None = infer.THRESHOLD

    def __post_init__(self) -> None:
        if self.completion_model is None:
            from .completion import WEIGHTS_DIR

            self.completion_model = str(WEIGHTS_DIR / "c_free_occluded.onnx")
        if self.completion_threshold is None:
            from .completion.infer import THRESHOLD

            self.completion_threshold = THRESHOLD


def describe(spec: AgentSpec, config: AgentConfig) -> dict:
    """What an episode record says about the agent (and what a campaign's reuse check
    compares): its stages and the settings that change its behaviour."""
    out = {"agent": spec.name, "uses_simulator_truth": spec.uses_simulator_truth,
           "segmenter": config.segmenter,
           "pick_place_non_targets": config.planner.pick_place_non_targets}
    if spec.completion:
        from .experiments.episode import file_sha256

        out["completion_model"] = str(config.completion_model)
        out["completion_model_sha256"] = file_sha256(config.completion_model)
        out["completion_threshold"] = config.completion_threshold
    return out


@dataclass
class Decision:
    """What the agent decided and what it saw; timing_s: seconds per stage."""

    action: Action | None
    plan: PlanResult
    segmentation: Segmentation
    belief: Belief
    shadows: Shadows
    timing_s: dict[str, float]


class Agent:
    """Segment, detect the target, build the belief from this frame, complete shapes (if the
    spec says so), compute shadows, plan. robot: a `robot.model.RobotModel`."""

    def __init__(self, spec: AgentSpec, workspace, robot, config: AgentConfig | None = None):
        self.spec = spec
        self.name = spec.name
        self.config = config or AgentConfig()
        self.workspace = workspace
        self.segmenter = make_segmenter(self.config.segmenter, SegmenterContext(
            workspace.lower, workspace.upper, robot))
        self.grid = VoxelGrid.over_box(workspace.lower, workspace.upper, self.config.resolution)
        self.planner = ActionPlanner(robot, workspace, self.config.planner)
        self.completer = None
        if spec.completion:
            from .completion.completer import BeliefCompleter

            self.completer = BeliefCompleter(self.config.completion_model,
                                             threshold=self.config.completion_threshold)

    def describe(self) -> dict:
        return describe(self.spec, self.config)

    def act(self, observation: Observation, rng: np.random.Generator) -> Decision:
        timing = {}
        t = time.perf_counter()
        segmentation = self.segmenter.segment(observation)
        segmentation = self.config.detector.detect(observation.rgb, segmentation)
        timing["segment"] = time.perf_counter() - t
        t = time.perf_counter()
        belief = integrate(Belief(self.grid, self.config.sensor), observation, segmentation)
        timing["map"] = time.perf_counter() - t
        if self.completer is not None:
            t = time.perf_counter()
            self.completer.complete(belief, observation, segmentation)
            timing["complete"] = time.perf_counter() - t
        t = time.perf_counter()
        shadows = compute_shadows(belief, observation)
        if self.completer is not None:  # completed voxels are no longer hidden space
            keep = ~belief.completed[tuple(shadows.voxels.T)]
            shadows = Shadows(shadows.voxels[keep], shadows.occluders[keep])
        if self.spec.target_oracle:
            shadows = target_shadows(shadows, belief, observation)
        timing["shadows"] = time.perf_counter() - t
        t = time.perf_counter()
        plan = self.planner.plan(belief, shadows, observation, rng)
        timing["plan"] = time.perf_counter() - t
        return Decision(plan.action, plan, segmentation, belief, shadows, timing)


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


def make_agent(name: str, workspace, robot, config: AgentConfig | None = None) -> Agent:
    """The agent registered as `name` (AGENT_SPECS) for a workspace and a RobotModel."""
    return Agent(check_agent_name(name), workspace, robot, config)
