"""`cluttersearch reproduce [--quick]`: every campaign and evaluation behind the published
figures, run or read back, and one page of results.

Into OUT (default runs/reproduce, or runs/reproduce-quick):
- `paper/`: the paper's experiment (`paper.run_paper_experiment`): table 1, figure 7, H3-H6;
- `benchmark/`: the named random-scene benchmark (`benchmark.run_benchmark`);
- `segmentation.json`: scenecut against the simulator's ground truth (`segment_eval`);
- `data/scenes-RAYS.npz` and `completion.json`: the shipped completion networks and the two
  learning-free baselines on the agent's own first-frame inputs in the built-in scenes (made
  again when the belief's default ray mode, RAYS, is not the one recorded);
and the results page (docs/results.md for the full run, OUT/results.md for --quick) with its
PNG figures beside it. The per-stage timing table (the paper's section 5.4) is computed from
the paper experiment's episode records. Everything finished is read back, not rerun (the
campaigns are resumable; an evaluation's JSON, once written, is reused): delete a part to
measure it again. `--quick` runs a small version of each part in minutes; its figures are
too few to conclude anything from and the page says so.
"""

from __future__ import annotations

import json
import shutil
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__


@dataclass(frozen=True)
class ReproducePlan:
    paper_seeds: int
    paper_agents: tuple[str, ...]
    paper_scenes: tuple[str, ...]
    benchmark: str
    benchmark_agents: tuple[str, ...]
    segmentation_seeds: int
    segmentation_random: int
    completion_scenes: tuple[str, ...]
    completion_seeds: int
    segmentation_scenes: tuple[str, ...] | None = None  # None: every built-in scene


def plans() -> dict[str, ReproducePlan]:
    from .paper import AGENTS, SCENES

    return {
        "full": ReproducePlan(30, tuple(AGENTS), tuple(SCENES), "random-v1", tuple(AGENTS),
                              3, 20,
                              ("A", "B", "D1", "D2", "D3"), 5),
        "quick": ReproducePlan(1, ("baseline", "full"), ("A", "C1", "D1"), "random-v1-quick",
                               ("baseline", "full"), 1, 0, ("A", "D1"), 1),
    }


# the paper's section 5.4: seconds per action, its real robot
PAPER_TIMING = {"preprocessing": 4.34, "segmentation": 7.30, "shape completion": 1.67,
                "memory": 0.0, "action selection": 7.32, "execution": 34.98}
STAGES = {  # paper stage -> the episode record's timing_s keys
    "preprocessing": ("observe", "map", "track"),
    "segmentation": ("segment", "target"),
    "shape completion": ("complete",),
    "memory": ("memory",),
    "action selection": ("shadows", "plan"),
    "execution": ("execute",),
}


def stage_timing(paper_root: Path, agents) -> dict[str, dict[str, float]]:
    """agent -> paper stage -> mean seconds per action over every step of its episodes
    (unreadable files left out)."""
    out = {}
    for agent in agents:
        steps = []
        for path in sorted((Path(paper_root) / agent).glob("*/seed*/episode.json")):
            try:  # finished or not, every executed step's timing counts
                record = json.loads(path.read_bytes())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                continue
            record_steps = record.get("steps") if isinstance(record, dict) else None
            if isinstance(record_steps, list):
                steps += [s["timing_s"] for s in record_steps
                          if isinstance(s, dict) and isinstance(s.get("timing_s"), dict)]
        if not steps:
            continue
        out[agent] = {stage: statistics.fmean(sum(s.get(k, 0.0) for k in keys) for s in steps)
                      for stage, keys in STAGES.items()}
        out[agent]["steps"] = len(steps)
    return out


def timing_markdown(timing: dict[str, dict[str, float]]) -> str:
    stages = list(STAGES)
    lines = ["| agent | steps | " + " | ".join(stages) + " |",
             "|---|---|" + "---|" * len(stages)]
    for agent, row in timing.items():
        lines.append(f"| {agent} | {row['steps']} | " + " | ".join(
            f"{row[s]:.2f}" for s in stages) + " |")
    lines.append("| paper (real robot) | | " + " | ".join(
        f"{PAPER_TIMING[s]:.2f}" for s in stages) + " |")
    return "\n".join(lines)


def _cached(path: Path, make, expect: dict[str, Any] | None = None) -> Any:
    """The JSON at path when it holds every key of `expect` with its value (an evaluation made
    with another configuration is made again), else make() written there."""
    if path.exists():
        value = json.loads(path.read_text())
        if all(value.get(k) == v for k, v in (expect or {}).items()):
            return value
    value = make()
    from .campaign import _write_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(path, json.dumps(value, indent=1))
    return value


