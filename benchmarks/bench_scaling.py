"""How one decision's cost grows with the number of objects: random dense scenes of 5, 10, 20
and 30 objects (world/generate.py's draw, settled, not checked for a hidden target), one
decision of each agent on each scene's first frame, time per stage.

    python benchmarks/bench_scaling.py [--counts 5 10 20 30] [--scenes 3] [--agents baseline full]
        [--png docs/scaling.png]

Prints the median seconds per stage for each object count, and each stage's growth exponent:
the slope of log(time) against log(objects placed), fitted over every decision (1 = linear).
The reference is the same agent on the smallest scenes of the same run.
"""

from __future__ import annotations

import argparse

import numpy as np

from cluttersearch.agent import make_agent
from cluttersearch.world.generate import draw
from cluttersearch.world.scene import SceneError, parse_scene
from cluttersearch.world.sim import SimulationUnstable, SimWorld

STAGES = ["segment", "map", "track", "memory", "complete", "shadows", "plan"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--counts", type=int, nargs="+", default=[5, 10, 20, 30])
    parser.add_argument("--scenes", type=int, default=3, help="scenes per object count")
    parser.add_argument("--agents", nargs="+", default=["baseline", "full"])
    parser.add_argument("--png", default=None, help="also plot the table here")
    args = parser.parse_args()
    rows = []  # (agent, count asked, objects placed, timing)
    warm = True
    for count in args.counts:
        for k in range(args.scenes):
            scene = parse_scene(draw(np.random.default_rng([count, k]), "dense",
                                     f"scaling-{count}-{k}", objects=count))
            try:
                world = SimWorld(scene, np.random.default_rng(k), depth_noise="none")
            except (SceneError, SimulationUnstable) as exc:
                print(f"{count} objects, scene {k}: left out ({exc})")
                continue
            observation = world.observe()
            placed = len(scene.objects) + 1
            for agent_name in args.agents:
                agent = make_agent(agent_name, scene.workspace, world.robot)
                if warm:  # numba and onnxruntime compile on first use
                    agent.act(observation, np.random.default_rng(0))
                    agent.reset()
                decision = agent.act(observation, np.random.default_rng(0))
                rows.append((agent_name, count, placed, decision.timing_s))
                print(f"{agent_name:9s} {count:2d} asked, {placed:2d} objects: "
                      + " ".join(f"{s}={decision.timing_s.get(s, 0.0):.3f}" for s in STAGES
                                 if s in decision.timing_s), flush=True)
            warm = False
            world.close()
    print("\nmedian seconds per decision stage; exponent: slope of log time vs log objects")
    results = {}
    for agent_name in args.agents:
        mine = [r for r in rows if r[0] == agent_name]
        stages = [s for s in STAGES if any(s in r[3] for r in mine)] + ["decision"]
        print(f"\n{agent_name}: objects " + " ".join(f"{c:>7d}" for c in args.counts)
              + "   exponent  x vs smallest")
        for stage in stages:
            def value(r, stage=stage):
                return sum(r[3].get(s, 0.0) for s in STAGES) if stage == "decision" else \
                    r[3].get(stage, 0.0)
            medians = [np.median([value(r) for r in mine if r[1] == c]) for c in args.counts]
            x = np.log([r[2] for r in mine])
            y = np.log([max(value(r), 1e-5) for r in mine])
            slope = float(np.polyfit(x, y, 1)[0])
            results[(agent_name, stage)] = (medians, slope)
            print(f"  {stage:10s}       " + " ".join(f"{m:7.3f}" for m in medians)
                  + f"   {slope:8.2f}  {medians[-1] / max(medians[0], 1e-9):8.1f}x")
    worst = max(results.items(), key=lambda kv: kv[1][1])
    print(f"\nsteepest stage: {worst[0][0]} {worst[0][1]}, exponent {worst[1][1]:.2f} "
          f"({'no stage grows faster than linearly' if worst[1][1] <= 1.1 else 'SUPER-LINEAR'})")
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(args.agents), figsize=(5.5 * len(args.agents), 4),
                                 squeeze=False)
        for ax, agent_name in zip(axes[0], args.agents, strict=True):
            for (name, stage), (medians, slope) in results.items():
                if name == agent_name:
                    ax.plot(args.counts, medians, "o-", label=f"{stage} ({slope:.2f})")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("objects asked for")
            ax.set_ylabel("median seconds per decision")
            ax.set_title(f"{agent_name} (growth exponent)")
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.png, dpi=90)
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
