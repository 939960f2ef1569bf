"""One episode: observe, perceive, map, plan, execute, until success or failure (paper §5).

Success: the target is held and lifted at least 10 cm above the table. Failure: the target
leaves the workspace, the move limit (3 x the non-target objects) is spent, no feasible action
exists, or the simulation becomes unstable. Every ending is recorded in episode.json, which is
rewritten after every action so that nothing already done is lost.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..agent import AgentConfig, Decision, make_agent
from ..types import StepRecord
from ..world.scene import Scene
from ..world.sim import SimulationUnstable, SimWorld

log = logging.getLogger(__name__)
LIFT_HEIGHT = 0.10


def episode_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(world rng, agent rng): independent streams fixed by the trial seed."""
    world, agent = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(world), np.random.default_rng(agent)


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file (recorded for the completion model an episode used)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _write(path: Path | None, record: dict[str, Any]) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2))
    tmp.replace(path)


def run_episode(scene: Scene, agent_name: str = "baseline", seed: int = 0,
                out_dir: Path | None = None, config: AgentConfig | None = None,
                renderer: str = "auto", depth_noise: str | None = None,
                on_step: Callable[[StepRecord], None] | None = None,
                on_decision: Callable[[Decision, Any], None] | None = None) -> dict[str, Any]:
    """Run one episode and return (and write, if out_dir) its record."""
    config = config or AgentConfig()
    world_rng, agent_rng = episode_rngs(seed)
    started = time.perf_counter()
    world = SimWorld(scene, world_rng, renderer=renderer, depth_noise=depth_noise)
    agent = make_agent(agent_name, scene.workspace, scene.robot.base, config)
    path = Path(out_dir) / "episode.json" if out_dir is not None else None
    record: dict[str, Any] = {
        "scene": scene.name, "scene_file": str(scene.path) if scene.path else None,
        "agent": agent_name, "segmenter": config.segmenter, "seed": seed,
        "success": False, "actions": 0, "failure": None, "max_actions": scene.max_actions,
        "renderer": world.renderer.name, "version": __version__, "steps": [],
    }
    if agent_name == "completion":
        record["completion_model"] = str(config.completion_model)
        record["completion_model_sha256"] = file_sha256(config.completion_model)
        record["completion_threshold"] = config.completion_threshold
    _write(path, record)
    observation = world.observe()
    last_decision = None
    try:
        while True:
            if not world.target_in_workspace():
                record["failure"] = "target left the workspace"
                break
            if record["actions"] >= scene.max_actions:
                record["failure"] = (f"move limit reached ({scene.max_actions} actions = 3 x "
                                     f"{len(scene.objects)} objects)")
                break
            decision = agent.act(observation, agent_rng)
            last_decision = decision
            if on_decision is not None:
                on_decision(decision, observation)
            if decision.action is None:
                record["failure"] = f"no feasible action: {decision.plan.reason}"
                break
            action = decision.action
            t = time.perf_counter()
            world.execute(action)
            execute_s = time.perf_counter() - t
            record["actions"] += 1
            success = world.target_lifted(LIFT_HEIGHT)
            t = time.perf_counter()
            if not success:
                observation = world.observe()
            observe_s = time.perf_counter() - t
            step = StepRecord(
                index=record["actions"], primitive=action.primitive, object=action.object_label,
                object_is_target=action.object_label == decision.belief.target_label,
                reward=action.reward.as_dict(), parameters=action.parameters,
                timing_s={"observe": round(observe_s, 4),
                          **{k: round(v, 4) for k, v in decision.timing_s.items()},
                          "execute": round(execute_s, 4)},
                candidates_scored=decision.plan.scored, candidates_checked=decision.plan.checked)
            record["steps"].append(step.as_dict())
            if on_step is not None:
                on_step(step)
            if success:
                record["success"] = True
                break
            _write(path, record)
    except SimulationUnstable as exc:
        record["failure"] = f"simulation unstable: {exc}"
    record["sim_time_s"] = round(world.sim_time_s, 3)
    record["wall_time_s"] = round(time.perf_counter() - started, 3)
    _write(path, record)
    record["_last_decision"] = last_decision
    record["_last_observation"] = observation
    world.close()
    return record


def public(record: dict[str, Any]) -> dict[str, Any]:
    """The record without the in-memory extras (for printing and JSON)."""
    return {k: v for k, v in record.items() if not k.startswith("_")}
