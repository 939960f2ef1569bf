"""One episode: observe, perceive, map, plan, execute, until success or failure (paper §5).

`run_episode` is the loop: it talks to a world only through the `types.World` interface
(observe, execute, joint state, close), which `SimWorld` implements and a real robot can, and
asks a `types.Referee` for success and failure. `run_sim_episode` builds the simulated world
and its referee for a scene and runs the loop.

Success: the target is held and lifted at least 10 cm above the table (Pick is the retrieval;
a Pick that does not lift the target clear counts as an action and the search goes on). The
episode fails when the target leaves the workspace, the move limit (3 x the non-target objects)
is spent, no feasible action exists, or the simulation becomes unstable. Every ending is
recorded in episode.json, which is written atomically after every action so that nothing
already done is lost.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..agent import Agent, AgentConfig, Decision, make_agent
from ..digest import file_sha256
from ..types import Referee, StepRecord, World
from ..world.scene import Scene
from ..world.sim import SimReferee, SimulationUnstable, SimWorld
from .mechanisms import step_counters, target_displacement
from .provenance import platform_info
from .records import dumps

log = logging.getLogger(__name__)
LIFT_HEIGHT = 0.10
ROBOT_HIDES_VIEW_SHARE = 0.05  # a first frame without objects names the robot above this


def episode_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(world rng, agent rng): independent streams fixed by the trial seed."""
    world, agent = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(world), np.random.default_rng(agent)


def _write(path: Path | None, record: dict[str, Any]) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(dumps(record, indent=2))
    tmp.replace(path)


def run_episode(world: World, agent: Agent, referee: Referee, rng: np.random.Generator,
                max_actions: int, record: dict[str, Any], path: Path | None = None,
                on_step: Callable[[StepRecord], None] | None = None,
                on_decision: Callable[[Decision, Any], None] | None = None) -> dict[str, Any]:
    """The loop (module docstring) on any world; fills and returns `record` (written to
    `path` after every action when given). rng: the agent's generator."""
    record.setdefault("steps", [])
    record.update(success=False, actions=0, failure=None, max_actions=max_actions)
    _write(path, record)
    started = time.perf_counter()
    observation = world.observe()
    last_decision = None
    executing = None  # "action N (push object 3, left arm)" while the world executes it
    try:
        while True:
            if not referee.target_in_workspace():
                record["failure"] = "target left the workspace"
                break
            if record["actions"] >= max_actions:
                record["failure"] = f"move limit reached ({max_actions} actions)"
                break
            decision = agent.act(observation, rng)
            last_decision = decision
            mechanisms = step_counters(decision, observation, _weights(agent, decision))
            if on_decision is not None:
                on_decision(decision, observation)
            if decision.action is None:
                record["failure"] = f"no feasible action: {decision.plan.reason}"
                if record["actions"] == 0 and not decision.belief.object_voxels:
                    record["failure"] += _hidden_view_note(world)
                break
            action = decision.action
            executing = (f"action {record['actions'] + 1} ({action.primitive} object "
                         f"{action.object_label}, {action.arm} arm)")
            aimed = _aimed_at_target(action, referee)  # before the action moves anything
            t = time.perf_counter()
            world.execute(action)
            record["actions"] += 1
            success = referee.target_lifted()
            pick = None
            if action.is_target:  # what a reader needs to count target Picks
                pick = _target_pick(action, decision, aimed, success)
            recovery = None if success else action.recovery()
            if recovery is not None:  # a target Pick that did not lift it: let go, go home
                executing = f"the recovery after action {record['actions']}"
                world.execute(recovery)
            executing = None
            execute_s = time.perf_counter() - t
            t = time.perf_counter()
            seen_before = observation
            if not success:
                observation = world.observe()
            observe_s = time.perf_counter() - t
            if mechanisms is not None:  # evaluation only: how far the action moved the ball
                mechanisms["target_moved_m"] = (None if success else
                                                target_displacement(seen_before, observation))
            step = _step_record(record["actions"], decision, observe_s, execute_s,
                                recovery is not None, pick, mechanisms)
            record["steps"].append(step.as_dict())
            if on_step is not None:
                on_step(step)
            if success:
                record["success"] = True
                break
            _write(path, record)
    except SimulationUnstable as exc:
        record["failure"] = (f"simulation unstable: {exc}"
                             + (f" during {executing}" if executing else ""))
    record["loop_wall_time_s"] = round(time.perf_counter() - started, 3)
    _write(path, record)
    record["_last_decision"] = last_decision
    record["_last_observation"] = observation
    return record


def _step_record(index: int, decision: Decision, observe_s: float, execute_s: float,
                 recovered: bool, pick: dict[str, Any] | None,
                 mechanisms: dict[str, Any] | None) -> StepRecord:
    """The record of the step that executed decision.action (seconds: wall time)."""
    action = decision.action
    assert action is not None
    return StepRecord(
        index=index, primitive=action.primitive, object=action.object_label,
        object_is_target=action.object_label == decision.belief.target_label,
        arm=action.arm, reward=action.reward.as_dict(), parameters=action.parameters,
        timing_s={"observe": round(observe_s, 4),
                  **{k: round(v, 4) for k, v in decision.timing_s.items()},
                  "execute": round(execute_s, 4)},
        candidates_scored=decision.plan.scored, candidates_checked=decision.plan.checked,
        object_id=decision.action_object_id, recovered=recovered,
        objects_seen=sorted({decision.object_ids.get(k, k)
                             for k in decision.segmentation.segment_ids}),
        memory=(None if decision.memory is None else
                {k: int(v) for k, v in vars(decision.memory).items()}),
        target_pick=pick, target_refused=_refused(decision),
        plan_reason=decision.plan.reason,
        target_unpicked=(None if action.is_target
                         else getattr(decision.plan, "target_unpicked", None)),
        mechanisms=mechanisms)


