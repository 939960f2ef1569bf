"""Draw the C scenes (arbitrary sparse clutter) by a fixed rule, never by their figures.

    python tools/make_c_scenes.py [--first-seed 9000] [--out src/cluttersearch/scenes]

For seeds from --first-seed on, each draw is a sparse generated scene (world/generate.py,
palette v2) with 8-10 objects, the built-in scenes' jitter, checked as every generated scene
(settles, target hidden, everything reachable) and then against the C scenes' promise for
every jitter seed 0-9 (world/criteria.py: 8-10 objects at least 2 cm apart, at least three
that could hide the ball, the target behind one that does not cast the largest shadow). The
first three draws that pass become C1, C2, C3; each file says which seed made it. No agent
runs here: the rule, not any agent's figures, picks the scenes.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cluttersearch.world.criteria import OBJECTS, meets_sparse_clutter
from cluttersearch.world.generate import check_draw, draw
from cluttersearch.world.scene import parse_scene

JITTER = {"position": 0.005, "yaw": 3.0}
JITTER_SEEDS = range(10)


def try_seed(seed: int, name: str) -> tuple[dict | None, str]:
    rng = np.random.default_rng(seed)
    data = draw(rng, "sparse", name, objects=int(rng.integers(OBJECTS[0], OBJECTS[1] + 1)))
    data["jitter"] = dict(JITTER)
    scene = parse_scene(data, f"<{name} from seed {seed}>")
    why, _ = check_draw(scene, "sparse")
    if why:
        return None, why
    for jitter_seed in JITTER_SEEDS:
        problems = meets_sparse_clutter(scene, jitter_seed)
        if problems:
            return None, f"jitter seed {jitter_seed}: {'; '.join(problems)}"
    return data, ""


def write_drawn(try_seed: Callable[[int, str], tuple[dict | None, str]], first_seed: int,
                out: Path, names: list[str], describe: Callable[[dict, int], str],
                tool: str) -> None:
    """For each name, the first seed from first_seed on whose draw passes (`try_seed`),
    written to OUT/NAME.toml with `describe(data, seed)` as its description."""
    import tomli_w

    seed = first_seed
    for name in names:
        while True:
            data, why = try_seed(seed, name)
            if data is not None:
                break
            print(f"seed {seed}: {why}", flush=True)
            seed += 1
        data["description"] = describe(data, seed)
        path = out / f"{name}.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"# drawn by {tool}; an ordinary scene file\n" + tomli_w.dumps(data))
        print(f"{path}: seed {seed}, {len(data['objects'])} objects", flush=True)
        seed += 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=9000)
    parser.add_argument("--out", type=Path, default=Path("src/cluttersearch/scenes"))
    parser.add_argument("--names", nargs="+", default=["C1", "C2", "C3"])
    args = parser.parse_args()
    write_drawn(try_seed, args.first_seed, args.out, args.names, lambda data, seed: (
        f"Arbitrary sparse clutter: {len(data['objects'])} objects with space between them, "
        "at least three whose shadows could hide the ball, the target behind one that does "
        f"not cast the largest shadow (tools/make_c_scenes.py, seed {seed})."),
        "tools/make_c_scenes.py")


if __name__ == "__main__":
    main()
