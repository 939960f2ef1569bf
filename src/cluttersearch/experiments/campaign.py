"""A campaign: a grid of episodes (agents x scenes x seeds) with a summary table, resumable.

Each episode is written to OUT/AGENT/SCENE/seedN/episode.json by `run_sim_episode`. An
episode whose file is finished (it has `wall_time_s`) and whose record holds the same agent
description (`agent.describe`: the agent, its segmenter, the pick-and-place variant, and for
completion the weights' SHA-256 and threshold) is not run again, so an interrupted campaign
continues where it stopped and no result already written is lost. Episodes run in `workers`
separate processes (spawned, so each has its own MuJoCo and numba state); the same seed gives
the same episode either way.
The summary (`summary.json`, `summary.md`) lists, per agent and scene, the successes, the mean
actions over successes, and every seed's actions or failure reason. An episode that raises
(a bug, a broken mesh) is logged and counted as a failure "crashed: ..." and the campaign goes
on; its file stays unfinished, so the next run tries it again.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .records import InvalidRecord, dumps, read_record, set_aside

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeJob:
    agent: str
    scene: str  # file or built-in name
    scene_name: str
    seed: int
    out_dir: Path
    config: Any  # agent.AgentConfig
    expected: dict[str, Any]  # agent.describe(...) of this job: what a reusable record holds
    physics: str = "sleep"  # world.sim.PHYSICS


WORKER_THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "NUMBA_NUM_THREADS", "LP_NUM_THREADS")
"""Thread pools a worker would otherwise size to the machine's cores: OpenMP, OpenBLAS, MKL,
numba's parallel kernels and Mesa's llvmpipe renderer (EGL/OSMesa software rendering)."""


@contextlib.contextmanager
def one_thread_per_worker():
    """While the pool's workers start: each of WORKER_THREADS set to 1 unless the user set it,
    so that W workers on W cores run W threads, not W times the cores (which made them wait
    on each other). Restores the environment after."""
    before = {name: os.environ.get(name) for name in WORKER_THREADS}
    for name in WORKER_THREADS:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


ADDED_KEYS: dict[str, Any] = {"sensed_prisms": False, "rays": "per-point", "physics": "awake",
                              "push_directions": "uniform", "sweep_weight": 0.0,
                              "spare_target": False, "target_hue_range": [58.0, 95.0],
                              "stall_guard": False, "finger_clearance": False,
                              "arm_clearance": False, "safe_return": False,
                              "push_unreachable_target": False, "avoid_futile_slides": False,
                              "avoid_futile_pushes": False, "push_side": "drawn",
                              "push_side_min_swept": 0, "push_reveal_margin": None,
                              "sweep_completed": False, "seen_grasps": False,
                              "near_push_start": False, "push_turn_deg": 0.0, "target_room": 0.0,
                              "free_speed_fraction": 0.5, "information_share": 0.0,
                              "render_samples": 4, "noslip_iterations": 3,
                              "first_settle": "awake",
                              "memory": {"remember_target": True, "release_seen": False,
                                         "objects_from_frame": False}}
"""Description keys (and keys inside a described dict) added after records were written: a
record without one was made with this value (so that older campaigns stay reusable)."""


CONFIG_ADDED: dict[str, Any] = {"planner.target_clearance": "every",
                                "planner.shorten_pushes": False,
                                "planner.start_clearance": "every",
                                "completion_obstacle_threshold": None,
                                "completion_max_depth": None,
                                "completed_shadow_patience": None,
                                "execution.free_speed_fraction": 0.5,
                                "execution.stall_checks": "waypoint",
                                "execution.fast_segments": "free",
                                "planner.clear_margin": None,
                                "simulation.render_samples": 4,
                                "simulation.noslip_iterations": 3,
                                "simulation.first_settle": "awake",
                                "avoid_futile_pushes": False,
                                "planner.push_side": "drawn",
                                "planner.push_side_min_swept": 0,
                                "planner.push_reveal_margin": None,
                                "planner.sweep_completed": False,
                                "planner.seen_grasps": False,
                                "planner.open_hand_paths": False,
                                "planner.finger_blockers": False,
                                "planner.closed_hand_paths": False,
                                "planner.blockers_first": False}
"""Settings (dotted keys of the resolved config tree) added after records with a `config`
were written: a record whose tree lacks one was made with this value."""


BEHAVIOUR_CHANGED: dict[str, tuple[str, Any]] = {"seen_grasps": ("0.17.0", True)}
"""Described keys whose meaning changed at a version, with the value it changed for: a record
written before that version with that value was made by another form of the setting and is
not reused (0.17.0: seen_grasps keeps only the sensed-part grasps across the camera's view)."""


def _version(text: Any) -> tuple[int, ...]:
    """'0.16.0' -> (0, 16, 0); anything unreadable -> (0,)."""
    try:
        return tuple(int(part) for part in str(text).split(".")[:3])
    except ValueError:
        return (0,)


def _table(tree: dict[str, Any], key: str, create: bool) -> tuple[dict[str, Any] | None, str]:
    """The table of a config tree that holds the dotted `key` (its missing parents made when
    `create`; None when a parent is missing or not a table) and the key's last name."""
    *parents, name = key.split(".")
    node: Any = tree
    for part in parents:
        node = (node.setdefault(part, {}) if create else node.get(part)) if isinstance(
            node, dict) else None
    return (node if isinstance(node, dict) else None), name


def _with_added(tree: Any) -> Any:
    """A recorded config tree with its renamed keys under their new names (config.RENAMED)
    and every CONFIG_ADDED key it lacks filled in."""
    if not isinstance(tree, dict):
        return tree
    from ..config import RENAMED

    out = copy.deepcopy(tree)
    for old, new in RENAMED.items():
        table, name = _table(out, old, create=False)
        if table is not None and name in table:
            table[new.split(".")[-1]] = table.pop(name)
    for key, value in CONFIG_ADDED.items():
        table, name = _table(out, key, create=True)
        if table is not None:
            table.setdefault(name, value)
    return out


def _recorded(record: dict[str, Any], key: str) -> Any:
    if key == "config":
        return _with_added(record.get(key))
    default = ADDED_KEYS.get(key)
    if isinstance(default, dict):  # keys added inside a described dict
        value = record.get(key)
        return {**default, **value} if isinstance(value, dict) else value
    return record.get(key, default)


def _without_network(tree: Any) -> Any:
    """A config tree without `completion_model`: what an agent that does not complete with
    the network is compared on (its episodes do not depend on which network is named)."""
    if not isinstance(tree, dict):
        return tree
    return {k: v for k, v in tree.items() if k != "completion_model"}


def episode_path(out_root: Path, agent: str, scene_name: str, seed: int) -> Path:
    return Path(out_root) / agent / scene_name / f"seed{seed}" / "episode.json"


def _finished(path: Path, job: EpisodeJob, progress=print) -> dict[str, Any] | None:
    """The stored record when it is complete, valid and made by the same configuration; an
    invalid one is moved aside (records.set_aside), said so, and run again."""
    if not path.exists():
        return None
    try:
        record = read_record(path)
    except InvalidRecord as exc:
        aside = set_aside(path) if path.is_file() else None
        progress(f"invalid record, not counted{f' (moved to {aside.name})' if aside else ''}, "
                 f"run again: {exc}")
        return None
    if record is None or record.get("seed") != job.seed or record.get("agent") != job.agent:
        return None
    for key, value in job.expected.items():
        if key == "scene_sha256" and key not in record:
            continue  # written before scene hashes were recorded: reused on trust (counted)
        if key == "config" and key not in record:
            continue  # written before 0.7.0: compared on the described keys above it
        if key == "completion_model":
            continue  # a model is the same model wherever its file lies: compared by
            # completion_model_sha256 (records before 0.7.0 name it by its path)
        recorded = _recorded(record, key)
        if key == "config" and "completion_model" not in job.expected:
            recorded, value = _without_network(recorded), _without_network(value)
        if recorded != value:
            return None  # another scene file, agent, segmenter, variant, or weights
    for key, (since, value) in BEHAVIOUR_CHANGED.items():
        if _recorded(record, key) == value and _version(record.get("version")) < _version(since):
            return None  # the setting's earlier form
    return record


BACKENDS = ("local", "ray")


def _run_on_ray(jobs: list[EpisodeJob], workers: int, address: str | None, crashed):
    """Yield (job, record) as each Ray task finishes: a task that raises gives `crashed`, one
    whose worker or node died gives None (not the episode's fault, and not counted)."""
    import os

    try:
        import ray
    except ImportError as exc:
        raise ImportError("--backend ray needs Ray: pip install 'cluttersearch[distributed]'"
                          ) from exc
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no telemetry, nothing online
    started_here = not ray.is_initialized()
    if started_here:
        env = {k: os.environ[k] for k in ("MUJOCO_GL", "CLUTTERSEARCH_CACHE") if k in os.environ}
        ray.init(address=address, num_cpus=None if address else max(1, workers),
                 include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": env} if env else None)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_job)
        refs = {task.remote(job): job for job in jobs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            job = refs[done[0]]
            try:
                yield job, ray.get(done[0])
            except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError):
                yield job, None
            except Exception as exc:  # the episode raised
                yield job, crashed(job, exc)
    finally:
        if started_here:
            ray.shutdown()


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


class Progress:
    """Episodes done of the total, successes so far, and the time left, estimated from the
    campaign's wall time per finished episode so far (parallel workers included)."""

    def __init__(self, total: int, clock=time.monotonic):
        self.total, self.clock = total, clock
        self.started = clock()
        self.done = self.successes = 0

    def add(self, record: dict[str, Any]) -> str:
        self.done += 1
        self.successes += bool(record["success"])
        elapsed = self.clock() - self.started
        left = elapsed / self.done * (self.total - self.done)
        return (f"{self.done}/{self.total} done, {self.successes} successes, "
                f"about {_duration(left)} left")


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"
    if seconds >= 60:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds} s"


def run_job(job: EpisodeJob) -> dict[str, Any]:
    """Run one episode (in a worker process) and return its public record."""
    from ..world.scene import find_scene, load_scene
    from .episode import public, run_sim_episode

    scene = load_scene(find_scene(job.scene))
    return public(run_sim_episode(scene, job.agent, job.seed, job.out_dir, job.config,
                                  physics=job.physics))


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per agent, per scene: n, successes, mean actions over successes, per-seed results."""
    table: dict[str, dict[str, Any]] = {}
    for r in sorted(records, key=lambda r: (r["agent"], r["scene"], r["seed"])):
        cell = table.setdefault(r["agent"], {}).setdefault(
            r["scene"], {"n": 0, "successes": 0, "actions": [], "seeds": {}})
        cell["n"] += 1
        if r["success"]:
            cell["successes"] += 1
            cell["actions"].append(r["actions"])
            cell["seeds"][str(r["seed"])] = r["actions"]
        else:
            cell["seeds"][str(r["seed"])] = f"F ({r['failure']})"
    for scenes in table.values():
        for cell in scenes.values():
            acts = cell.pop("actions")
            cell["mean_actions"] = round(sum(acts) / len(acts), 2) if acts else None
    return table


def markdown(summary: dict[str, Any]) -> str:
    """The summary as a Markdown table: scene rows, agent columns."""
    agents = sorted(summary)
    scenes = sorted({s for a in agents for s in summary[a]})
    lines = ["| scene | " + " | ".join(agents) + " |", "|---" * (len(agents) + 1) + "|"]
    for scene in scenes:
        cells = []
        for agent in agents:
            cell = summary[agent].get(scene)
            if cell is None:
                cells.append("")
                continue
            per_seed = ", ".join(str(v) if isinstance(v, int) else "F"
                                 for _, v in sorted(cell["seeds"].items(),
                                                    key=lambda kv: int(kv[0])))
            mean = f"{cell['mean_actions']:.1f}" if cell["mean_actions"] is not None else "-"
            cells.append(f"{cell['successes']}/{cell['n']}, {mean} ({per_seed})")
        lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _full_records(records: list[dict[str, Any]], agent: str) -> list[dict[str, Any]]:
    """The agent's records with their steps (a crashed episode has none)."""
    return [r for r in records if r.get("agent") == agent and "steps" in r]


def mechanisms_markdown(mechanisms: dict[str, dict[str, Any]]) -> str:
    """Target Picks per agent (simulator truth, evaluation only), as Markdown lines."""
    lines = ["", "Target Picks (evaluation only, from the simulator's truth): lifted / all, "
             "and those aimed at another object:", ""]
    for agent, m in mechanisms.items():
        lines.append(f"- {agent}: {m['target_picks_lifted']} / {m['target_picks']} lifted, "
                     f"{m['target_picks_aimed_at_another_object']} aimed at another object")
    lines += ["", "Pushes repeated (the third or later Push in a row of one object, from the "
              "agent's own object ids): steps, and episodes with any:", ""]
    for agent, m in mechanisms.items():
        lines.append(f"- {agent}: {m['repeated_pushes']} steps in "
                     f"{m['episodes_with_repeated_pushes']} episodes")
    return "\n".join(lines) + "\n"


class CampaignError(ValueError):
    """A campaign that cannot be run as asked (duplicate agents, seeds or scenes)."""


def check_distinct(values: list, what: str) -> None:
    """Each value once: the same agent or seed twice would count its episodes twice."""
    twice = sorted({str(v) for v in values if values.count(v) > 1})
    if twice:
        raise CampaignError(f"{what} given more than once: {', '.join(twice)}")


def check_scene_names(refs: list[str], scenes: list) -> None:
    """Each scene file once, and no two files of one name: a scene's episodes are written in
    OUT/AGENT/NAME, so two files of one name would share (and overwrite) their folders."""
    by_name: dict[str, tuple[str, Any]] = {}
    for ref, scene in zip(refs, scenes, strict=True):
        where = scene.path.resolve() if scene.path else None
        if scene.name in by_name:
            other_ref, other_where = by_name[scene.name]
            if other_where == where:
                raise CampaignError(f"scene {scene.name!r} given more than once ({other_ref!r} "
                                    f"and {ref!r})")
            raise CampaignError(f"scenes {other_ref!r} and {ref!r} are both named "
                                f"{scene.name!r}: their episodes would share one folder "
                                "(rename one: its `name` key)")
        by_name[scene.name] = (ref, where)


def run_campaign(agents: list[str], scenes: list[str], seeds: list[int], out_root: Path,
                 agent_config=None, workers: int = 1, progress=print, backend: str = "local",
                 address: str | None = None, physics: str = "sleep") -> dict[str, Any]:
    """Run (or reuse) every episode of the grid; write and return the summary.
    agent_config: the `agent.AgentConfig` every agent runs with (None: the defaults); the
    records' descriptions and the reuse check follow it. backend: "local" (a process pool of
    `workers`) or "ray" (every episode a Ray task; `address` joins a running Ray cluster,
    else Ray starts here with `workers` CPUs). physics: world.sim.PHYSICS."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: expected one of {BACKENDS}")
    from ..agent import AgentConfig

    out_root = Path(out_root)
    config = agent_config or AgentConfig()
    jobs, records = _jobs(agents, scenes, seeds, out_root, config, physics, progress)
    progress(f"{len(records)} episodes already done, {len(jobs)} to run")
    unhashed = sum("scene_sha256" not in record for record in records)
    if unhashed:
        progress(f"{unhashed} of the reused records predate scene hashes: they are trusted to "
                 "come from today's scene files (delete them to run them again)")
    tally = Progress(len(jobs))

    def report(record):
        result = "success" if record["success"] else f"failure ({record['failure']})"
        progress(f"{record['agent']} {record['scene']} seed {record['seed']}: {result} after "
                 f"{record['actions']} actions, {record['wall_time_s']:.0f} s "
                 f"[{tally.add(record)}]")

    ran, unfinished = _execute(jobs, backend, workers, address, report)
    records += ran
    if unfinished:
        progress(f"{len(unfinished)} episodes did not finish (a worker died); they are not "
                 "counted: run the same command again to finish them")
    return _write_summary(out_root, records, agents, seeds, config, physics)


def _jobs(agents: list[str], scenes: list[str], seeds: list[int], out_root: Path, config,
          physics: str, progress) -> tuple[list[EpisodeJob], list[dict[str, Any]]]:
    """The grid's episodes still to run, and the finished records reused; every check (agents,
    weights, seeds, scene files and names) before any episode runs."""
    from ..agent import check_agent_name, describe
    from ..digest import file_sha256
    from ..world.playable import scene_detector
    from ..world.scene import find_scene, load_scene

    specs = [check_agent_name(agent) for agent in agents]
    if any(spec.completion == "network" for spec in specs):  # a bad weights file fails here
        from ..completion.infer import OnnxCompleter

        OnnxCompleter(config.completion_model)
    expected = {spec.name: describe(spec, config) for spec in specs}
    check_distinct(agents, "agent")
    check_distinct(seeds, "seed")
    loaded = [load_scene(find_scene(ref)) for ref in scenes]  # fails early on a bad scene
    check_scene_names(scenes, loaded)
    jobs, records = [], []
    for scene_ref, scene in zip(scenes, loaded, strict=True):
        scene_sha = file_sha256(scene.path) if scene.path else None
        hue = [float(v) for v in scene_detector(scene, config.detector).hue_range]
        for agent in agents:
            for seed in seeds:
                path = episode_path(out_root, agent, scene.name, seed)
                job = EpisodeJob(agent, scene_ref, scene.name, seed, path.parent, config,
                                 {**expected[agent], "scene_sha256": scene_sha,
                                  "physics": physics, "stall_guard": True,
                                  "free_speed_fraction":
                                      config.execution.free_speed_fraction,
                                  "target_hue_range": hue}, physics)
                done = _finished(path, job, progress)
                if done is not None:
                    records.append(done)
                else:
                    jobs.append(job)
    return jobs, records


def _crashed(job: EpisodeJob, exc: BaseException) -> dict[str, Any]:
    """An episode that raised: counted as a failure, and run again next time."""
    log.exception("%s %s seed %d raised", job.agent, job.scene_name, job.seed)
    return {"agent": job.agent, "scene": job.scene_name, "seed": job.seed,
            "success": False, "actions": 0, "wall_time_s": 0.0,
            "failure": f"crashed: {type(exc).__name__}: {exc}"}


def _execute(jobs: list[EpisodeJob], backend: str, workers: int, address: str | None,
             report) -> tuple[list[dict[str, Any]], list[EpisodeJob]]:
    """Run the jobs on the backend, reporting each record as it comes; returns the records
    and the jobs whose worker died (not counted)."""
    records: list[dict[str, Any]] = []
    unfinished: list[EpisodeJob] = []
    if backend == "ray":
        for job, record in _run_on_ray(jobs, workers, address, _crashed):
            if record is None:
                unfinished.append(job)
                continue
            records.append(record)
            report(record)
    elif workers <= 1:
        for job in jobs:
            try:
                records.append(run_job(job))
            except Exception as exc:  # one broken episode must not end the campaign
                records.append(_crashed(job, exc))
            report(records[-1])
    else:
        context = multiprocessing.get_context("spawn")
        with one_thread_per_worker(), ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = {pool.submit(run_job, job): job for job in jobs}
            for future in as_completed(futures):
                try:
                    records.append(future.result())
                except BrokenProcessPool:  # a worker died (killed): not the episode's fault
                    unfinished.append(futures[future])
                    continue
                except Exception as exc:
                    records.append(_crashed(futures[future], exc))
                report(records[-1])
    return records, unfinished


def _write_summary(out_root: Path, records: list[dict[str, Any]], agents: list[str],
                   seeds: list[int], config, physics: str) -> dict[str, Any]:
    """OUT/summary.json and OUT/summary.md (with the mechanism counters); returns the
    summary."""
    from .mechanisms import summarize_mechanisms

    summary = summarize(records)
    mechanisms = {agent: summarize_mechanisms(_full_records(records, agent))
                  for agent in dict.fromkeys(agents)}
    out_root.mkdir(parents=True, exist_ok=True)
    _write_atomic(out_root / "summary.json", dumps(
        {"segmenter": config.segmenter, "seeds": seeds,
         "completion_model": config.completion_model,
         "completion_threshold": config.completion_threshold,
         "pick_place_non_targets": config.planner.pick_place_non_targets,
         "physics": physics, "summary": summary,
         "mechanisms (evaluation only, simulator truth)": mechanisms}, indent=1))
    _write_atomic(out_root / "summary.md", markdown(summary) + mechanisms_markdown(mechanisms))
    return summary
