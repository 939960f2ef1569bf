"""Pack a scene's objects toward its target until each one touches a neighbour.

Used to build the dense built-in scenes (D1-D3): every object, nearest the target first, is
slid in `step` metre steps straight toward the target's x, y until its convex parts would
overlap another object's by more than `overlap` metres, and stops there; rounds repeat until
nothing moves. The target stays put. Positions are rewritten in the TOML file in place
(comments and order kept); the settled scene is checked by tests/world/test_builtin_scenes.py.

    python tools/pack_scene.py src/cluttersearch/scenes/D1.toml [--overlap 0.001]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import mujoco
import numpy as np

from cluttersearch.world.builder import build_mjcf, place_objects
from cluttersearch.world.scene import Scene, load_scene


def pack(path: Path, overlap: float, step: float) -> dict[str, tuple[float, float]]:
    """New x, y (metres, world frame) of every non-target object of the scene at `path`."""
    scene = load_scene(path)
    return {o.name: xy for o, xy in zip(scene.objects, pack_scene(scene, overlap, step),
                                        strict=True)}


def pack_scene(scene: Scene, overlap: float = 0.001,
               step: float = 0.0005) -> list[tuple[float, float]]:
    """New x, y (metres, world frame) of each of `scene.objects` (the target's stays)."""
    placed = place_objects(scene, None)
    xml, assets = build_mjcf(scene, placed, scene.robot.build())
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    bodies = [model.body(o.body_name).id for o in placed]
    qadr = [model.jnt_qposadr[model.body_jntadr[b]] for b in bodies]
    geoms = {b: [g for g in range(model.ngeom) if model.geom_bodyid[g] == b
                 and model.geom_contype[g]] for b in bodies}
    mujoco.mj_kinematics(model, data)
    centre = data.qpos[qadr[0]:qadr[0] + 2].copy()  # the target is label 1
    fromto = np.zeros(6)

    def clearance(i: int) -> float:
        nearest = np.inf
        for j, other in enumerate(bodies):
            if j == i:
                continue
            for a in geoms[bodies[i]]:
                for b in geoms[other]:
                    nearest = min(nearest, mujoco.mj_geomDistance(model, data, a, b, 0.05,
                                                                   fromto))
        return nearest

    order = sorted(range(1, len(bodies)), key=lambda i: np.linalg.norm(
        data.qpos[qadr[i]:qadr[i] + 2] - centre))
    for _ in range(50):
        moved = False
        for i in order:
            while True:
                xy = data.qpos[qadr[i]:qadr[i] + 2].copy()
                towards = centre - xy
                if np.linalg.norm(towards) < step:
                    break
                data.qpos[qadr[i]:qadr[i] + 2] = xy + step * towards / np.linalg.norm(towards)
                mujoco.mj_kinematics(model, data)
                if clearance(i) < -overlap:
                    data.qpos[qadr[i]:qadr[i] + 2] = xy
                    mujoco.mj_kinematics(model, data)
                    break
                moved = True
        if not moved:
            break
    return [(float(data.qpos[qadr[i]]), float(data.qpos[qadr[i] + 1]))
            for i in range(1, len(placed))]


def rewrite(path: Path, positions: dict[str, tuple[float, float]]) -> None:
    """Replace each named object's `position = [x, y]` line in the TOML text."""
    text = path.read_text()
    blocks = re.split(r"(?m)^(?=\[\[objects\]\]|\[target\])", text)
    for k, block in enumerate(blocks):
        name = re.search(r'(?m)^name\s*=\s*"([^"]+)"', block)
        if block.startswith("[[objects]]") and name and name.group(1) in positions:
            x, y = positions[name.group(1)]
            blocks[k] = re.sub(r"(?m)^position\s*=\s*\[[^\]]*\]",
                               f"position = [{x:.4f}, {y:.4f}]", block, count=1)
    path.write_text("".join(blocks))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", type=Path)
    parser.add_argument("--overlap", type=float, default=0.001, help="metres (default 1 mm)")
    parser.add_argument("--step", type=float, default=0.0005, help="metres (default 0.5 mm)")
    args = parser.parse_args()
    positions = pack(args.scene, args.overlap, args.step)
    rewrite(args.scene, positions)
    for name, (x, y) in positions.items():
        print(f"{name}: {x:.4f}, {y:.4f}")


if __name__ == "__main__":
    main()
