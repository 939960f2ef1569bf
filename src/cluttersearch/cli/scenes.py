"""`scene check`, `scene generate`, `scene render`, `target hue` and `robot reach`."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def cmd_scene_check(paths: list[str], simulate: bool = True) -> int:
    """Validate each file, load every mesh it names, warn when the parked robot hides part of
    the table from the camera, and (simulate) check in simulation that the scene can be
    played (world.playable). Exit 1 when any file has a problem."""
    from ..world.playable import playability, static_playability
    from ..world.scene import SceneError, check_meshes, load_scene
    from ..world.sim import scene_robot_hidden_share

    bad = 0
    for path in paths:
        try:
            scene = load_scene(path)
            problems = check_meshes(scene)
            if problems:
                raise SceneError(problems)
        except SceneError as exc:
            bad += 1
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            continue
        problems = playability(scene) if simulate else static_playability(scene)
        if problems:
            bad += 1
            for problem in problems:
                print(f"{path}: cannot be played: {problem}", file=sys.stderr)
            continue
        print(f"{path}: ok ({scene.name}: target + {len(scene.objects)} objects, robot "
              f"{scene.robot.model}{'' if simulate else '; not simulated'})")
        share = scene_robot_hidden_share(scene)
        where = (f"the parked robot hides {share:.1%} of the table x, y in [-0.4, 0.4] from "
                 f"the camera at {list(scene.camera.position)}")
        if share > 0.05:
            print(f"{path}: warning: {where} (more than 5 %: move the camera or the robot)",
                  file=sys.stderr)
        elif share > 0.0:
            print(f"{path}: {where}")
    return 1 if bad else 0


def cmd_target_hue(image: Path, box: list[int], json_path: Path | None) -> int:
    """Print the hue band of the target's pixels in `box` of a photo (perception/hue.py)."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    from ..perception.hue import measure_hue_band

    try:
        with Image.open(image) as im:
            rgb = np.asarray(im.convert("RGB"))
    except (OSError, UnidentifiedImageError) as exc:
        print(f"error: {image}: not a readable image ({exc})", file=sys.stderr)
        return 2
    try:
        band = measure_hue_band(rgb, tuple(box))
    except ValueError as exc:
        print(f"error: {image}: {exc}", file=sys.stderr)
        return 1
    lo, hi = band.hue_range
    print(f"{image}: {band.pixels} of the box's {band.box_pixels} pixels are saturated and "
          f"bright enough; median hue {band.median_deg:.1f} degrees")
    print(f"hue_range = [{lo:.1f}, {hi:.1f}]        # for the scene file's [target] table")
    if band.outside_share > 0.01:
        print(f"warning: {band.outside_share:.1%} of the vivid pixels outside the box fall in "
              "this band: clutter of the target's colour (the ball test must tell them apart)")
    if json_path is not None:
        json_path.write_text(json.dumps({"image": str(image), "box": list(box),
                                         **band.as_dict()}, indent=2) + "\n")
        print(f"wrote {json_path}")
    return 0


def cmd_robot_reach(scene_ref: str | None, out: Path, json_path: Path | None, step: float
                    ) -> int:
    """The reach map of a scene's robot (or the default robot): PNG and reached fractions."""
    import numpy as np

    from ..robot.reach import reach_map
    from ..viz.reach import save_reach_png
    from ..world.scene import RobotSpec, SceneError, find_scene, load_scene

    try:
        robot_spec = load_scene(find_scene(scene_ref)).robot if scene_ref else RobotSpec()
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    robot = robot_spec.build()
    xs = np.round(np.arange(-0.4, 0.4 + 1e-9, step), 4)
    heights = np.array([0.03, 0.10, 0.20])
    print(f"robot {robot.name} ({robot.description}): hand pointing down at heights "
          f"{heights.tolist()} m over x, y in [-0.4, 0.4], {step} m grid")
    result = reach_map(robot, xs, xs, heights)
    summary = result.summary()
    for h, share in zip(heights, summary["reached_per_height"], strict=True):
        print(f"  {h * 100:.0f} cm: {share:.1%} reached by at least one arm")
    for arm in robot.arm_names:
        print(f"  {arm} arm alone: {summary[f'reached_{arm}']:.1%}")
    print(f"  all heights, any arm: {summary['reached_any_arm']:.1%}")
    save_reach_png(result, out, f"{robot.name}: reach, hand pointing down")
    print(f"wrote {out}")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(summary, indent=1))
        print(f"wrote {json_path}")
    return 0


def cmd_scene_generate(count: int, density: str, seed: int, out: Path, palette: str = "v2",
                       distractors: int = 0) -> int:
    import time

    from ..world.generate import GenerationFailed, generate_scene, write_scene

    if count < 1 or distractors < 0 or seed < 0:
        print(f"error: --count must be 1 or more, --distractors 0 or more, --seed 0 or more "
              f"(got {count}, {distractors}, {seed})", file=sys.stderr)
        return 2
    failed = 0
    for i in range(count):
        started = time.perf_counter()
        try:
            generated = generate_scene(seed + i, density, palette=palette,
                                       distractors=distractors)
        except GenerationFailed as exc:
            print(f"error: {exc}", file=sys.stderr)
            failed += 1
            continue
        path = write_scene(generated, out)
        print(f"{path}: {generated.objects} objects + target, attempt {generated.attempt}, "
              f"{generated.touching} touching ({time.perf_counter() - started:.0f} s)",
              flush=True)
    return 1 if failed else 0


def cmd_scene_render(path: str, out: Path, seed: int, renderer: str) -> int:
    import numpy as np

    from ..viz.overview import save_scene_render
    from ..world.meshes import MeshLoadError
    from ..world.scene import SceneError, find_scene, load_scene
    from ..world.sim import SimWorld

    try:
        scene = load_scene(find_scene(path))
        world = SimWorld(scene, np.random.default_rng(seed), renderer=renderer)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    observation = world.observe()
    top = world.render_top()
    out = out if out.suffix else out.with_suffix(".png")  # what matplotlib would write
    written = save_scene_render(out, observation.rgb, top,
                                f"scene {scene.name}, jitter seed {seed}")
    world.close()
    print(f"wrote {written}")
    return 0
