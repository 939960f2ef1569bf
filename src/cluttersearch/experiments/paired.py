"""Paired tests of table 1 (docs/preregistration.md): two agents' episodes paired by (scene,
seed), successes only one of them had (McNemar's exact test) and, over the pairs both solved,
the mean difference in actions with a two-sided paired t-test. `paired_markdown` writes the
pre-registered tests as a table: the full system against the baseline over D1-D3 (the goal:
fewer actions, p < 0.05) and in every scene (a miss: significantly more actions or fewer
successes), oracle-shape against the full system over every scene (met unless oracle-shape
needs significantly more actions); then every agent's target Picks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

SIGNIFICANCE = 0.05
DENSE = ("D1", "D2", "D3")

Records = dict[tuple[str, int], dict[str, Any]]


@dataclass(frozen=True)
class Paired:
    """pairs: episodes both agents have; only_first / only_second: successes only one had;
    mcnemar_p; both: pairs both solved; mean_difference: first - second actions over them
    (NaN when none); t_p: the paired t-test's two-sided p (1 when the differences are all
    zero or fewer than two pairs)."""

    pairs: int
    only_first: int
    only_second: int
    mcnemar_p: float
    both: int
    mean_difference: float
    t_p: float


def paired(first: Records, second: Records, scenes) -> Paired:
    """The paired comparison of two agents' records on the given scenes (module docstring)."""
    keys = sorted(k for k in first if k in second and k[0] in scenes)
    only_first = sum(first[k]["success"] and not second[k]["success"] for k in keys)
    only_second = sum(second[k]["success"] and not first[k]["success"] for k in keys)
    both = [k for k in keys if first[k]["success"] and second[k]["success"]]
    a = np.array([first[k]["actions"] for k in both], float)
    b = np.array([second[k]["actions"] for k in both], float)
    discordant = only_first + only_second
    mcnemar = (float(stats.binomtest(min(only_first, only_second), discordant).pvalue)
               if discordant else 1.0)
    t_p = float(stats.ttest_rel(a, b).pvalue) if len(both) > 1 and np.any(a != b) else 1.0
    mean = float(np.mean(a - b)) if both else float("nan")
    return Paired(len(keys), only_first, only_second, mcnemar, len(both), mean, t_p)


def _p(value: float) -> str:
    return "< 0.001" if value < 0.001 else f"{value:.3f}".rstrip("0").rstrip(".")


def _worse(result: Paired) -> list[str]:
    """Ways the first agent is significantly worse than the second."""
    out = []
    if result.both and result.mean_difference > 0 and result.t_p < SIGNIFICANCE:
        out.append("more actions")
    if result.only_second > result.only_first and result.mcnemar_p < SIGNIFICANCE:
        out.append("fewer successes")
    return out


def _row(test: str, result: Paired, goal: str) -> str:
    return (f"| {test} | {result.pairs} | {result.only_first} / {result.only_second} "
            f"({_p(result.mcnemar_p)}) | {result.mean_difference:+.2f} over {result.both} "
            f"({_p(result.t_p)}) | {goal} |")


def paired_markdown(loaded: dict[str, Records], scenes) -> str:
    """The pre-registered paired tests (module docstring) on table 1's records (agent ->
    (scene, seed) -> record); tests whose agents or scenes are absent are left out."""
    lines = ["| test | pairs | successes only full / only the other (McNemar p) | actions, "
             "full - other (paired t p) | goal |", "|---" * 5 + "|"]
    full, base = loaded.get("full"), loaded.get("baseline")
    if full and base:
        dense = [s for s in DENSE if s in scenes]
        if dense:
            result = paired(full, base, dense)
            fewer = bool(result.both and result.mean_difference < 0
                         and result.t_p < SIGNIFICANCE)
            met = fewer and not _worse(result)
            why = ", ".join((["fewer actions"] if fewer else
                             ["not significantly fewer actions"]) + _worse(result))
            lines.append(_row(f"1. full vs baseline, {'-'.join((dense[0], dense[-1]))}",
                              result, f"{'met' if met else '**missed**'}: {why}"))
        for scene in scenes:
            result = paired(full, base, (scene,))
            worse = _worse(result)
            lines.append(_row(f"2. full vs baseline, {scene}", result,
                              f"**missed**: {' and '.join(worse)}" if worse else "not worse"))
    shape = loaded.get("oracle-shape")
    if shape and full:
        result = paired(shape, full, scenes)
        worse = result.both and result.mean_difference > 0 and result.t_p < SIGNIFICANCE
        lines.append(_row("3. oracle-shape vs full, all scenes", result,
                          "**missed**: true shapes need more actions" if worse else "met"))
    picks = []
    for agent, records in loaded.items():
        steps = [s.get("target_pick") for r in records.values() for s in r.get("steps", [])]
        steps = [p for p in steps if p]
        lifted = sum(bool(p.get("lifted")) for p in steps)
        picks.append(f"{agent} {lifted} of {len(steps)}")
    return ("Episodes paired by scene and seed; actions over the pairs both solved (in test "
            "3, oracle-shape takes full's column).\n\n" + "\n".join(lines)
            + "\n\nTarget Picks that lifted the target: " + ", ".join(picks) + ".\n")
