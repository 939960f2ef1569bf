"""Named random-scene benchmarks: many generated scenes, every agent, honest statistics.

A benchmark is a fixed list of generated scenes (`world/generate.py`, from fixed seeds) and one
trial seed per scene. `run_benchmark` writes the scene files into OUT/scenes (an existing
file is reused, so the scenes are the benchmark's data and can be shared), runs every agent on
every scene through the campaign runner (resumable, local pool or Ray), and writes
OUT/benchmark.md and OUT/benchmark.json:

- per agent, per density and over all scenes: the success rate with its Wilson 95 % interval,
  and the mean actions over the successes with its t 95 % interval;
- paired comparisons between agents over the same scenes: the mean difference in actions on
  the scenes both retrieved the target in, with its 95 % interval and the paired t-test's
  two-sided p, and the successes one had and the other did not, with McNemar's exact p.

Benchmarks: `random-v2` (seeds 1000-1099 sparse, 2000-2099 dense, clutter colours kept out of
the target's colour band) and `random-v2-quick` (its first 5 of each); `lookalike-v1` (seeds
3000-3049 sparse, 4000-4049 dense, each with two objects in the target's colour band on
purpose: robustness to look-alikes); `random-v1` and `random-v1-quick`, the first version,
whose generator drew some clutter in the target's colours (its files stay reproducible).
"""

from __future__ import annotations

import logging
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BenchmarkSpec:
    name: str
    sparse_seeds: tuple[int, ...]
    dense_seeds: tuple[int, ...]
    trial_seed: int = 0
    palette: str = "v2"  # world.generate.PALETTES
    distractors: int = 0  # look-alike objects per scene

    @property
    def scene_names(self) -> list[str]:
        return ([f"sparse-{s:04d}" for s in self.sparse_seeds]
                + [f"dense-{s:04d}" for s in self.dense_seeds])


BENCHMARKS = {
    "random-v2": BenchmarkSpec("random-v2", tuple(range(1000, 1100)), tuple(range(2000, 2100))),
    "random-v2-quick": BenchmarkSpec("random-v2-quick", tuple(range(1000, 1005)),
                                     tuple(range(2000, 2005))),
    "lookalike-v1": BenchmarkSpec("lookalike-v1", tuple(range(3000, 3050)),
                                  tuple(range(4000, 4050)), distractors=2),
    "random-v1": BenchmarkSpec("random-v1", tuple(range(1000, 1100)), tuple(range(2000, 2100)),
                               palette="v1"),
    "random-v1-quick": BenchmarkSpec("random-v1-quick", tuple(range(1000, 1005)),
                                     tuple(range(2000, 2005)), palette="v1"),
}


def _generate(job: tuple[int, str, str, str, int]) -> str:
    from ..world.generate import generate_scene, write_scene

    seed, density, folder, palette, distractors = job
    return str(write_scene(generate_scene(seed, density, palette=palette,
                                          distractors=distractors), Path(folder)))


def prepare_scenes(spec: BenchmarkSpec, folder: Path, workers: int = 1, progress=print
                   ) -> list[Path]:
    """The benchmark's scene files in `folder`, generating the missing ones."""
    folder = Path(folder)
    wanted = [(s, "sparse") for s in spec.sparse_seeds] + [(s, "dense") for s in
                                                            spec.dense_seeds]
    paths = [folder / f"{density}-{seed:04d}.toml" for seed, density in wanted]
    missing = [(seed, density, str(folder), spec.palette, spec.distractors)
               for (seed, density), path in zip(wanted, paths, strict=True) if not path.exists()]
    if missing:
        progress(f"generating {len(missing)} of {len(paths)} scenes into {folder}")
        if workers > 1:
            import multiprocessing

            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")
                                     ) as pool:
                for done, path in enumerate(pool.map(_generate, missing), start=1):
                    progress(f"  [{done}/{len(missing)}] {path}")
        else:
            for done, job in enumerate(missing, start=1):
                progress(f"  [{done}/{len(missing)}] {_generate(job)}")
    return paths


# ----------------------------------------------------------------------------- statistics


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_interval(values: list[float]) -> tuple[float | None, float | None, float | None]:
    """(mean, low, high): the mean with its t 95 % interval (None where undefined)."""
    from scipy.stats import t

    n = len(values)
    if n == 0:
        return None, None, None
    mean = sum(values) / n
    if n < 2:
        return mean, None, None
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def paired_comparison(a: dict[str, dict], b: dict[str, dict]) -> dict[str, Any]:
    """Agent a against agent b over the scenes both ran (scene -> record): actions on the
    scenes both succeeded in (a - b: positive = a needs more), and McNemar's exact test of
    the successes."""
    from scipy.stats import binomtest, ttest_rel

    common = sorted(set(a) & set(b))
    both = [s for s in common if a[s]["success"] and b[s]["success"]]
    diffs = [a[s]["actions"] - b[s]["actions"] for s in both]
    mean, low, high = mean_interval(diffs)
    p_actions = None
    if len(diffs) >= 2 and len(set(diffs)) > 1:
        p_actions = float(ttest_rel([a[s]["actions"] for s in both],
                                    [b[s]["actions"] for s in both]).pvalue)
    only_a = sum(1 for s in common if a[s]["success"] and not b[s]["success"])
    only_b = sum(1 for s in common if b[s]["success"] and not a[s]["success"])
    p_success = (float(binomtest(only_a, only_a + only_b, 0.5).pvalue)
                 if only_a + only_b else None)
    return {"scenes": len(common), "both_succeeded": len(both), "mean_difference": mean,
            "difference_low": low, "difference_high": high, "p_actions": p_actions,
            "only_first_succeeded": only_a, "only_second_succeeded": only_b,
            "p_success": p_success}


