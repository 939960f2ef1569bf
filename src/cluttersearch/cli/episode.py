"""`demo`, `run` and `view`: one episode, its pictures and recordings."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def _format_step(step) -> str:
    r = step.reward
    t = step.timing_s
    times = " ".join(f"{k}={v:.2f}s" for k, v in t.items())
    target = " (target)" if step.object_is_target else ""
    obj = step.object_id or step.object  # the identity episode.json's object_id holds
    return (f"action {step.index:2d}: {step.primitive:5s} object {obj}{target} "
            f"({step.arm} arm) | reward "
            f"{r['total']:+.3f} = info {r['information']:.0f}, disp {r['dispersion']:.3f}, "
            f"dir {r['direction']:+.3f}, coll {r['collision']:.0f} | {times}"
            + (" | not lifted: let go, arm home" if step.recovered else ""))


def _agent_config(args, file_settings: dict | None = None, where: str = ""):
    """The AgentConfig an experiment file's [agent] table, the command's setting options
    (parser.SHORTCUTS) and --set make, in that order (later wins); ConfigError for a bad key
    or value."""
    from ..agent import AgentConfig
    from ..config import parse_assignments, with_settings
    from .parser import shortcut_settings

    config = AgentConfig()
    if file_settings:
        config = with_settings(config, file_settings, where)
    config = with_settings(config, shortcut_settings(args), "command line")
    return with_settings(config, parse_assignments(getattr(args, "settings", None) or []),
                         "--set")


class _Extras:
    """What `run` writes beside episode.json, collected step by step: each step's belief
    (--save-belief), the overview and strip pictures (--overview), the rerun recording
    (--record)."""

    def __init__(self, overview: bool, record_path: Path | None, save_belief: Path | None,
                 robot) -> None:
        self.overview, self.record_path, self.save_belief = overview, record_path, save_belief
        self.first = None
        self.panels: list = []
        self.beliefs = 0
        self.recording = None
        self.octomap = False
        if record_path is not None:
            from ..viz.recording import EpisodeRecording

            self.recording = EpisodeRecording(record_path, robot)  # MissingExtra without rerun
        if save_belief is not None:
            try:
                import pyoctomap  # noqa: F401
                self.octomap = True
            except ImportError:
                print("note: no pyoctomap, so no .bt files (pip install "
                      "'cluttersearch[bench]'); writing PLY only", file=sys.stderr)

    def keep(self, decision, observation) -> None:
        """The agent's on_decision hook."""
        if self.save_belief is not None:
            from ..mapping import export

            export.save_belief(self.save_belief, self.beliefs, decision.belief,
                               decision.shadows, decision.object_ids, self.octomap)
            self.beliefs += 1
        self.first = self.first or (decision, observation)
        if self.overview:
            from ..viz.strip import strip_panel

            self.panels.append(strip_panel(decision, len(self.panels) + 1))
        if self.recording is not None:
            self.recording.decision(decision, observation)

    def close(self) -> None:
        if self.recording is not None:
            self.recording.close()

    def write(self, record: dict, scene, agent: str, seed: int, out: Path) -> None:
        """The pictures, and a line naming each file written."""
        if self.save_belief is not None:
            kinds = "PLY and OctoMap .bt" if self.octomap else "PLY"
            print(f"wrote {self.beliefs} steps' beliefs ({kinds}) in {self.save_belief}")
        if self.overview and self.first is not None:
            from ..viz.overview import save_overview

            decision, observation = self.first
            path = save_overview(out / "overview.png", observation, decision.segmentation,
                                 decision.belief, decision.shadows,
                                 f"scene {scene.name}, first observation (segmenter "
                                 f"{decision.segmentation.source})")
            print(f"wrote {path}")
        if self.overview and self.panels:
            from ..viz.strip import save_strip

            result = "success" if record["success"] else f"failure: {record['failure']}"
            path = save_strip(out / "strip.png", self.panels, f"{scene.name}, agent {agent}, "
                              f"seed {seed}: {result} after {record['actions']} actions")
            print(f"wrote {path}")
        if self.recording is not None:
            print(f"wrote {self.record_path} ({self.recording.steps} steps; open it with "
                  f"`cluttersearch view {self.record_path}`)")


