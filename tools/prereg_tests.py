"""The pre-registered tests of docs/preregistration.md on a table-1 campaign's records.

    python tools/prereg_tests.py runs/paper6 --seeds 30

Prints, for full against the baseline (D1-D3 pooled, then every scene) and for oracle-shape
against full (all scenes): episodes paired by (scene, seed), successes only one of the two
had (McNemar's exact test), and over the pairs both solved the mean difference in actions with
a two-sided paired t-test; then every agent's target Picks and the share that lifted the
target (evaluation counters).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

SCENES = ("A", "B", "C1", "C2", "C3", "D1", "D2", "D3")
AGENTS = ("baseline", "memory", "completion", "full", "oracle-shape", "oracle-target")


def load(root: Path, agent: str, seeds: int) -> dict[tuple[str, int], dict]:
    out = {}
    for scene in SCENES:
        for seed in range(seeds):
            path = root / agent / scene / f"seed{seed}" / "episode.json"
            if path.exists():
                record = json.loads(path.read_text())
                if "wall_time_s" in record:
                    out[(scene, seed)] = record
    return out


def paired(a: dict, b: dict, scenes, label: str) -> None:
    keys = [k for k in a if k in b and k[0] in scenes]
    only_a = sum(a[k]["success"] and not b[k]["success"] for k in keys)
    only_b = sum(b[k]["success"] and not a[k]["success"] for k in keys)
    both = [k for k in keys if a[k]["success"] and b[k]["success"]]
    diff = np.array([a[k]["actions"] - b[k]["actions"] for k in both], float)
    mc = (stats.binomtest(min(only_a, only_b), only_a + only_b).pvalue
          if only_a + only_b else 1.0)
    t = (stats.ttest_rel([a[k]["actions"] for k in both], [b[k]["actions"] for k in both]).pvalue
         if len(both) > 1 and np.any(diff) else 1.0)
    mean = diff.mean() if len(diff) else float("nan")
    print(f"{label:34s} {len(keys):4d} paired; successes only first {only_a}, only second "
          f"{only_b} (McNemar p = {mc:.3f}); actions first - second over {len(both)} both "
          f"solved: {mean:+.2f} (paired t p = {t:.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--seeds", type=int, default=30)
    args = parser.parse_args()
    records = {agent: load(args.root, agent, args.seeds) for agent in AGENTS}
    for agent, recs in records.items():
        done = len(recs)
        wins = sum(r["success"] for r in recs.values())
        picks = [s.get("target_pick") for r in recs.values() for s in r["steps"]
                 if s.get("target_pick")]
        lifted = sum(bool(p.get("lifted")) for p in picks)
        print(f"{agent:13s} {done} episodes, {wins} successes; target Picks {len(picks)}, "
              f"lifted {lifted}")
    full, base = records["full"], records["baseline"]
    paired(full, base, ("D1", "D2", "D3"), "full vs baseline, D1-D3")
    for scene in SCENES:
        paired(full, base, (scene,), f"full vs baseline, {scene}")
    paired(records["oracle-shape"], full, SCENES, "oracle-shape vs full, all scenes")


if __name__ == "__main__":
    main()
