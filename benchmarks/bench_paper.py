"""The paper's campaign, this code against a reference commit in the same run: wall time,
episodes an hour per worker, their ratio, and whether the two take the same steps.

    python benchmarks/bench_paper.py --against v0.12.0 [--seeds 10] [--workers 2]
        [--set KEY=VALUE ...] [--out runs/bench/paper-vs]

Each code runs `cluttersearch paper` (the eight scenes, every agent, seeds 0..N-1) in a
process of its own: this checkout's, then the reference's from a temporary git worktree of
--against (its own code and scripts), with the numba caches warmed first for both. --set
goes to this code's run only (a candidate setting against the reference's defaults). The
report compares each episode's steps (primitive, object and arm) between the two, so a
speed-up that changes nothing says so. Absolute times are this machine's; run it with
nothing else on the cores. Results go under --out (this code's campaign in `new/`, the
reference's in `reference/`); nothing is written elsewhere but the temporary worktree.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cluttersearch.experiments.records import read_record

ROOT = Path(__file__).resolve().parents[1]


def run_paper(src: Path, out: Path, seeds: int, workers: int, settings: list[str]) -> float:
    """Wall seconds of `cluttersearch paper` with the package at `src` (its numba caches
    warmed first, outside the timing)."""
    env = dict(os.environ, PYTHONPATH=str(src), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    subprocess.run([sys.executable, "-m", "cluttersearch.warmup"], env=env, check=True,
                   capture_output=True)
    command = [sys.executable, "-m", "cluttersearch.cli", "paper", "--seeds", str(seeds),
               "--workers", str(workers), "--out", str(out)]
    for setting in settings:
        command += ["--set", setting]
    started = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


def steps_of(root: Path) -> dict[tuple[str, str, int], list[tuple]]:
    """(agent, scene, seed) -> the episode's steps as (primitive, object, arm)."""
    out = {}
    for path in root.rglob("episode.json"):
        record = read_record(path)  # checked; None when unfinished
        if record is not None:
            out[(record["agent"], record["scene"], record["seed"])] = [
                (s["primitive"], s["object_id"], s["arm"]) for s in record["steps"]]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, metavar="REV",
                        help="the reference: a git commit or tag of this repository")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting for this code's run only")
    parser.add_argument("--out", type=Path, default=Path("runs/bench/paper-vs"))
    args = parser.parse_args()
    if args.seeds < 1 or args.workers < 1:
        parser.error("--seeds and --workers must be at least 1")
    for name in ("new", "reference"):
        if (args.out / name).exists():
            parser.error(f"{args.out / name} exists: name another --out (results already "
                         "written are not replaced)")
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "reference"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree),
                        args.against], check=True)
        try:
            new_s = run_paper(ROOT / "src", args.out / "new", args.seeds, args.workers,
                              args.set)
            ref_s = run_paper(tree / "src", args.out / "reference", args.seeds, args.workers,
                              [])
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tree)], check=False)
    new, ref = steps_of(args.out / "new"), steps_of(args.out / "reference")
    same = sum(new[k] == ref.get(k) for k in new)
    episodes = len(new)
    print(f"the paper's campaign, seeds 0-{args.seeds - 1}, {args.workers} workers, "
          f"{episodes} episodes ({' '.join(args.set) or 'defaults'} against {args.against}):")
    for name, seconds, n in (("this code", new_s, len(new)), (args.against, ref_s, len(ref))):
        rate = n / (seconds / 3600) / args.workers
        print(f"  {name:>12}: {seconds / 60:5.1f} min, {rate:5.0f} episodes an hour per worker")
    print(f"  ratio (reference / this code): {ref_s / new_s:.2f}x")
    print(f"  the same steps in {same} of {episodes} episodes")


if __name__ == "__main__":
    main()
