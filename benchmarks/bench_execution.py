"""Simulated execution of an action: MuJoCo's sleeping bodies against the awake reference.

    python benchmarks/bench_execution.py [--scene D1] [--seeds 0 1 2] [--agent baseline]
    python benchmarks/bench_execution.py --free-speed 1.0 --against 0.5
    python benchmarks/bench_execution.py --free-speed 1.0 --fast-segments clear

Each seed's episode runs twice in this process, with `physics="sleep"` (the default) and
`physics="awake"` (every body simulated at every step, the physics before 0.2.0); the report
gives the median wall seconds of one action's execution (`timing_s.execute`: the hand's
segments, the recovery after a failed target Pick, and the settle) for each, their ratio, and
MuJoCo's cost per step in the settled scene. The two physics give different (equally valid)
trajectories, so the episodes differ after the first contact; whether successes and actions
differ is measured on a development campaign (docs/benchmarks.md), not here.
Absolute times are this machine's; the ratio is the figure.

With --free-speed F the two runs of each seed differ instead in the arm's speed in free space
(`execution.free_speed_fraction`: the approach and the way home, as a share of the joint speed
limits): F against the reference --against (default 0.5, the speed before 0.7.0), both with
sleeping physics. The F run checks stalls per segment (`execution.stall_checks = "segment"`)
and speeds up the segments --fast-segments names (`execution.fast_segments`, default "free";
"clear" marks the approach with `planner.clear_margin` --clear-margin, default 0.05 m);
the reference runs with the defaults.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimWorld


def step_cost(scene, physics: str, steps: int = 2000) -> float:
    """Seconds per mj_step in the settled scene, arm parked."""
    with SimWorld(scene, np.random.default_rng(0), physics=physics) as world:
        for _ in range(200):  # let resting bodies fall asleep
            mujoco.mj_step(world.model, world.data)
        t = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(world.model, world.data)
        return (time.perf_counter() - t) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="D1")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--agent", default="baseline")
    parser.add_argument("--free-speed", type=float, default=None, metavar="F")
    parser.add_argument("--against", type=float, default=0.5, metavar="F")
    parser.add_argument("--fast-segments", default="free", choices=["free", "home", "clear"])
    parser.add_argument("--clear-margin", type=float, default=0.05, metavar="M")
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    run_sim_episode(scene, args.agent, seed=99, max_actions=1)  # warm-up: numba, caches
    if args.free_speed is not None:
        compare_free_speed(scene, args)
        return
    execute: dict[str, list[float]] = {"awake": [], "sleep": []}
    for seed in args.seeds:
        for physics in execute:
            record = run_sim_episode(scene, args.agent, seed=seed, physics=physics)
            execute[physics] += [s["timing_s"]["execute"] for s in record["steps"]]
            print(f"{physics:5s} seed {seed}: success={record['success']} "
                  f"actions={record['actions']} sim {record['sim_time_s']:.1f} s")
    med = {k: float(np.median(v)) for k, v in execute.items()}
    cost = {k: step_cost(scene, k) for k in execute}
    print(f"\nscene {scene.name}, agent {args.agent}, seeds {args.seeds} "
          f"(actions: awake {len(execute['awake'])}, sleep {len(execute['sleep'])})")
    print(f"  execute per action, median: awake {med['awake']:.3f} s, sleep {med['sleep']:.3f}"
          f" s; awake / sleep = {med['awake'] / med['sleep']:.1f}x")
    print(f"  mj_step, settled scene: awake {cost['awake'] * 1e3:.3f} ms, sleep "
          f"{cost['sleep'] * 1e3:.3f} ms; {cost['awake'] / cost['sleep']:.1f}x")


def compare_free_speed(scene, args) -> None:
    from dataclasses import replace

    from cluttersearch.agent import AgentConfig
    from cluttersearch.planning.planner import PlannerConfig
    from cluttersearch.robot.model import ExecutionConfig

    runs = {"new": args.free_speed, "reference": args.against}
    execute: dict[str, list[float]] = {k: [] for k in runs}
    sim_s: dict[str, float] = {k: 0.0 for k in runs}
    fast = replace(AgentConfig(), execution=ExecutionConfig(
        args.free_speed, stall_checks="segment", fast_segments=args.fast_segments),
        planner=replace(PlannerConfig(), clear_margin=args.clear_margin
                        if args.fast_segments == "clear" else None))
    for seed in args.seeds:
        for name, fraction in runs.items():
            config = (fast if name == "new"
                      else replace(AgentConfig(), execution=ExecutionConfig(fraction)))
            record = run_sim_episode(scene, args.agent, seed=seed, config=config)
            execute[name] += [s["timing_s"]["execute"] for s in record["steps"]]
            sim_s[name] += record["sim_time_s"]
            print(f"free speed {fraction:.2f} seed {seed}: success={record['success']} "
                  f"actions={record['actions']} sim {record['sim_time_s']:.1f} s")
    med = {k: float(np.median(v)) for k, v in execute.items()}
    print(f"\nscene {scene.name}, agent {args.agent}, seeds {args.seeds} (actions: "
          f"{len(execute['new'])} at {args.free_speed} ({args.fast_segments}), "
          f"{len(execute['reference'])} at {args.against})")
    print(f"  execute per action, median: {args.free_speed} {med['new']:.3f} s, "
          f"{args.against} {med['reference']:.3f} s; ratio {med['reference'] / med['new']:.2f}x")
    print(f"  simulated seconds per action: {sim_s['new'] / max(1, len(execute['new'])):.2f} "
          f"against {sim_s['reference'] / max(1, len(execute['reference'])):.2f}")


if __name__ == "__main__":
    main()
