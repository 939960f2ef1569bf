"""One agent paired across several development sets, pooled: successes each way (McNemar's
exact p) and the mean difference in actions over the episodes both solved (paired t, 95 %
interval). How the pooled lines of docs/decision-layer.md are made.

    python tools/pooled_pairs.py completion runs/dev/devs-f:runs/dev/devs-def \\
        runs/dev/devd-f:runs/dev/devd-def18

Each ROOT:REFERENCE pairs ROOT/AGENT with REFERENCE/AGENT (or --against-agent's folder
there) episode by episode (same scene and seed). AGENT may name several, comma-separated,
pooled the same way (each agent paired with itself):

    python tools/pooled_pairs.py baseline,completion,full,oracle-target \
        runs/dev/devd-fb:runs/dev/devd-ref19

--scenes keeps only the named scenes (e.g. `--scenes D1 D2 D3`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from scipy import stats

from cluttersearch.experiments.compare import CompareError, load_episodes
from cluttersearch.experiments.paired import Records, paired


def pooled(agent: str, pairs: list[tuple[Path, Path]], reference_agent: str,
           scenes: set[str] | None = None) -> str:
    """The pooled line for agent (in each first root) against reference_agent (second): the
    sets' records merged under keys that name their set, then experiments.paired.paired.
    scenes: keep only these (None: every scene)."""
    here: Records = {}
    there: Records = {}
    agents = agent.split(",")
    references = [reference_agent] * len(agents) if "," not in reference_agent else \
        reference_agent.split(",")
    for i, (root, reference) in enumerate(pairs):
        for name, against in zip(agents, references, strict=True):
            here |= {(f"{i}:{name}:{scene}", seed): r
                     for (scene, seed), r in load_episodes(root / name).items()
                     if scenes is None or scene in scenes}
            there |= {(f"{i}:{name}:{scene}", seed): r
                      for (scene, seed), r in load_episodes(reference / against).items()
                      if scenes is None or scene in scenes}
    result = paired(here, there, {scene for scene, _ in here})
    if result.pairs == 0:
        raise SystemExit(f"no episode of {agent} pairs with {reference_agent}'s")
    line = (f"{agent} against {reference_agent}: {result.pairs} pairs; successes only here "
            f"{result.only_first}, only there {result.only_second} "
            f"(McNemar p = {result.mcnemar_p:.3f})")
    if result.both < 2:
        return line + f"; {result.both} both solved"
    both = [k for k in here if k in there and here[k]["success"] and there[k]["success"]]
    ci = stats.ttest_1samp([here[k]["actions"] - there[k]["actions"] for k in both],
                           0.0).confidence_interval(0.95)
    return (line + f"; actions here - there {result.mean_difference:+.2f} over {result.both} "
            f"both solved (95 % CI {ci.low:+.2f} to {ci.high:+.2f}, paired t p = "
            f"{result.t_p:.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agent")
    parser.add_argument("pairs", nargs="+", metavar="ROOT:REFERENCE")
    parser.add_argument("--against-agent", default=None,
                        help="the reference folder's agent (default: the same agent)")
    parser.add_argument("--scenes", nargs="+", default=None, metavar="SCENE",
                        help="only these scenes (default: every scene)")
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
    try:
        print(pooled(args.agent, pairs, args.against_agent or args.agent,
                     set(args.scenes) if args.scenes else None))
    except CompareError as exc:
        parser.error(str(exc))


if __name__ == "__main__":
    main()
