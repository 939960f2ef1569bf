"""Rerun recorded episodes with this checkout's code and say whether every step is the same
(primitive, object, arm, parameters, rewards, and the outcome): how a change that should not
alter behaviour is checked against a campaign's records.

    python tools/same_steps.py runs/paper6 baseline:D1:0 full:C1:3 memory:B:1

Each AGENT:SCENE:SEED names ROOT/AGENT/SCENE/seedSEED/episode.json (SCENE a built-in name or
a scene file whose name is SCENE); the exit status is the
number of episodes that differ. Simulation is deterministic on one machine; records made on
another machine may differ in the last bits of MuJoCo's arithmetic and then diverge.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.world.scene import find_scene, load_scene

KEYS = ("primitive", "object", "arm", "parameters", "reward")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("episodes", nargs="+", metavar="AGENT:SCENE:SEED")
    args = parser.parse_args()
    differ = 0
    for spec in args.episodes:
        agent, scene, seed = spec.split(":")
        path = args.root / agent / scene / f"seed{seed}" / "episode.json"
        old = json.loads(path.read_text())
        new = run_sim_episode(load_scene(find_scene(scene)), agent, int(seed))
        same = ((old["success"], old["actions"]) == (new["success"], new["actions"])
                and all(a[k] == b[k] for a, b in zip(old["steps"], new["steps"], strict=False)
                        for k in KEYS))
        differ += not same
        print(f"{spec}: {'same' if same else 'DIFFERENT'} ({old['actions']} actions recorded, "
              f"{new['actions']} now)")
    return differ


if __name__ == "__main__":
    sys.exit(main())