def _weights(agent, decision=None) -> tuple[float, ...]:
    """The reward weights the agent scored this decision's candidates with, the paper's four
    and the sweep term's (any object with `act` may stand in for an Agent)."""
    from ..planning.reward import WEIGHTS

    planner = getattr(getattr(agent, "config", None), "planner", None)
    weights = tuple(getattr(planner, "weights", WEIGHTS))
    step_weights = getattr(getattr(agent, "planner", None), "weights", None)
    if callable(step_weights) and decision is not None:  # planning.planner.ActionPlanner
        weights = step_weights(len(decision.shadows.voxels))
    return (*weights, getattr(planner, "sweep_weight", 0.0))


def _aimed_at_target(action, referee: Referee) -> bool | None:
    """For a target Pick, the simulator's truth (evaluation only): is the object nearest its
    grasp the target? None for other actions or where the referee cannot tell."""
    aimed_at = getattr(referee, "aimed_at_target", None)
    grasp = action.parameters.get("grasp")
    if not action.is_target or aimed_at is None or grasp is None:
        return None
    return bool(aimed_at(np.asarray(grasp, np.float64)))


def _target_pick(action, decision: Decision, aimed: bool | None, lifted: bool
                 ) -> dict[str, Any]:
    """A target Pick's grasp, aim (`_aimed_at_target`, evaluation only) and outcome for the
    record."""
    params = action.parameters
    fit = decision.target.fit
    return {"grasp": params.get("grasp"), "grasp_width_m": params.get("grasp_width_m"),
            "grasp_yaw_deg": params.get("grasp_yaw_deg"),
            "planned_on": "ball fit" if fit is not None else "prism",
            "fit": fit.as_dict() if fit is not None else None,
            "aimed_at_target": aimed, "lifted": bool(lifted)}


def _refused(decision: Decision) -> dict[str, str]:
    """Target-coloured segments of the decision's frame that were not taken for the target,
    and why (perception.target_shape)."""
    return {str(k): why for k, why in (decision.target.refused or {}).items()}


def _hidden_view_note(world: World) -> str:
    """What a first frame without objects says about the robot hiding the view, where the
    world can tell (the simulator can; a real robot need not)."""
    share_of = getattr(world, "robot_hidden_share", None)
    if share_of is None:
        return ""
    share = share_of()
    if share <= ROBOT_HIDES_VIEW_SHARE:
        return ""
    return (f" (the robot hides {share:.0%} of the table x, y in [-0.4, 0.4] from the camera: "
            "move the camera or the robot)")


def run_sim_episode(scene: Scene, agent_name: str = "baseline", seed: int = 0,
                    out_dir: Path | None = None, config: AgentConfig | None = None,
                    renderer: str = "auto", depth_noise: str | None = None,
                    on_step: Callable[[StepRecord], None] | None = None,
                    on_decision: Callable[[Decision, Any], None] | None = None,
                    max_actions: int | None = None, physics: str = "sleep") -> dict[str, Any]:
    """Build the scene in simulation with its referee, run one episode, and return (and
    write, if out_dir) its record. max_actions: a lower move limit than the paper's
    (scene.max_actions), for quick checks; the record says which limit held. physics:
    world.sim.PHYSICS ("sleep", the default, or the reference "awake")."""
    config = config or AgentConfig()
    if scene.target.hue_range is not None:  # the scene says what colour its target is
        from dataclasses import replace

        from ..world.playable import scene_detector

        config = replace(config, detector=scene_detector(scene, config.detector))
    world_rng, agent_rng = episode_rngs(seed)
    started = time.perf_counter()
    path = Path(out_dir) / "episode.json" if out_dir is not None else None
    with SimWorld(scene, world_rng, renderer=renderer, depth_noise=depth_noise,
                  physics=physics, execution=config.execution,
                  simulation=config.simulation) as world:
        agent = make_agent(agent_name, scene.workspace, world.robot, config,
                           world.target_shape())
        record: dict[str, Any] = {
            "scene": scene.name, "scene_file": str(scene.path) if scene.path else None,
            "scene_sha256": file_sha256(scene.path) if scene.path else None,
            **agent.describe(), "seed": seed, "robot": world.robot.name,
            "renderer": world.renderer.name, "physics": physics,
            "stall_guard": world.stall_guard,
            "free_speed_fraction": world.execution.free_speed_fraction,
            "stall_checks": world.execution.stall_checks,
            "fast_segments": world.execution.fast_segments,
            "render_samples": world.simulation.render_samples,
            "noslip_iterations": world.simulation.noslip_iterations,
            "first_settle": world.simulation.first_settle,
            "version": __version__, "platform": platform_info(),
            "steps": [],
        }
        record = run_episode(world, agent, SimReferee(world, LIFT_HEIGHT), agent_rng,
                             scene.max_actions if max_actions is None else max_actions,
                             record, path, on_step, on_decision)
        record["sim_time_s"] = round(world.sim_time_s, 3)
        record["stalled_segments"] = list(world.stalls)  # what the stall guard cut short
    record["wall_time_s"] = round(time.perf_counter() - started, 3)
    _write(path, public(record))
    return record


def public(record: dict[str, Any]) -> dict[str, Any]:
    """The record without the in-memory extras (for printing and JSON)."""
    return {k: v for k, v in record.items() if not k.startswith("_")}