def segmentation(plan: ReproducePlan, out: Path, progress) -> dict[str, Any]:
    from ..world.scene import builtin_scene_dir, find_scene, load_scene
    from .segment_eval import evaluate, summary_table

    def make():
        paths = ([find_scene(s) for s in plan.segmentation_scenes] if plan.segmentation_scenes
                 else sorted(builtin_scene_dir().glob("*.toml")))
        scenes = [load_scene(p) for p in paths]
        result = evaluate(scenes, plan.segmentation_seeds, plan.segmentation_random,
                          progress=None)
        return {**result.as_dict(), "table": summary_table(result)}

    progress("segmentation evaluation")
    return _cached(out / "segmentation.json", make)


def completion(plan: ReproducePlan, out: Path, progress) -> dict[str, Any]:
    from ..agent import AgentConfig
    from ..completion import WEIGHTS_DIR
    from ..training.data import save_dataset
    from ..training.evaluate import evaluate_sets
    from ..training.scenes import scene_dataset
    from ..world.scene import find_scene

    rays = AgentConfig().sensor.rays  # scene_dataset's belief: the inputs depend on its free space
    data_path = out / "data" / f"scenes-{rays}.npz"

    def make():
        if not data_path.exists():
            progress(f"completion inputs of {', '.join(plan.completion_scenes)}")
            data = scene_dataset([find_scene(s) for s in plan.completion_scenes],
                                 plan.completion_seeds, progress=None)
            save_dataset(data_path, data)
        models = {p.stem.split("_")[0]: str(p)
                  for p in sorted(WEIGHTS_DIR.glob("*.onnx"))}
        result = evaluate_sets(models, {"scenes": str(data_path)})
        return {"summary": result["summary"], "t_tests": result["t_tests"],
                "threshold": result["threshold"], "examples": len(result["rows"]),
                "models": {k: Path(v).name for k, v in models.items()}, "rays": rays}

    progress("completion evaluation")
    return _cached(out / "completion.json", make, {"rays": rays})


def completion_markdown(result: dict[str, Any]) -> str:
    lines = ["| method | Chamfer mean, m^2 | Chamfer median, m^2 | IoU |", "|---|---|---|---|"]
    names = {"visible": "visible voxels only", "prism": "convex prism",
             **{k: f"({k}) {v}" for k, v in result["models"].items()}}
    for method, s in result["summary"]["scenes"].items():
        lines.append(f"| {names.get(method, method)} | {s['chamfer_mean']:.2e} | "
                     f"{s['chamfer_median']:.2e} | {s['iou_mean']:.3f} |")
    return "\n".join(lines)


def benchmark_figure(report: dict[str, Any], path: Path) -> Path:
    """Mean actions (95 % interval) and success rate per agent, sparse and dense."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    agents = list(report["summary"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for offset, group in ((-0.2, "sparse"), (0.2, "dense")):
        cells = [report["summary"][a][group] for a in agents]
        x = np.arange(len(agents)) + offset
        means = [c["mean_actions"] if c["mean_actions"] is not None else np.nan for c in cells]
        err = [[m - (c["actions_low"] if c["actions_low"] is not None else m) for m, c in
                zip(means, cells, strict=True)],
               [(c["actions_high"] if c["actions_high"] is not None else m) - m for m, c in
                zip(means, cells, strict=True)]]
        axes[0].bar(x, means, 0.38, yerr=err, capsize=3, label=group)
        rates = [c["success_rate"] or 0.0 for c in cells]
        rerr = [[r - c["success_low"] for r, c in zip(rates, cells, strict=True)],
                [c["success_high"] - r for r, c in zip(rates, cells, strict=True)]]
        axes[1].bar(x, rates, 0.38, yerr=rerr, capsize=3, label=group)
    for ax, label in ((axes[0], "mean actions (successes), 95 % CI"),
                      (axes[1], "success rate, 95 % CI")):
        ax.set_xticks(range(len(agents)), agents)
        ax.set_ylabel(label)
        ax.legend()
    fig.suptitle(f"benchmark {report['benchmark']} ({report['scenes']} scenes)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _benchmark_scope(plan: ReproducePlan, out: Path,
                     benchmark_agents: tuple[str, ...] | None) -> str:
    """The benchmark section's first line: the agents run, and those of the plan left out."""
    ran = tuple(benchmark_agents or plan.benchmark_agents)
    left = [a for a in plan.benchmark_agents if a not in ran]
    return (f"Agents {', '.join(ran)} (`{out}/benchmark`)."
            + (f" Not run here: {', '.join(left)}, which the plan also names "
               f"(`cluttersearch benchmark --name {plan.benchmark} --agents "
               f"{' '.join(left)} --out {out}/benchmark` adds them)." if left else ""))


