"""Draw dense scenes like D1-D3 (the target boxed in) by a fixed rule, never by their figures.

    python tools/make_d_scenes.py --first-seed 29000 --out runs/dev/dscenes \
        --names devd1 devd2 devd3 devd4 devd5 devd6 devd7 devd8
    python tools/make_d_scenes.py --side --first-seed 39000 --out runs/dev/sscenes \
        --names devs1 devs2 devs3 devs4 devs5 devs6 devs7 devs8 devs9 devs10

`scene generate --density dense` puts the ball behind the cluster, where nothing touches it
(world/criteria.py `target_neighbours`: 0-1 objects within 1 cm, against 2-4 in D1-D3), so
such scenes do not pose D1-D3's problem: a ball boxed in, whose hidden room the completed
occluders can fill. Here each draw grows a dense cluster of 8-10 objects (world/generate.py's
objects, palette v2, and its dense rule: each new object set against one already placed)
around the ball instead: the first object is a tall one set against the ball on the camera's
side (within 30 degrees of the ray), the next three against the ball too, the rest against
any; the D scenes' jitter; then packed toward the target as D1-D3 were (tools/pack_scene.py:
every object slid toward the ball until it touches a neighbour). A draw is kept if 8-10
objects were placed, it passes every generated dense scene's checks (settles, target hidden
in the first frame, everything reachable, at least half of the objects touching) and, for
jitter seeds 0-4, the D scenes' promise: the target hidden and at least MIN_NEIGHBOURS
objects within BOXED_WITHIN of it. The first draws that pass are written under the given
names; each file says which seed made it. No agent runs here: the rule, not any agent's
figures, picks the scenes. --side draws the cluster toward one of the table's sides instead
(|y| 0.15-0.25 m, as D2 and D3 stand; devd's clusters stand within 0.15 m of the middle),
where the arms reach less far and pushes are cut short.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cluttersearch.world.criteria import BOXED_WITHIN, MIN_NEIGHBOURS, OBJECTS, target_neighbours
from cluttersearch.world.generate import (
    CLUSTER_CENTRE,
    DENSE_FREE_GAP,
    OCCLUDER_HEIGHT,
    OCCLUDER_RADIUS,
    TARGET,
    _free,
    _height,
    _object,
    check_draw,
    set_against,
)
from cluttersearch.world.scene import DEFAULT_CAMERA_POSITION, parse_scene
from cluttersearch.world.sim import SimulationUnstable, SimWorld

sys.path.insert(0, str(Path(__file__).parent))
from make_c_scenes import write_drawn  # noqa: E402
from pack_scene import pack_scene  # noqa: E402

JITTER = {"position": 0.003, "yaw": 3.0}  # as D1-D3
JITTER_SEEDS = range(5)
AGAINST_TARGET = 4  # objects set against the ball itself, the first in front of it
FRONT_ANGLE = np.radians(30.0)
SIDE_Y = (0.15, 0.25)  # metres: |y| of a cluster toward a side (--side; D2 0.22, D3 -0.20)


def draw_boxed(rng: np.random.Generator, name: str, n: int, side: bool = False) -> dict:
    """One draw of a scene's TOML data with the ball inside a dense cluster (not checked);
    side: the cluster's centre toward one of the table's sides (|y| in SIDE_Y, the side
    drawn), else within CLUSTER_CENTRE."""
    target_spec, tr = TARGET
    cx = rng.uniform(*CLUSTER_CENTRE[0])
    if side:
        cy = float(rng.choice([-1.0, 1.0])) * rng.uniform(*SIDE_Y)
    else:
        cy = rng.uniform(*CLUSTER_CENTRE[1])
    placed = [(cx, cy, tr)]
    specs: list[dict] = [target_spec]
    toward_camera = np.arctan2(DEFAULT_CAMERA_POSITION[1] - cy, DEFAULT_CAMERA_POSITION[0] - cx)
    objects = []
    for k in range(n):
        spec, r = _object(rng)
        for _ in range(50 if k == 0 else 0):  # a tall, wide occluder in front
            if _height(spec) >= OCCLUDER_HEIGHT and r >= OCCLUDER_RADIUS:
                break
            spec, r = _object(rng)
        for _ in range(200):
            j = 0 if k < AGAINST_TARGET else int(rng.integers(len(placed)))
            angle = (toward_camera + rng.uniform(-FRONT_ANGLE, FRONT_ANGLE) if k == 0
                     else rng.uniform(-np.pi, np.pi))
            x, y = set_against(rng, placed[j], specs[j], spec, r, angle)
            if _free(x, y, r, placed, DENSE_FREE_GAP):
                placed.append((x, y, r))
                specs.append(spec)
                objects.append({**spec, "position": [round(float(x), 3), round(float(y), 3)],
                                "yaw": round(float(rng.uniform(-180, 180)), 1)})
                break
    return {"format": 1, "name": name, "description": "",
            "target": {**target_spec, "position": [round(float(cx), 3), round(float(cy), 3)]},
            "objects": objects}


def boxed_in_problems(scene) -> list[str]:
    """What `scene` misses of the D scenes' promise over JITTER_SEEDS (empty: it keeps it)."""
    from cluttersearch.world.scene import SceneError

    problems = []
    for seed in JITTER_SEEDS:
        try:
            world = SimWorld(scene, np.random.default_rng(seed), depth_noise="none")
        except (SceneError, SimulationUnstable) as exc:
            return [f"jitter seed {seed}: does not settle: {exc}"]
        with world:
            shown = int(np.count_nonzero(world.observe().ground_truth_labels
                                         == world.target_label))
            near = target_neighbours(world, BOXED_WITHIN)
        if shown:
            problems.append(f"jitter seed {seed}: {shown} target pixels in view")
        if len(near) < MIN_NEIGHBOURS:
            problems.append(f"jitter seed {seed}: {len(near)} objects within "
                            f"{BOXED_WITHIN * 100:.0f} cm of the target")
    return problems


def try_seed(seed: int, name: str, side: bool = False) -> tuple[dict | None, str]:
    rng = np.random.default_rng(seed)
    data = draw_boxed(rng, name, int(rng.integers(OBJECTS[0], OBJECTS[1] + 1)), side)
    if len(data["objects"]) < OBJECTS[0]:
        return None, f"only {len(data['objects'])} objects placed"
    data["jitter"] = dict(JITTER)
    scene = parse_scene(data, f"<{name} from seed {seed}>")
    for obj, (x, y) in zip(data["objects"], pack_scene(scene), strict=True):
        obj["position"] = [round(x, 4), round(y, 4)]
    scene = parse_scene(data, f"<{name} from seed {seed}, packed>")
    why, _ = check_draw(scene, "dense")
    if why:
        return None, why
    problems = boxed_in_problems(scene)
    if problems:
        return None, "; ".join(problems)
    return data, ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=29000)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--names", nargs="+", required=True)
    parser.add_argument("--side", action="store_true",
                        help="the cluster toward one of the table's sides (|y| 0.15-0.25 m, "
                        "as D2 and D3), where pushes meet the arms' reach")
    args = parser.parse_args()
    where = " toward the table's side" if args.side else ""
    flag = " --side" if args.side else ""
    write_drawn(lambda seed, name: try_seed(seed, name, args.side), args.first_seed, args.out,
                args.names, lambda data, seed: (
                    f"Dense clutter{where}, {len(data['objects'])} objects packed toward the "
                    f"target, which is hidden and boxed in (tools/make_d_scenes.py{flag}, "
                    f"seed {seed})."), "tools/make_d_scenes.py")


if __name__ == "__main__":
    main()
