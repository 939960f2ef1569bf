"""Where the objects come to rest under other simulation settings: each scene and seed is
built (and settled) with the reference settings and with each candidate, and the report gives
the simulated seconds the first settle took, how many ran to its time limit, and how far the
objects rest from the reference's rest (the largest over a scene's objects, millimetres).

    python tools/settle_check.py --scenes runs/dev/dscenes/*.toml --seeds 3 \
        --candidate simulation.first_settle=sleep \
        --candidate simulation.first_settle=sleep,simulation.noslip_iterations=0

The reference is the simulation before 0.13.0 (render_samples 4, noslip 3, an awake first
settle) unless --reference names other settings the same way.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from cluttersearch.agent import AgentConfig
from cluttersearch.config import parse_assignments, with_settings
from cluttersearch.world.scene import SceneError, find_scene, load_scene
from cluttersearch.world.settings import SimulationConfig
from cluttersearch.world.sim import SETTLE_MAX_S, SimWorld

OLD = SimulationConfig(render_samples=4, noslip_iterations=3, first_settle="awake")


def parse(text: str, where: str) -> SimulationConfig:
    """"simulation.KEY=VALUE,..." -> OLD with those settings (checked as --set checks them)."""
    values = parse_assignments([item for item in text.split(",") if item], where)
    return with_settings(replace(AgentConfig(), simulation=OLD), values, where).simulation


def rests(scene, seed: int, config: SimulationConfig):
    """({object name: (3,) rest position, metres}, first settle's simulated seconds)."""
    with SimWorld(scene, np.random.default_rng(seed), renderer="raycast",
                  simulation=config) as world:
        return {s.name: np.asarray(s.position) for s in world.object_states()}, world.sim_time_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", required=True)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--reference", default="")
    parser.add_argument("--candidate", action="append", required=True)
    args = parser.parse_args()
    reference = parse(args.reference, "--reference")
    candidates = {text: parse(text, "--candidate") for text in args.candidate}
    settle = {name: [] for name in ["reference", *candidates]}
    moved = {name: [] for name in candidates}
    for path in args.scenes:
        scene = load_scene(find_scene(path))
        for seed in range(args.seeds):
            try:
                base, t = rests(scene, seed, reference)
            except SceneError as exc:
                print(f"{scene.name} seed {seed}: skipped ({exc})")
                continue
            settle["reference"].append(t)
            for text, config in candidates.items():
                try:
                    here, t = rests(scene, seed, config)
                except SceneError as exc:
                    print(f"{scene.name} seed {seed}, {text}: {exc}")
                    continue
                settle[text].append(t)
                moved[text].append(max(np.linalg.norm(here[k] - base[k]) for k in base))
    limit = SETTLE_MAX_S - 0.05
    for name, times in settle.items():
        t = np.array(times)
        line = (f"{name or 'reference'}: first settle median {np.median(t):.2f} simulated s, "
                f"{int(np.sum(t >= limit))} of {len(t)} at the time limit")
        if name in moved and moved[name]:
            d = 1000 * np.array(moved[name])
            line += f"; rest from the reference's median {np.median(d):.3f} mm, max {d.max():.3f}"
        print(line)


if __name__ == "__main__":
    main()