def write_results(path: Path, plan_name: str, plan: ReproducePlan, out: Path,
                  paper_report: dict, bench: dict, timing: dict, seg: dict, comp: dict,
                  command: str, benchmark_agents: tuple[str, ...] | None = None) -> Path:
    from .benchmark import report_markdown
    from .paper import table1_markdown

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure7 = path.parent / f"results-{plan_name}-figure7.png"
    shutil.copyfile(out / "paper" / "figure7.png", figure7)
    bench_png = benchmark_figure(bench, path.parent / f"results-{plan_name}-benchmark.png")
    quick = ("\n**This is the quick version** (`--quick`): a few episodes of each part, "
             "to check that everything runs; its figures are too few to conclude from.\n"
             if plan_name == "quick" else "")
    hypotheses = (out / "paper" / "hypotheses.md").read_text()
    paired = (out / "paper" / "paired.md").read_text()
    seg_scenes = ", ".join(plan.segmentation_scenes or ("the built-in scenes",))
    bench_scope = _benchmark_scope(plan, out, benchmark_agents)
    text = f"""# Results

Written by `{command}` (cluttersearch {__version__}, {time.strftime('%Y-%m-%d')}); every
figure below comes from the runs in `{out}`, which the same command reads back.
{quick}
## The paper's experiment (table 1)

Agents {', '.join(plan.paper_agents)} on scenes {', '.join(plan.paper_scenes)}, trial seeds
0-{plan.paper_seeds - 1} (`{out}/paper`).

{table1_markdown(paper_report['table'], plan.paper_scenes)}

![actions per episode]({figure7.name})

## Paired tests (pre-registered)

The tests [preregistration.md](preregistration.md) wrote down before the campaign ran
(`{out}/paper/paired.md`). Why each missed goal is missed, read from the episodes:
[decision-layer.md](decision-layer.md).

{paired}
## Hypotheses 3-6

{hypotheses}

## Random-scene benchmark

{bench_scope}

{report_markdown(bench).split(chr(10), 2)[2]}
![benchmark]({bench_png.name})

## Time per action, by stage (the paper's section 5.4)

Mean seconds per action over every step of the paper experiment's episodes, on the machine
that ran them ("preprocessing": rendering the frame, casting it into the voxel grid, object
identity; "action selection": shadows and planning; "execution": simulating the motion, not
the robot's time). The paper's figures are its real robot's.

{timing_markdown(timing)}

## Segmentation (scenecut against the simulator's ground truth)

First frames of {seg_scenes} (jitter seeds 0-{plan.segmentation_seeds - 1}) and of
{plan.segmentation_random} random scenes.

{seg['table']}

## Shape completion in the agent's own inputs

The first frames of {', '.join(plan.completion_scenes)} (jitter seeds
0-{plan.completion_seeds - 1}), segmented and mapped as in an episode (rays
{comp.get('rays', 'per-voxel')}), against each object's
true shape ({comp['examples']} objects; threshold {comp['threshold']}; the shipped weights).

{completion_markdown(comp)}
"""
    path.write_text(text)
    return path


def reproduce(quick: bool, out: Path | None = None, results: Path | None = None,
              workers: int = 1, progress=print,
              benchmark_agents: tuple[str, ...] | None = None) -> Path:
    """Run or read back every part of the plan and write the results page; returns its path.
    benchmark_agents: run the benchmark with these agents only (default: the plan's); the
    page names the plan's agents left out."""
    from .benchmark import run_benchmark
    from .paper import run_paper_experiment

    name = "quick" if quick else "full"
    plan = plans()[name]
    out = Path(out or ("runs/reproduce-quick" if quick else "runs/reproduce"))
    results = Path(results or (out / "results.md" if quick else "docs/results.md"))
    progress(f"paper experiment -> {out / 'paper'}")
    paper_report = run_paper_experiment(out / "paper", plan.paper_seeds, workers,
                                        plan.paper_agents, plan.paper_scenes)
    progress(f"benchmark {plan.benchmark} -> {out / 'benchmark'}")
    bench = run_benchmark(plan.benchmark, tuple(benchmark_agents or plan.benchmark_agents),
                          out / "benchmark", workers, progress=progress)
    timing = stage_timing(out / "paper", plan.paper_agents)
    seg = segmentation(plan, out, progress)
    comp = completion(plan, out, progress)
    command = ("cluttersearch reproduce" + (" --quick" if quick else "")
               + (f" --benchmark-agents {' '.join(benchmark_agents)}" if benchmark_agents
                  else ""))
    return write_results(results, name, plan, out, paper_report, bench, timing, seg, comp,
                         command, benchmark_agents)
