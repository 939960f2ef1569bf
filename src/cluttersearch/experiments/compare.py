"""Compare finished episodes of several configurations against a reference, as in the paper's
table 1: per scene, successes, mean actions over successes with its standard error, and
Welch's t-test of the actions against the reference configuration (successes only; a failure
is counted in the success ratio, not in the mean).

A configuration is a folder of episodes, `DIR/SCENE/seedN/episode.json` (one agent's folder of
a campaign, such as `runs/exp/baseline`), under a label of the user's choosing. Only seeds that
every configuration has are compared, so the columns see the same jittered scenes.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any


class CompareError(ValueError):
    """A configuration folder without finished episodes, or an unknown reference."""


def load_episodes(folder: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """(scene, seed) -> finished episode record, from folder/SCENE/seedN/episode.json."""
    from .records import InvalidRecord, read_record

    folder = Path(folder)
    if not folder.is_dir():
        raise CompareError(f"{folder}: no finished episodes: not a folder of episodes "
                           f"(expected {folder}/SCENE/seedN/episode.json)")
    episodes = {}
    for path in sorted(folder.glob("*/seed*/episode.json")):
        try:
            record = read_record(path)
        except InvalidRecord as exc:
            raise CompareError(str(exc)) from None
        if record is not None:  # unfinished episodes are left out
            episodes[(record["scene"], record["seed"])] = record
    if not episodes:
        raise CompareError(f"{folder}: no finished episodes (expected "
                           f"{folder}/SCENE/seedN/episode.json)")
    return episodes


def welch_t(a: list[float], b: list[float]) -> tuple[float, float] | tuple[None, None]:
    """Welch's t-test of a against b -> (t, two-sided p); positive t: a has the larger mean.
    (None, None) when either side has fewer than two values or both have no spread."""
    from scipy.stats import ttest_ind

    if len(a) < 2 or len(b) < 2 or (len(set(a)) == 1 and len(set(b)) == 1):
        return None, None
    with warnings.catch_warnings():  # identical samples: scipy warns, and gives t = 0, p = 1
        warnings.simplefilter("ignore", RuntimeWarning)
        result = ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def cell_statistics(records: list[dict[str, Any]], by_scene: bool) -> dict[str, Any]:
    """Statistics of records; `seeds` is keyed by seed, or by "SCENE seed N" when by_scene."""
    actions = [r["actions"] for r in records if r["success"]]
    n = len(actions)
    mean = sum(actions) / n if n else None
    stderr = (math.sqrt(sum((a - mean) ** 2 for a in actions) / (n - 1) / n) if n > 1
              else None)
    return {"n": len(records), "successes": n, "mean_actions": mean, "stderr": stderr,
            "actions": actions,
            "seeds": {(f"{r['scene']} seed {r['seed']}" if by_scene else str(r["seed"])):
                      (r["actions"] if r["success"] else f"F ({r['failure']})")
                      for r in records}}


def compare(folders: dict[str, Path], reference: str) -> dict[str, Any]:
    """label -> folder of episodes; returns {"seeds", "scenes", "reference", "table"} where
    table[label][scene or "all"] holds n, successes, mean_actions, stderr, seeds and, for labels
    other than the reference, t and p against it."""
    if reference not in folders:
        raise CompareError(f"reference {reference!r} is not one of {sorted(folders)}")
    loaded = {label: load_episodes(folder) for label, folder in folders.items()}
    common = set.intersection(*(set(e) for e in loaded.values()))
    if not common:
        raise CompareError("the folders share no (scene, seed) episode")
    scenes = sorted({scene for scene, _ in common})
    table: dict[str, dict[str, Any]] = {}
    for label, episodes in loaded.items():
        rows = {}
        for scene in [*scenes, "all"]:
            keys = sorted(k for k in common if scene in ("all", k[0]))
            rows[scene] = cell_statistics([episodes[k] for k in keys], by_scene=scene == "all")
        table[label] = rows
    for label, rows in table.items():
        for scene, cell in rows.items():
            if label != reference:
                cell["t"], cell["p"] = welch_t(cell["actions"],
                                               table[reference][scene]["actions"])
    for rows in table.values():
        for cell in rows.values():
            del cell["actions"]
    return {"reference": reference, "scenes": scenes,
            "seeds": sorted({seed for _, seed in common}), "table": table}


def markdown(result: dict[str, Any]) -> str:
    """Scene rows, one column per configuration: successes/n, mean +- stderr, t and p."""
    labels = list(result["table"])
    lines = ["| scene | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for scene in [*result["scenes"], "all"]:
        cells = []
        for label in labels:
            c = result["table"][label][scene]
            text = f"{c['successes']}/{c['n']}"
            if c["mean_actions"] is not None:
                text += f", {c['mean_actions']:.2f}"
                if c["stderr"] is not None:
                    text += f" ± {c['stderr']:.2f}"
            if c.get("t") is not None:
                text += f" (t = {c['t']:.2f}, p = {c['p']:.2g})"
            cells.append(text)
        lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
