"""Figures about a campaign's failures and primitives, from its records.

Per agent: successes, mean actions of the successes, each primitive's share of all actions,
recovered target Picks, and failures by reason; per scene, how often the target left the
workspace. With `--against OTHER_ROOT`: the same agents' successes in both campaigns on the
episodes both have, with Fisher's exact test (for ablations such as the two ray modes).

    python tools/episode_stats.py runs/reproduce/paper [--against runs/per-voxel]
"""

from __future__ import annotations

import argparse
from collections import Counter, defaultdict
from pathlib import Path

from scipy.stats import fisher_exact

from cluttersearch.experiments.compare import load_episodes


def load(root: Path) -> dict[tuple[str, str, int], dict]:
    """(agent, scene, seed) -> finished record, from ROOT/AGENT/SCENE/seedN/episode.json."""
    return {(folder.name, scene, seed): record
            for folder in sorted(Path(root).iterdir()) if folder.is_dir()
            for (scene, seed), record in load_episodes(folder).items()}


def reason(record: dict) -> str:
    """The failure's kind (the text before its first colon)."""
    return str(record.get("failure") or "").split(":")[0].split(" (")[0]


def describe(records: dict[tuple[str, str, int], dict]) -> None:
    by_agent: dict[str, list[dict]] = defaultdict(list)
    for (agent, _, _), record in records.items():
        by_agent[agent].append(record)
    for agent, rows in by_agent.items():
        wins = [r for r in rows if r["success"]]
        primitives = Counter(s["primitive"] for r in rows for s in r["steps"])
        total = sum(primitives.values()) or 1
        shares = ", ".join(f"{k} {100 * v / total:.0f} %" for k, v in sorted(primitives.items()))
        recovered = sum(bool(s.get("recovered")) for r in rows for s in r["steps"])
        mean = sum(r["actions"] for r in wins) / len(wins) if wins else float("nan")
        print(f"{agent}: {len(wins)}/{len(rows)} successes, {mean:.2f} actions; {shares}; "
              f"{recovered} recovered target Picks")
        failures = Counter(reason(r) for r in rows if not r["success"])
        for kind, count in failures.most_common():
            print(f"    {count:3d} {kind}")
        out = Counter(r["scene"] for r in rows if reason(r) == "target left the workspace")
        if out:
            print("    target left the workspace, by scene: "
                  + ", ".join(f"{s} {n}" for s, n in sorted(out.items())))


def against(records: dict, others: dict) -> None:
    common = sorted(set(records) & set(others))
    print(f"\n{len(common)} episodes in both campaigns")
    agents = sorted({k[0] for k in common})
    for agent in [*agents, "all"]:
        keys = [k for k in common if agent in ("all", k[0])]
        a = sum(bool(records[k]["success"]) for k in keys)
        b = sum(bool(others[k]["success"]) for k in keys)
        _, p = fisher_exact([[a, len(keys) - a], [b, len(keys) - b]])
        out_a = sum(reason(records[k]) == "target left the workspace" for k in keys)
        out_b = sum(reason(others[k]) == "target left the workspace" for k in keys)
        print(f"{agent}: {a} against {b} successes of {len(keys)} (Fisher p = {p:.3f}); "
              f"target out of the workspace {out_a} against {out_b}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--against", type=Path)
    args = parser.parse_args()
    records = load(args.root)
    describe(records)
    if args.against:
        against(records, load(args.against))


if __name__ == "__main__":
    main()
