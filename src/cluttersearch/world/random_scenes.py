"""Random clutter scenes for evaluation: 5-12 objects drawn from the catalogue shapes (random
sizes) and from YCB models, placed densely (most touching) or sparsely (mostly apart).

Placement is rejection sampling of footprint discs: dense scenes pack objects into a small area
with discs that may overlap a little (touching objects), sparse ones spread them with a gap.
Everything is drawn from the given Generator: the same seed gives the same scene.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .scene import Scene, parse_scene

# YCB models whose convex decomposition is cheap (near-convex) or shared with the built-in scenes
YCB_MODELS = {
    "002_master_chef_can": (0.051, [40, 80, 160]),
    "003_cracker_box": (0.09, [196, 40, 32]),
    "004_sugar_box": (0.055, [230, 210, 80]),
    "005_tomato_soup_can": (0.034, [190, 40, 40]),
    "006_mustard_bottle": (0.05, [230, 200, 20]),
    "008_pudding_box": (0.075, [150, 90, 50]),
    "010_potted_meat_can": (0.055, [50, 70, 150]),
    "021_bleach_cleanser": (0.055, [230, 230, 240]),
    "036_wood_block": (0.06, [180, 140, 90]),
    "019_pitcher_base": (0.08, [60, 120, 200]),
}
REGION_DENSE = ((-0.17, 0.10), (-0.22, 0.22))
REGION_SPARSE = ((-0.2, 0.12), (-0.35, 0.35))


def _catalogue_object(rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    shape = str(rng.choice(["box", "cylinder", "bottle", "superquadric", "sphere"]))
    colour = [int(c) for c in rng.integers(30, 230, size=3)]
    if shape == "box":
        size = rng.uniform([0.04, 0.05, 0.05], [0.09, 0.14, 0.2])
        return {"shape": "box", "size": size.round(3).tolist(), "color": colour}, float(
            np.hypot(*size[:2]) / 2)
    if shape == "cylinder":
        r = float(rng.uniform(0.025, 0.05))
        return {"shape": "cylinder", "radius": round(r, 3), "height": round(float(rng.uniform(
            0.06, 0.2)), 3), "color": colour}, r
    if shape == "bottle":
        r = float(rng.uniform(0.025, 0.045))
        return {"shape": "bottle", "radius": round(r, 3), "height": round(float(rng.uniform(
            0.14, 0.24)), 3), "neck_radius": round(r * 0.4, 3), "neck_height": 0.05,
            "color": colour}, r
    if shape == "sphere":
        r = float(rng.uniform(0.025, 0.045))
        return {"shape": "sphere", "radius": round(r, 3), "color": colour}, r
    axes = rng.uniform([0.025, 0.025, 0.03], [0.05, 0.05, 0.07])
    return {"shape": "superquadric", "size": axes.round(3).tolist(),
            "exponents": rng.uniform(0.3, 1.0, size=2).round(2).tolist(), "color": colour}, float(
        max(axes[:2]))


def random_scene(rng: np.random.Generator, dense: bool, name: str,
                 count: tuple[int, int] = (5, 12)) -> Scene:
    """A random scene with the softball target and count[0]..count[1] other objects."""
    n = int(rng.integers(count[0], count[1] + 1))
    region = REGION_DENSE if dense else REGION_SPARSE
    placed: list[tuple[float, float, float]] = []
    objects = []
    specs = []
    for _ in range(n):
        if rng.random() < 0.6:
            model = str(rng.choice(sorted(YCB_MODELS)))
            radius, colour = YCB_MODELS[model]
            specs.append(({"mesh": f"ycb:{model}", "color": colour}, radius))
        else:
            specs.append(_catalogue_object(rng))
    specs.append(({"mesh": "ycb:054_softball", "color": [200, 225, 76]}, 0.048))
    for spec, radius in specs:
        for _ in range(200):
            x = rng.uniform(*region[0])
            y = rng.uniform(*region[1])
            ok = True
            for px, py, pr in placed:
                gap = np.hypot(x - px, y - py) - radius - pr
                if (dense and gap < -0.01) or (not dense and gap < 0.03):
                    ok = False
                    break
            if ok:
                placed.append((x, y, radius))
                objects.append({**spec, "position": [round(x, 3), round(y, 3)],
                                "yaw": round(float(rng.uniform(-180, 180)), 1)})
                break
    target = objects.pop() if objects and objects[-1].get("mesh") == "ycb:054_softball" else {
        **specs[-1][0], "position": [0.0, 0.0]}
    data = {"format": 1, "name": name,
            "description": f"random {'dense' if dense else 'sparse'} clutter",
            "target": target, "objects": objects}
    return parse_scene(data, f"<random {name}>")


def random_scenes(rng: np.random.Generator, count: int,
                  name: str = "random{i:02d}-{kind}") -> list[Scene]:
    """count random scenes drawn in turn from rng, dense for even i and sparse for odd i; each
    named by formatting `name` with i and kind ("dense" or "sparse")."""
    kinds = ("dense", "sparse")
    return [random_scene(rng, i % 2 == 0, name.format(i=i, kind=kinds[i % 2]))
            for i in range(count)]
