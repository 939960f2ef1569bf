"""Random scene files over the reachable table, checked in simulation (`scene generate`).

A generated scene has 5-15 objects (YCB models with cheap convex decompositions and catalogue
shapes of random size) and the YCB softball as the target. Sparse scenes spread the objects
over x in [-0.30, 0.22], y in [-0.32, 0.32] with at least 3 cm between footprints; dense ones
grow a cluster from one object, each new object set against one already placed (-2 to +1 mm
between footprint discs, less 8 mm for each box, whose disc overstates its sides), so that most
touch. The target is put behind an object as
seen from the camera. Every draw is then built and settled in MuJoCo and kept only if: it
settles on the table, no target pixel shows in the first frame (rendered, not assumed), every
object is within reach of an arm (IK, hand pointing down, 10 cm above the table) and, for
dense scenes, at least half of the objects touch another within 3 mm. A draw that fails is
replaced by the next attempt; the file says which seed and attempt made it. Everything is
drawn from `numpy.random.default_rng([seed, attempt])`: the same seed gives the same file.

Palettes: "v2" (the default) redraws any catalogue colour that could pass for the target's
(`ColorTargetDetector.near_band`: its hue within 10 degrees of the detector's band), so that a
generated scene keeps its promise of one target; "v1" keeps the colours as first drawn (the
random-v1 benchmark's files, reproducible). `distractors` adds that many catalogue objects in
the target's colour band on purpose (look-alikes), for a benchmark of robustness to them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .random_scenes import YCB_MODELS, _catalogue_object
from .scene import DEFAULT_CAMERA_POSITION, Scene, SceneError, parse_scene

REGION = ((-0.30, 0.22), (-0.32, 0.32))
CLUSTER_CENTRE = ((-0.15, 0.05), (-0.15, 0.15))
OBJECTS = (5, 15)
SPARSE_GAP = 0.03
DENSE_GAP = (-0.002, 0.001)  # between footprints, after the boxes' slack below
BOX_SLACK = 0.008  # metres: how much a bounding disc overstates a box's side, on average
BOXY_YCB = {"003_cracker_box", "004_sugar_box", "008_pudding_box", "010_potted_meat_can",
            "036_wood_block"}
TARGET_GAP = (0.0, 0.005)  # the ball squeezed between objects rolls away
TARGET = ({"name": "softball", "mesh": "ycb:054_softball", "color": [200, 225, 76]}, 0.048)
MAX_ATTEMPTS = 40
OCCLUDER_HEIGHT = 0.16  # metres: tall enough to hide the 9.5 cm softball from the oblique camera
OCCLUDER_RADIUS = 0.045  # metres: footprint radius wide enough to cover it
YCB_HEIGHTS = {"002_master_chef_can": 0.14, "003_cracker_box": 0.21, "004_sugar_box": 0.175,
               "005_tomato_soup_can": 0.10, "006_mustard_bottle": 0.19,
               "008_pudding_box": 0.035, "010_potted_meat_can": 0.08,
               "021_bleach_cleanser": 0.25, "036_wood_block": 0.20, "019_pitcher_base": 0.24}
DENSITIES = ("sparse", "dense")
PALETTES = ("v1", "v2")
LOOKALIKE_HUE = (62.0, 90.0)  # degrees: distractor colours, inside the detector's band
LOOKALIKE_SATURATION = (0.5, 0.85)
LOOKALIKE_VALUE = (0.65, 0.9)


def lookalike_colour(rng: np.random.Generator) -> list[int]:
    """(3,) RGB 0-255 drawn inside the target detector's colour band."""
    import colorsys

    h = rng.uniform(*LOOKALIKE_HUE) / 360.0
    rgb = colorsys.hsv_to_rgb(h, rng.uniform(*LOOKALIKE_SATURATION), rng.uniform(*LOOKALIKE_VALUE))
    return [int(round(c * 255)) for c in rgb]


def clutter_colour(rng: np.random.Generator, max_draws: int = 100) -> list[int]:
    """(3,) RGB 0-255 drawn like the catalogue's colours, redrawn while it is near the
    target detector's band."""
    from ..perception.target import ColorTargetDetector

    detector = ColorTargetDetector()
    for _ in range(max_draws):
        colour = [int(c) for c in rng.integers(30, 230, size=3)]
        if not detector.near_band(colour):
            return colour
    return [60, 60, 200]  # not reached in practice: most draws are far from the band


class GenerationFailed(RuntimeError):
    pass


