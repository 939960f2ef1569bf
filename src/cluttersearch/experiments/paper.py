"""The paper's experiment (section 5, table 1, figure 7, hypotheses 3-6) on this world.

`run_paper_experiment` runs (or reads back) every agent, the two references included, on the
eight scenes with the same trial seeds, and writes into the campaign folder:
- `table1.md` / `table1.json`: per scene and agent, successes, mean actions over the successes
  and its standard error, next to the paper's table 1 (its "augmented" column is the memory
  agent in A, the completion agent in B and the full system in C and D);
- `figure7.png`: each episode's actions per scene and agent (boxes over the successes, one
  dot per episode, failures as crosses at the top);
- `hypotheses.md`: H3 memory vs baseline in A, H4 completion vs baseline in B, H5 full vs
  baseline over C1-C3, H6 full vs baseline over D1-D3: Welch's t and two-sided p on the
  actions of successful episodes, t > 0 meaning fewer actions than the baseline (the paper's
  sign), each next to the paper's t and p, and a sentence saying whether it holds here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..agent import AGENTS as AGENT_NAMES
from .compare import cell_statistics, load_episodes, welch_t
from .paired import paired_markdown

SCENES = ("A", "B", "C1", "C2", "C3", "D1", "D2", "D3")
AGENTS = AGENT_NAMES  # every registered agent, the references included

# the paper's table 1: scene -> (augmented mean, s.e., baseline mean, s.e., augmented
# success ratio, baseline success ratio); its real robot, 182 trials in all
PAPER_TABLE1 = {
    "A": (3.300, 0.213, 5.400, 0.945, 1.000, 1.000),
    "B": (2.455, 0.157, 4.000, 0.211, 1.000, 1.000),
    "C1": (4.600, 0.927, 7.000, 2.000, 0.833, 1.000),
    "C2": (7.000, 0.577, 6.900, 1.650, 1.000, 0.769),
    "C3": (5.700, 0.684, 6.700, 0.731, 1.000, 0.909),
    "D1": (3.300, 0.260, 5.364, 1.038, 1.000, 0.917),
    "D2": (6.556, 0.884, 8.125, 1.060, 0.900, 0.800),
    "D3": (4.000, 0.471, 6.300, 1.065, 1.000, 1.000),
}


@dataclass(frozen=True)
class Hypothesis:
    name: str
    claim: str
    agent: str
    scenes: tuple[str, ...]
    paper_t: float
    paper_p: float


HYPOTHESES = (
    Hypothesis("H3", "memory reduces the actions when other objects are likely to be "
               "investigated first", "memory", ("A",), 5.8, 0.00002),
    Hypothesis("H4", "shape completion reduces the actions when visible objects cause large "
               "occlusions", "completion", ("B",), 2.1, 0.056),
    Hypothesis("H5", "the full system reduces the actions in sparse clutter", "full",
               ("C1", "C2", "C3"), 1.5, 0.14),
    Hypothesis("H6", "the full system reduces the actions in dense clutter", "full",
               ("D1", "D2", "D3"), 2.6, 0.012),
)
SIGNIFICANCE = 0.05


def _records(out_root: Path, agents, scenes) -> dict[str, dict[tuple[str, int], dict]]:
    loaded = {}
    for agent in agents:
        folder = Path(out_root) / agent
        episodes = load_episodes(folder) if folder.exists() else {}
        loaded[agent] = {k: v for k, v in episodes.items() if k[0] in scenes}
    return loaded


def table1(loaded: dict[str, dict], scenes, seeds) -> dict[str, dict[str, Any]]:
    """agent -> scene (and "all") -> n, successes, mean_actions, stderr, seeds."""
    out = {}
    for agent, episodes in loaded.items():
        rows = {}
        for scene in [*scenes, "all"]:
            records = [episodes[k] for k in sorted(episodes)
                       if k[1] in seeds and scene in ("all", k[0])]
            if records:
                cell = cell_statistics(records, by_scene=scene == "all")
                rows[scene] = cell
        out[agent] = rows
    return out


def test_hypothesis(h: Hypothesis, loaded: dict[str, dict], seeds) -> dict[str, Any]:
    """Welch's t of the baseline's actions against the agent's over h.scenes (successes
    only; t > 0: the agent needs fewer actions)."""
    def actions(agent):
        episodes = loaded.get(agent, {})
        return [r["actions"] for k, r in sorted(episodes.items())
                if k[0] in h.scenes and k[1] in seeds and r["success"]]

    def counts(agent):
        episodes = loaded.get(agent, {})
        done = [r for k, r in episodes.items() if k[0] in h.scenes and k[1] in seeds]
        return sum(r["success"] for r in done), len(done)

    ours, base = actions(h.agent), actions("baseline")
    t, p = welch_t(base, ours)

    def mean(values):
        return sum(values) / len(values) if values else None

    holds = t is not None and t > 0 and p < SIGNIFICANCE
    return {"name": h.name, "claim": h.claim, "agent": h.agent, "scenes": list(h.scenes),
            "t": t, "p": p, "paper_t": h.paper_t, "paper_p": h.paper_p,
            "agent_mean": mean(ours), "baseline_mean": mean(base),
            "agent_successes": counts(h.agent), "baseline_successes": counts("baseline"),
            "holds": holds}


def verdict(result: dict[str, Any]) -> str:
    """One sentence: does the hypothesis hold here, with the figures."""
    a, b = result["agent_mean"], result["baseline_mean"]
    where = "+".join(result["scenes"])
    if result["t"] is None:
        return (f"{result['name']} cannot be tested in {where}: too few successful episodes "
                "or no spread.")
    sa, na = result["agent_successes"]
    sb, nb = result["baseline_successes"]
    figures = (f"{result['agent']} {a:.2f} actions ({sa}/{na} successes) against the "
               f"baseline's {b:.2f} ({sb}/{nb}), t = {result['t']:.2f}, p = {result['p']:.2g}; "
               f"the paper: t = {result['paper_t']}, p = {result['paper_p']:g}")
    if result["holds"]:
        return f"{result['name']} holds here in {where}: {figures}."
    if result["t"] > 0:
        return (f"{result['name']} is not supported here in {where}: fewer actions but not "
                f"significantly ({figures}).")
    if result["p"] < SIGNIFICANCE:
        return (f"{result['name']} does not hold here in {where}: {result['agent']} needs "
                f"significantly more actions ({figures}).")
    return (f"{result['name']} does not hold here in {where}: {result['agent']} needs as many "
            f"or more actions ({figures}).")


def _fmt(cell: dict[str, Any] | None) -> str:
    if cell is None:
        return "not run"
    text = f"{cell['successes']}/{cell['n']}"
    if cell["mean_actions"] is not None:
        text += f", {cell['mean_actions']:.2f}"
        if cell["stderr"] is not None:
            text += f" ± {cell['stderr']:.2f}"
    return text


def table1_markdown(table: dict[str, dict], scenes) -> str:
    agents = list(table)
    head = [f"{a} (reference)" if a.startswith("oracle-") else a for a in agents]
    lines = ["| scene | " + " | ".join(head) + " | paper: augmented | paper: baseline |",
             "|---" * (len(agents) + 3) + "|"]
    for scene in [*scenes, "all"]:
        cells = [_fmt(table[a].get(scene)) for a in agents]
        paper = PAPER_TABLE1.get(scene)
        extra = ([f"{paper[0]:.2f} ± {paper[1]:.2f} ({paper[4]:.2f})",
                  f"{paper[2]:.2f} ± {paper[3]:.2f} ({paper[5]:.2f})"] if paper else ["", ""])
        lines.append(f"| {scene} | " + " | ".join(cells + extra) + " |")
    return "\n".join(lines) + "\n"


def figure7(loaded: dict[str, dict], scenes, seeds, path: Path) -> Path:
    """Actions per scene and agent: a box over the successes, a dot per episode, a cross at
    the top for each failure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    agents = list(loaded)
    width = 0.8 / max(1, len(agents))
    colours = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(max(8, 1.4 * len(scenes)), 4.5))
    top = max([r["actions"] for e in loaded.values() for r in e.values()] + [1]) + 1
    jitter = np.random.default_rng(0)  # dot spread only; fixed so the figure is reproducible
    for a, agent in enumerate(agents):
        for s, scene in enumerate(scenes):
            records = [r for k, r in sorted(loaded[agent].items())
                       if k[0] == scene and k[1] in seeds]
            x = s - 0.4 + width * (a + 0.5)
            ok = [r["actions"] for r in records if r["success"]]
            if ok:
                ax.boxplot([ok], positions=[x], widths=width * 0.8, showfliers=False,
                           patch_artist=True, boxprops={"facecolor": colours(a), "alpha": 0.35},
                           medianprops={"color": colours(a)})
                ax.scatter(x + jitter.uniform(-0.25, 0.25, len(ok)) * width, ok, s=8,
                           color=colours(a), zorder=3)
            failed = sum(not r["success"] for r in records)
            if failed:
                ax.scatter([x] * failed, [top + 0.3 * k for k in range(failed)], marker="x",
                           s=14, color=colours(a), zorder=3)
        ax.plot([], [], "s", color=colours(a), label=agent)
    ax.set_xticks(range(len(scenes)), scenes)
    ax.set_ylabel("actions to retrieve the target")
    ax.set_title("Actions per scene and agent (crosses at the top: failed episodes)")
    ax.legend(ncol=len(agents), fontsize=8, loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_paper_report(out_root: Path, agents=AGENTS, scenes=SCENES,
                       seeds=tuple(range(10))) -> dict[str, Any]:
    """Read the campaign's episodes and write table1.md/json, figure7.png, hypotheses.md and
    paired.md (the paired tests of experiments/paired.py)."""
    out_root = Path(out_root)
    loaded = _records(out_root, agents, scenes)
    seeds = set(seeds)
    table = table1(loaded, scenes, seeds)
    hypotheses = [test_hypothesis(h, loaded, seeds) for h in HYPOTHESES]
    (out_root / "table1.json").write_text(json.dumps(
        {"scenes": list(scenes), "seeds": sorted(seeds), "table": table,
         "paper_table1": PAPER_TABLE1, "hypotheses": hypotheses}, indent=2))
    (out_root / "table1.md").write_text(
        f"Successes/episodes, mean actions over the successes ± standard error; seeds "
        f"{min(seeds)}-{max(seeds)}. Paper columns: mean ± s.e. (success ratio).\n\n"
        + table1_markdown(table, scenes))
    lines = ["| hypothesis | agent vs baseline | scenes | t (here) | p (here) | t (paper) | "
             "p (paper) | holds here |", "|---" * 8 + "|"]
    for r in hypotheses:
        t = f"{r['t']:.2f}" if r["t"] is not None else "-"
        p = f"{r['p']:.2g}" if r["p"] is not None else "-"
        lines.append(f"| {r['name']}: {r['claim']} | {r['agent']} | {'+'.join(r['scenes'])} "
                     f"| {t} | {p} | {r['paper_t']} | {r['paper_p']:g} | "
                     f"{'untested' if r['t'] is None else 'yes' if r['holds'] else 'no'} |")
    text = ("Welch's t on the actions of successful episodes, t > 0: fewer actions than the "
            "baseline (the paper's sign).\n\n" + "\n".join(lines) + "\n\n"
            + "\n".join(f"- {verdict(r)}" for r in hypotheses) + "\n")
    (out_root / "hypotheses.md").write_text(text)
    (out_root / "paired.md").write_text(paired_markdown(
        {agent: {k: v for k, v in records.items() if k[1] in seeds}
         for agent, records in loaded.items()}, scenes))
    if any(loaded.values()):
        figure7(loaded, scenes, seeds, out_root / "figure7.png")
    return {"table": table, "hypotheses": hypotheses}


def run_paper_experiment(out_root: Path, seeds: int = 10, workers: int = 1,
                         agents=AGENTS, scenes=SCENES, progress=print, **campaign
                         ) -> dict[str, Any]:
    """Run (or read back) the whole grid, then write the report (module docstring)."""
    from .campaign import run_campaign

    run_campaign(list(agents), list(scenes), list(range(seeds)), Path(out_root),
                 workers=workers, progress=progress, **campaign)
    return write_paper_report(Path(out_root), agents, scenes, tuple(range(seeds)))