def summarize_agent(records: list[dict]) -> dict[str, Any]:
    successes = sum(1 for r in records if r["success"])
    low, high = wilson_interval(successes, len(records))
    mean, mlow, mhigh = mean_interval([r["actions"] for r in records if r["success"]])
    return {"n": len(records), "successes": successes,
            "success_rate": successes / len(records) if records else None,
            "success_low": low, "success_high": high, "mean_actions": mean,
            "actions_low": mlow, "actions_high": mhigh}


def benchmark_report(spec: BenchmarkSpec, episodes: dict[str, dict[str, dict]]
                     ) -> dict[str, Any]:
    """episodes: agent -> scene name -> record. Per-agent summaries (all, sparse, dense)
    and paired comparisons of every agent against every other."""
    groups = {"all": lambda s: True, "sparse": lambda s: s.startswith("sparse-"),
              "dense": lambda s: s.startswith("dense-")}
    agents = list(episodes)
    summary = {agent: {g: summarize_agent([r for s, r in episodes[agent].items() if keep(s)])
                       for g, keep in groups.items()} for agent in agents}
    pairs = {f"{a} vs {b}": paired_comparison(episodes[a], episodes[b])
             for i, a in enumerate(agents) for b in agents[i + 1:]}
    expected = len(spec.scene_names)
    return {"benchmark": spec.name, "scenes": expected, "trial_seed": spec.trial_seed,
            "summary": summary, "paired": pairs,
            "complete": all(len(v) == expected for v in episodes.values())}


def _num(value, fmt: str = ".2f") -> str:
    return "n/a" if value is None else format(value, fmt)


def report_markdown(report: dict[str, Any]) -> str:
    lines = [f"# Benchmark {report['benchmark']}: {report['scenes']} generated scenes, trial "
             f"seed {report['trial_seed']}", ""]
    if not report["complete"]:
        lines += ["**Incomplete**: not every agent has finished every scene; the figures "
                  "cover the episodes finished so far.", ""]
    lines += ["Success rate with its Wilson 95 % interval; mean actions over the successes "
              "with its t 95 % interval.", "",
              "| agent | scenes | all: success | all: actions | sparse: success | sparse: "
              "actions | dense: success | dense: actions |", "|---|---|---|---|---|---|---|---|"]
    for agent, groups in report["summary"].items():
        cells = []
        for g in ("all", "sparse", "dense"):
            c = groups[g]
            if not c["n"]:
                cells += ["n/a", "n/a"]
                continue
            cells.append(f"{c['successes']}/{c['n']} = {c['success_rate']:.0%} "
                         f"[{c['success_low']:.0%}, {c['success_high']:.0%}]")
            cells.append(f"{_num(c['mean_actions'])} [{_num(c['actions_low'])}, "
                         f"{_num(c['actions_high'])}]")
        lines.append(f"| {agent} | {groups['all']['n']} | " + " | ".join(cells) + " |")
    lines += ["", "Paired over the same scenes: mean difference in actions (first - second; "
              "positive: the first needs more) on the scenes both succeeded in, its 95 % "
              "interval and the paired t-test's p; successes only one had, McNemar's exact p.",
              "", "| pair | both succeeded | actions: difference [95 %] | p | only first / "
              "only second succeeded | p |", "|---|---|---|---|---|---|"]
    for pair, c in report["paired"].items():
        lines.append(f"| {pair} | {c['both_succeeded']}/{c['scenes']} | "
                     f"{_num(c['mean_difference'], '+.2f')} [{_num(c['difference_low'], '+.2f')},"
                     f" {_num(c['difference_high'], '+.2f')}] | {_num(c['p_actions'], '.3g')} | "
                     f"{c['only_first_succeeded']} / {c['only_second_succeeded']} | "
                     f"{_num(c['p_success'], '.3g')} |")
    return "\n".join(lines) + "\n"


def load_benchmark_episodes(spec: BenchmarkSpec, episodes_root: Path, agents
                            ) -> dict[str, dict[str, dict]]:
    from .campaign import episode_path
    from .records import InvalidRecord, read_record

    out: dict[str, dict[str, dict]] = {}
    for agent in agents:
        out[agent] = {}
        for scene in spec.scene_names:
            path = episode_path(episodes_root, agent, scene, spec.trial_seed)
            if path.exists():
                try:
                    record = read_record(path)
                except InvalidRecord as exc:  # never counted; the campaign runs it again
                    log.warning("left out: %s", exc)
                    continue
                if record is not None:
                    out[agent][scene] = record
    return out


def write_benchmark_report(spec: BenchmarkSpec, out: Path, agents) -> dict[str, Any]:
    from .campaign import _write_atomic
    from .records import dumps

    report = benchmark_report(spec, load_benchmark_episodes(spec, Path(out) / "episodes",
                                                            agents))
    _write_atomic(Path(out) / "benchmark.json", dumps(report, indent=1))
    _write_atomic(Path(out) / "benchmark.md", report_markdown(report))
    return report


def run_benchmark(name: str, agents, out: Path, workers: int = 1, backend: str = "local",
                  address: str | None = None, progress=print, **campaign) -> dict[str, Any]:
    """Generate (or reuse) the scenes, run (or reuse) every episode, write the report."""
    if name not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {name!r} (known: {', '.join(BENCHMARKS)})")
    from .campaign import run_campaign

    spec = BENCHMARKS[name]
    out = Path(out)
    scenes = prepare_scenes(spec, out / "scenes", workers, progress)
    run_campaign(list(agents), [str(p) for p in scenes], [spec.trial_seed], out / "episodes",
                 workers=workers, backend=backend, address=address, progress=progress,
                 **campaign)
    return write_benchmark_report(spec, out, agents)
