"""Agents: the stages composed into one `act(observation) -> Action`, selected by name.

`baseline` is the paper's baseline system: no shape completion, no memory (the belief is
rebuilt from each observation). The other names of DESIGN.md are reserved and rejected until
they are built.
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

AGENTS = ("baseline", "completion")
NOT_BUILT = {
    "memory": "volumetric memory is not built yet",
    "full": "volumetric memory is not built yet",
    "oracle": "the ground-truth-geometry agent is not built yet",
}


class AgentNotAvailable(ValueError):
    pass


def check_agent_name(name: str) -> None:
    if name in AGENTS:
        return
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


@dataclass
class Decision:
    """What the agent decided and what it saw; timing_s: seconds per stage."""

    action: Action | None
    plan: PlanResult
    segmentation: Segmentation
    belief: Belief
    shadows: Shadows
    timing_s: dict[str, float]


class BaselineAgent:
    """Segment, detect the target, build the belief from this frame, compute shadows, plan."""

    name = "baseline"

    completer = None

    def __init__(self, workspace, robot_base, config: AgentConfig | None = None):
        self.config = config or AgentConfig()
        self.workspace = workspace
        self.segmenter = make_segmenter(self.config.segmenter, SegmenterContext(
            workspace.lower, workspace.upper, robot_base))
        self.grid = VoxelGrid.over_box(workspace.lower, workspace.upper, self.config.resolution)
        self.planner = ActionPlanner(robot_base, workspace, self.config.planner)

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
        timing["shadows"] = time.perf_counter() - t
        t = time.perf_counter()
        plan = self.planner.plan(belief, shadows, observation, rng)
        timing["plan"] = time.perf_counter() - t
        return Decision(plan.action, plan, segmentation, belief, shadows, timing)


class CompletionAgent(BaselineAgent):
    """The baseline with shape completion (paper section 4.2): each object's hidden geometry is
    filled in by the free-space network before shadows, reward, collisions and grasps."""

    name = "completion"

    def __init__(self, workspace, robot_base, config: AgentConfig | None = None):
        from .completion.completer import BeliefCompleter

        super().__init__(workspace, robot_base, config)
        self.completer = BeliefCompleter(self.config.completion_model,
                                         threshold=self.config.completion_threshold)


def make_agent(name: str, workspace, robot_base, config: AgentConfig | None = None):
    check_agent_name(name)
    if name == "completion":
        return CompletionAgent(workspace, robot_base, config)
    return BaselineAgent(workspace, robot_base, config)