@dataclass
class Generated:
    """A kept scene: its TOML data, the parsed Scene, the attempt that made it and what the
    checks measured."""

    data: dict[str, Any]
    scene: Scene
    attempt: int
    touching: int
    objects: int


def _object(rng: np.random.Generator, palette: str = "v2") -> tuple[dict[str, Any], float]:
    if rng.random() < 0.6:
        model = str(rng.choice(sorted(YCB_MODELS)))
        radius, colour = YCB_MODELS[model]
        return {"mesh": f"ycb:{model}", "color": list(colour)}, radius
    spec, r = _catalogue_object(rng)
    if palette == "v2":
        from ..perception.target import ColorTargetDetector

        if ColorTargetDetector().near_band(spec["color"]):
            spec["color"] = clutter_colour(rng)
    return spec, r


def _lookalike(rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    spec, r = _catalogue_object(rng)
    spec["color"] = lookalike_colour(rng)
    return spec, r


def _slack(spec: dict[str, Any]) -> float:
    """How far a neighbour may overlap this object's bounding disc and still only touch it."""
    if "mesh" in spec:
        return BOX_SLACK if spec["mesh"].removeprefix("ycb:") in BOXY_YCB else 0.0
    return BOX_SLACK if spec.get("shape") == "box" else 0.0


def _height(spec: dict[str, Any]) -> float:
    """Approximate standing height of an object spec, metres."""
    if "mesh" in spec:
        return YCB_HEIGHTS.get(spec["mesh"].removeprefix("ycb:"), 0.0)
    if "height" in spec:
        return float(spec["height"]) + float(spec.get("neck_height", 0.0))
    if "size" in spec:
        return float(spec["size"][2]) * (2.0 if spec["shape"] == "superquadric" else 1.0)
    return 2.0 * float(spec.get("radius", 0.0))


DENSE_FREE_GAP = DENSE_GAP[0] - 2 * BOX_SLACK  # metres: the least gap to any other disc


def set_against(rng: np.random.Generator, neighbour: tuple[float, float, float],
                neighbour_spec: dict[str, Any], spec: dict[str, Any], r: float,
                angle: float) -> tuple[float, float]:
    """x, y (metres) of an object (`spec`, bounding-disc radius r) set against a placed one
    (neighbour: x, y, radius) in direction `angle` (radians): its footprint DENSE_GAP from
    the neighbour's (drawn from rng), less each box's slack (the dense rule)."""
    px, py, pr = neighbour
    d = pr + r + rng.uniform(*DENSE_GAP) - _slack(spec) - _slack(neighbour_spec)
    return px + d * np.cos(angle), py + d * np.sin(angle)


def _free(x: float, y: float, r: float, placed, min_gap: float) -> bool:
    inside = (REGION[0][0] <= x <= REGION[0][1]) and (REGION[1][0] <= y <= REGION[1][1])
    return inside and all(np.hypot(x - px, y - py) - r - pr >= min_gap for px, py, pr in placed)


def draw(rng: np.random.Generator, density: str, name: str, objects: int | None = None,
         palette: str = "v2", distractors: int = 0) -> dict[str, Any]:
    """One draw of a scene's TOML data (not yet checked). objects: how many to try to place
    (default: drawn in OBJECTS); one that finds no free place is left out. palette: PALETTES;
    distractors: look-alike objects added to the drawn ones (module docstring)."""
    if density not in DENSITIES:
        raise ValueError(f"density {density!r}: expected one of {DENSITIES}")
    if palette not in PALETTES:
        raise ValueError(f"palette {palette!r}: expected one of {PALETTES}")
    if distractors < 0:
        raise ValueError(f"distractors {distractors}: expected 0 or more")
    dense = density == "dense"
    n = int(rng.integers(OBJECTS[0], OBJECTS[1] + 1)) if objects is None else int(objects)
    placed: list[tuple[float, float, float]] = []
    objects: list[dict[str, Any]] = []
    for k in range(n + distractors):
        spec, r = _lookalike(rng) if k >= n else _object(rng, palette)
        for _ in range(200):
            if dense and placed:
                k = int(rng.integers(len(placed)))
                angle = rng.uniform(-np.pi, np.pi)
                x, y = set_against(rng, placed[k], objects[k], spec, r, angle)
                ok = _free(x, y, r, placed, DENSE_FREE_GAP)
            elif dense:
                x, y = rng.uniform(*CLUSTER_CENTRE[0]), rng.uniform(*CLUSTER_CENTRE[1])
                ok = True
            else:
                x, y = rng.uniform(*REGION[0]), rng.uniform(*REGION[1])
                ok = _free(x, y, r, placed, SPARSE_GAP)
            if ok:
                placed.append((x, y, r))
                objects.append({**spec, "position": [round(float(x), 3), round(float(y), 3)],
                                "yaw": round(float(rng.uniform(-180, 180)), 1)})
                break
    # the target behind one object as seen from the camera
    target_spec, tr = TARGET
    camera = np.asarray(DEFAULT_CAMERA_POSITION[:2])
    target = None
    tall = [k for k, o in enumerate(objects)
            if _height(o) >= OCCLUDER_HEIGHT and placed[k][2] >= OCCLUDER_RADIUS] or list(
        range(len(objects)))
    for _ in range(200):
        px, py, pr = placed[tall[int(rng.integers(len(tall)))]]
        away = np.array([px, py]) - camera
        away /= np.linalg.norm(away)
        side = np.array([-away[1], away[0]]) * rng.uniform(-0.3, 0.3) * pr
        gap = rng.uniform(*TARGET_GAP) if dense else rng.uniform(0.0, 0.015)
        x, y = np.array([px, py]) + away * (pr + tr + gap) + side
        if _free(x, y, tr, placed, -0.002):
            target = {**target_spec, "position": [round(float(x), 3), round(float(y), 3)]}
            break
    if target is None:
        target = {**target_spec, "position": [round(float(REGION[0][0]), 3), 0.0]}
    looks = f", {distractors} look-alike distractors" if distractors else ""
    return {"format": 1, "name": name,
            "description": f"random {density} clutter, {len(objects)} objects{looks}",
            "target": target, "objects": objects}


def touching_objects(world, within: float = 0.003) -> set[int]:
    """Labels of the objects of a SimWorld that touch another object (within metres)."""
    import mujoco

    m, d = world.model, world.data
    geoms = [(g, label) for label, ids in world.collision_geoms().items() for g in ids]
    geoms.sort()  # geom order, as the pairs were always walked
    touching: set[int] = set()
    fromto = np.zeros(6)
    for i, (a, la) in enumerate(geoms):
        for b, lb in geoms[i + 1:]:
            if la == lb or {la, lb} <= touching:
                continue
            if mujoco.mj_geomDistance(m, d, a, b, within, fromto) < within:
                touching |= {la, lb}
    return touching


def check_draw(scene: Scene, density: str, palette: str = "v2") -> tuple[str | None, int]:
    """(why the draw is rejected or None, objects touching another): the playability checks
    (world.playable; from palette v2 on the target must also be reachable where it is
    grasped, not only 10 cm above the table), then, for dense scenes, enough contact."""
    from .playable import playability
    from .sim import SimulationUnstable, SimWorld

    try:
        world = SimWorld(scene, np.random.default_rng(0), depth_noise="none")
    except (SceneError, SimulationUnstable) as exc:
        return f"does not settle: {exc}", 0
    with world:
        problems = playability(scene, check_target_grasp=palette != "v1", world=world)
        if problems:
            return problems[0], 0
        touching = len(touching_objects(world))
    if density == "dense" and touching < (len(scene.objects) + 1) / 2:
        return f"only {touching} of {len(scene.objects) + 1} objects touch", touching
    return None, touching


def generate_scene(seed: int, density: str, name: str | None = None, palette: str = "v2",
                   distractors: int = 0) -> Generated:
    """The first draw of `seed` that passes every check (module docstring)."""
    name = name or f"{density}-{seed:04d}"
    reasons = []
    for attempt in range(MAX_ATTEMPTS):
        data = draw(np.random.default_rng([seed, attempt]), density, name, palette=palette,
                    distractors=distractors)
        scene = parse_scene(data, f"<generated {name}>")
        why, touching = check_draw(scene, density, palette)
        if why is None:
            data["description"] += f"; generated by seed {seed}, attempt {attempt}"
            if palette != "v1":  # random-v1's files stay as they were
                data["description"] += f", palette {palette}"
            return Generated(data, parse_scene(data, f"<generated {name}>"), attempt,
                             touching, len(scene.objects))
        reasons.append(why)
    raise GenerationFailed(f"seed {seed} ({density}): no draw passed in {MAX_ATTEMPTS} "
                           f"attempts (last: {reasons[-1]})")


def write_scene(generated: Generated, folder: Path) -> Path:
    import tomli_w

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{generated.data['name']}.toml"
    header = ("# generated by `cluttersearch scene generate` (cluttersearch.world.generate); "
              "an ordinary scene file: edit and share it\n")
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(header + tomli_w.dumps(generated.data))
    tmp.replace(path)
    return path
