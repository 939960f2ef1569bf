"""Compile (or load) every numba kernel before the first decision.

    python -m cluttersearch.warmup

numba compiles a kernel on its first call and caches the machine code beside the source;
on a fresh install the first decision would pay about 40 s of compilation (map 12 s,
planning 10 s, completion 8 s, shadows 4 s on D1) and, with the cache present, each later
process only loads it. This runs one action of the full system (segmentation, mapping,
memory, completion, shadows, planning, execution: every kernel any agent calls) on the
built-in scene A, writing nothing but numba's cache. `make install` runs it once per change
of the sources.
"""

from __future__ import annotations

import time


def warm_up() -> float:
    """Run one action of the full system on scene A; returns the seconds it took."""
    from .experiments.episode import run_sim_episode
    from .world.scene import find_scene, load_scene

    started = time.perf_counter()
    run_sim_episode(load_scene(find_scene("A")), "full", seed=0, max_actions=1)
    return time.perf_counter() - started


def main() -> None:
    print(f"compiled kernels ready ({warm_up():.1f} s)")


if __name__ == "__main__":
    main()
