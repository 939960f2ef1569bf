"""Per-step time by stage for each agent on a scene (default D1): observe, segment, map,
track, memory, complete, shadows, plan, execute, over one episode per seed and agent.

    python benchmarks/bench_step.py [--scene D1] [--seeds 0 1 2] [--agents baseline full]
        [--set planner.push_side=clearer ...]

Each agent's "decision" is segment + map + track + memory + complete + shadows + plan (what it
spends between a frame and its action). The memory row is what memory adds over the baseline
(the paper: about 0 s); the baseline is the reference every ratio is taken against, in the
same run.
"""

from __future__ import annotations

import argparse

import numpy as np

from cluttersearch.agent import AGENTS, AgentConfig
from cluttersearch.config import ConfigError, parse_assignments, with_settings
from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.world.scene import find_scene, load_scene

STAGES = ["observe", "segment", "target", "map", "track", "memory", "complete", "shadows", "plan",
          "execute"]
DECISION = ["segment", "target", "map", "track", "memory", "complete", "shadows", "plan"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--agents", nargs="+", default=["baseline", "memory", "completion",
                                                         "full"], choices=AGENTS)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting of `cluttersearch config` for every agent")
    args = parser.parse_args()
    try:
        config = with_settings(AgentConfig(), parse_assignments(args.set), "--set")
    except ConfigError as error:
        parser.error(str(error))
    scene = load_scene(find_scene(args.scene))
    for agent in dict.fromkeys(["baseline", *args.agents]):  # warm-up: numba, caches
        run_sim_episode(scene, agent, seed=99, max_actions=1, config=config)
    steps: dict[str, list[dict[str, float]]] = {}
    for agent in dict.fromkeys(["baseline", *args.agents]):
        rows = []
        for seed in args.seeds:
            record = run_sim_episode(scene, agent, seed=seed, config=config)
            rows += [s["timing_s"] for s in record["steps"]]
            print(f"{agent} seed {seed}: success={record['success']} "
                  f"actions={record['actions']}")
        steps[agent] = rows
    agents = list(steps)
    print(f"\nscene {scene.name}; seconds per step, median (steps: "
          + ", ".join(f"{a} {len(steps[a])}" for a in agents) + ")")
    print(f"  {'stage':10s}" + "".join(f"{a:>14s}" for a in agents))
    for stage in STAGES:
        cells = []
        for agent in agents:
            values = [r[stage] for r in steps[agent] if stage in r]
            cells.append(f"{np.median(values):14.3f}" if values else f"{'-':>14s}")
        print(f"  {stage:10s}" + "".join(cells))
    decision = {a: np.median([sum(r.get(k, 0.0) for k in DECISION) for r in steps[a]])
                for a in agents}
    print(f"  {'decision':10s}" + "".join(f"{decision[a]:14.3f}" for a in agents))
    print(f"  {'/ baseline':10s}" + "".join(f"{decision[a] / decision['baseline']:14.2f}"
                                            for a in agents))
    print(f"  decision = {' + '.join(DECISION)}; the paper's perception + planning: 20.6 s "
          f"per step (baseline here: {20.6 / decision['baseline']:.0f}x faster)")


if __name__ == "__main__":
    main()
