"""Episodes per hour: the local process pool against Ray with 1 and 2 workers, the same
episodes (baseline, a few seeds of one scene), on this machine; Ray's overhead per episode
as the ratio to the local pool with as many workers, in the same run.

    python benchmarks/bench_campaign.py [--scene C1] [--seeds 6] [--marginal]

--marginal also runs twice the seeds and reports each backend's marginal seconds per
episode, (T(2N) - T(N)) / N, which leaves out what a campaign pays once (Ray's start, the
workers' first imports): the per-episode overhead.

Needs `pip install -e '.[distributed]'` for the Ray rows.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from cluttersearch.experiments.campaign import run_campaign


def timed(backend: str, workers: int, scene: str, seeds: list[int]) -> float:
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        run_campaign(["baseline"], [scene], seeds, Path(out), workers=workers,
                     backend=backend, progress=lambda message: None)
        return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default="C1")
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--marginal", action="store_true",
                        help="also run 2 x seeds: marginal seconds per episode")
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    timed("local", 1, args.scene, seeds[:1])  # warm-up: numba caches, meshes, seed tables
    rows = {}
    for backend, workers in (("local", 1), ("local", 2), ("ray", 1), ("ray", 2)):
        try:
            rows[(backend, workers)] = timed(backend, workers, args.scene, seeds)
        except ImportError as exc:
            print(f"{backend} x{workers}: skipped ({exc})")
    print(f"{len(seeds)} baseline episodes of {args.scene}; wall seconds, episodes per hour, "
          "ratio to the local pool with as many workers:")
    for (backend, workers), seconds in rows.items():
        ratio = seconds / rows[("local", workers)]
        print(f"  {backend:5s} x{workers}: {seconds:6.1f} s  {3600 * len(seeds) / seconds:6.0f} "
              f"per hour  {ratio:.2f}x")
    if not args.marginal:
        return
    doubled = list(range(2 * args.seeds))
    marginal = {}
    for (backend, workers), seconds in rows.items():
        longer = timed(backend, workers, args.scene, doubled)
        marginal[(backend, workers)] = (longer - seconds) / args.seeds
        print(f"  {backend:5s} x{workers}: {len(doubled)} episodes {longer:6.1f} s")
    print("marginal seconds per episode, (T(2N) - T(N)) / N, and the ratio to the local pool:")
    for (backend, workers), per in marginal.items():
        print(f"  {backend:5s} x{workers}: {per:6.2f} s  {per / marginal[('local', workers)]:.2f}x")


if __name__ == "__main__":
    main()
