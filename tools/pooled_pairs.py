"""One agent paired across several development sets, pooled: successes each way (McNemar's
exact p) and the mean difference in actions over the episodes both solved (paired t, 95 %
interval). How the pooled lines of docs/decision-layer.md are made.

    python tools/pooled_pairs.py completion runs/dev/devs-f:runs/dev/devs-def \\
        runs/dev/devd-f:runs/dev/devd-def18

Each ROOT:REFERENCE pairs ROOT/AGENT with REFERENCE/AGENT (or --against-agent's folder
there) episode by episode (same scene and seed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import stats

from cluttersearch.experiments.compare import load_episodes


def pooled(agent: str, pairs: list[tuple[Path, Path]], reference_agent: str) -> str:
    """The pooled line for agent (in each first root) against reference_agent (second)."""
    only_here = only_there = n = 0
    diffs: list[int] = []
    for root, reference in pairs:
        here = load_episodes(root / agent)
        there = load_episodes(reference / reference_agent)
        for key in sorted(set(here) & set(there)):
            n += 1
            a, b = here[key]["success"], there[key]["success"]
            only_here += a and not b
            only_there += b and not a
            if a and b:
                diffs.append(here[key]["actions"] - there[key]["actions"])
    if n == 0:
        raise SystemExit(f"no episode of {agent} pairs with {reference_agent}'s")
    split = only_here + only_there
    p_successes = stats.binomtest(only_here, split, 0.5).pvalue if split else 1.0
    line = (f"{agent} against {reference_agent}: {n} pairs; successes only here {only_here}, "
            f"only there {only_there} (McNemar p = {p_successes:.3f})")
    if len(diffs) < 2:
        return line + f"; {len(diffs)} both solved"
    d = np.asarray(diffs, dtype=float)
    test = stats.ttest_1samp(d, 0.0)
    ci = test.confidence_interval(0.95)
    return (line + f"; actions here - there {d.mean():+.2f} over {len(d)} both solved "
            f"(95 % CI {ci.low:+.2f} to {ci.high:+.2f}, paired t p = {test.pvalue:.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agent")
    parser.add_argument("pairs", nargs="+", metavar="ROOT:REFERENCE")
    parser.add_argument("--against-agent", default=None,
                        help="the reference folder's agent (default: the same agent)")
    args = parser.parse_args()
    pairs = []
    for item in args.pairs:
        if item.count(":") != 1:
            parser.error(f"{item!r}: expected ROOT:REFERENCE")
        root, reference = (Path(x) for x in item.split(":"))
        for folder in (root, reference):
            if not folder.is_dir():
                parser.error(f"{folder}: no such campaign folder")
        pairs.append((root, reference))
    print(pooled(args.agent, pairs, args.against_agent or args.agent))


if __name__ == "__main__":
    main()