def _checked_inputs(args):
    """(agent spec, AgentConfig, scene), or the exit status after a one-line error."""
    from ..agent import AgentNotAvailable, check_agent_name
    from ..config import ConfigError
    from ..world.meshes import MeshLoadError
    from ..world.scene import SceneError, check_meshes, find_scene, load_scene

    try:
        spec = check_agent_name(args.agent)
        config = _agent_config(args)
    except (AgentNotAvailable, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        scene = load_scene(find_scene(args.scene))
        problems = check_meshes(scene)
        if problems:
            raise SceneError(problems)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return spec, config, scene


def _run(args, overview: bool, record_path: Path | None = None,
         save_belief: Path | None = None) -> int:
    """One episode of args.agent on args.scene (the `demo` and `run` commands)."""
    from ..completion.infer import WeightsMissing, WeightsUnreadable
    from ..experiments.episode import run_sim_episode
    from ..world.meshes import MeshLoadError
    from ..world.scene import SceneError

    checked = _checked_inputs(args)
    if isinstance(checked, int):
        return checked
    spec, config, scene = checked
    agent, seed, out = args.agent, args.seed, args.out
    truth = " (a reference: uses the simulator's truth)" if spec.uses_simulator_truth else ""
    print(f"scene {scene.name} ({len(scene.objects)} objects + target, move limit "
          f"{scene.max_actions}), robot {scene.robot.model}, agent {agent}{truth}, segmenter "
          f"{config.segmenter}, seed {seed}")
    try:
        extras = _Extras(overview, record_path, save_belief,
                         scene.robot.build() if record_path is not None else None)
    except ImportError as exc:  # viz.recording.MissingExtra: --record without rerun
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        record = run_sim_episode(scene, agent, seed, out, config, args.renderer,
                                 args.depth_noise,
                                 on_step=lambda s: print(_format_step(s), flush=True),
                                 on_decision=extras.keep)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (WeightsMissing, WeightsUnreadable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        extras.close()
    result = "SUCCESS" if record["success"] else f"FAILURE ({record['failure']})"
    print(f"result: {result} after {record['actions']} actions "
          f"(wall {record['wall_time_s']:.1f} s, simulated {record['sim_time_s']:.1f} s)")
    print(f"wrote {out / 'episode.json'}")
    extras.write(record, scene, agent, seed, out)
    return 0


def cmd_view(path: Path, summary: bool) -> int:
    """Open a recording in the rerun viewer, or (--summary) print what it holds."""
    from ..viz.recording import ENTITIES, MissingExtra, recording_steps, truncation

    if not path.is_file():
        print(f"error: {path}: no such recording", file=sys.stderr)
        return 1
    try:
        steps = recording_steps(path)
    except MissingExtra as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # rerun's reader: not an .rrd, or damaged
        print(f"error: {path}: not a readable rerun recording ({exc})", file=sys.stderr)
        return 1
    problem = truncation(steps)
    if summary:
        count = max((len(v) for k, v in steps.items() if k in ENTITIES), default=0)
        print(f"{path}: {count} steps, {len(steps)} entities")
        for entity, at in steps.items():
            print(f"  {entity}: {len(at)} steps")
        if problem:
            print(f"error: {path}: {problem}", file=sys.stderr)
            return 1
        return 0
    if problem:
        print(f"warning: {path}: {problem}", file=sys.stderr)
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        print(f"error: no display for the rerun viewer (DISPLAY is not set); `cluttersearch "
              f"view {path} --summary` prints what the recording holds, and `rerun {path}` "
              "opens it on a machine with a screen", file=sys.stderr)
        return 1
    import subprocess

    try:
        return subprocess.call([sys.executable, "-m", "rerun", str(path)])
    except OSError as exc:
        print(f"error: could not start the rerun viewer ({exc}); `rerun {path}` opens it "
              "where a display is available", file=sys.stderr)
        return 1
