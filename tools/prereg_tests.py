"""The pre-registered tests of docs/preregistration.md on a table-1 campaign's records.

    python tools/prereg_tests.py runs/paper6 --seeds 30

Prints the table `cluttersearch paper --report-only` writes as OUT/paired.md
(experiments/paired.py): full against the baseline (D1-D3 pooled, then every scene) and
oracle-shape against full (all scenes), episodes paired by (scene, seed), with McNemar's
exact test on the successes only one had and a paired t-test on the actions both solved;
then every agent's target Picks and the share that lifted the target.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cluttersearch.experiments.paired import paired_markdown
from cluttersearch.experiments.paper import AGENTS, SCENES, _records


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--seeds", type=int, default=30)
    args = parser.parse_args()
    loaded = _records(args.root, AGENTS, SCENES)
    loaded = {agent: {k: v for k, v in records.items() if k[1] < args.seeds}
              for agent, records in loaded.items()}
    print(paired_markdown(loaded, SCENES), end="")


if __name__ == "__main__":
    main()
