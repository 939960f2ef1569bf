"""Replay one episode and say, for each decision whose frame hides the target, which object
hides it (the simulator's truth: the object blamed for most of the shadow voxels holding the
ball), that object's share of the selectable shadow, the planner's candidates on it by
primitive, and, when the step moved another object, why its best candidates were not taken
(the planner's own feasibility check). How docs/decision-layer.md, "Why the pre-registered
goal is missed", read completion C2 seed 1; for a visible target the planner's notes say why
it was not picked.

    python tools/occluder_trace.py C2 completion 1 [--best 4]
    python tools/occluder_trace.py runs/dev/scenes/dense-8003.toml completion 0 \
        --set planner.sensed_prisms=true --set planner.target_clearance=seen

--set KEY=VALUE takes any setting of `cluttersearch config`, as the commands do.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from cluttersearch.agent import AgentConfig
from cluttersearch.config import parse_assignments, with_settings
from cluttersearch.experiments import episode as episodes
from cluttersearch.experiments.mechanisms import target_occluder
from cluttersearch.planning.selection import MIN_SHADOW_Z
from cluttersearch.world.scene import find_scene, load_scene


def occluder_of_target(decision, observation) -> tuple[int, np.ndarray]:
    """(the object hiding most of the true target, 0 when none, as the mechanism counters
    find it; (S,) bool, the selectable shadow voxels)."""
    grid, shadows = decision.belief.grid, decision.shadows
    index = grid.index_of(observation.ground_truth_target_points)
    index = np.unique(index[grid.inside(index)], axis=0)
    z = grid.centers(shadows.voxels)[:, 2] if len(shadows.voxels) else np.zeros(0)
    selectable = (z >= MIN_SHADOW_Z) & (shadows.occluders > 0)
    return target_occluder(grid, shadows, selectable, index)[0], selectable


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene")
    parser.add_argument("agent")
    parser.add_argument("seed", type=int)
    parser.add_argument("--best", type=int, default=4, help="candidates on it to check")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting (cluttersearch config), repeatable")
    args = parser.parse_args()
    config = with_settings(AgentConfig(), parse_assignments(args.set), "--set")
    agents = []
    make_agent = episodes.make_agent

    def keep(*a, **k):
        agents.append(make_agent(*a, **k))
        return agents[-1]

    episodes.make_agent = keep  # the episode's agent, to ask its planner
    step = [0]

    def on_decision(decision, observation) -> None:
        step[0] += 1
        action = decision.action
        moved = action.object_label if action is not None else None
        if decision.belief.target_label:
            print(f"{step[0]:3d} target visible; action on {moved}: " + "; ".join(
                note[:160] for note in decision.plan.notes[:2]))
            return
        occluder, selectable = occluder_of_target(decision, observation)
        blamed = decision.shadows.occluders[selectable]
        share = float(np.mean(blamed == occluder)) if len(blamed) else 0.0
        on_it = [s for s in decision.plan.candidates if s.candidate.label == occluder]
        kinds = dict(Counter(s.candidate.primitive for s in on_it))
        print(f"{step[0]:3d} hidden behind {occluder} ({share:.2f} of the shadow; candidates "
              f"on it {kinds}); action on {moved}")
        if occluder and moved != occluder and on_it:
            occupied = (decision.belief.labels > 0).astype(np.uint8)
            for s in sorted(on_it, key=lambda s: -s.reward.total)[:args.best]:
                ok, why = agents[-1].planner._feasible(s.candidate, decision.belief, occupied)
                print(f"      {s.candidate.primitive} on {occluder}, estimate "
                      f"{s.reward.total:+.2f}: {'feasible' if ok else why}"[:200])

    record = episodes.run_sim_episode(load_scene(find_scene(args.scene)), args.agent,
                                      args.seed, config=config, on_decision=on_decision)
    print(f"{'success' if record['success'] else record['failure']} after "
          f"{record['actions']} actions")


if __name__ == "__main__":
    main()
