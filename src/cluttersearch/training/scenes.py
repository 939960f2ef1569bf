"""A completion benchmark made of the agent's own inputs: the first frame of simulated scenes.

For every scene and jitter seed, the simulator's first observation is segmented and mapped as
the agent does it, and `completer.object_inputs` gives each object's grid, partial and free
input, exactly what the network sees in an episode (neighbours, their shadows, segmentation
errors and depth noise included). The ground truth is the simulator's mesh of the object that
holds most of the segment's pixels, at its current pose, voxelised in the same grid
(`data.solid_grid`), less the voxels centred below the table top, which the input marks
free (the bottom face touches them). Segments with under half of their pixels on one object
are left out and counted. Unlike synthesized data, partial need not lie within the
ground truth (segmentation and depth noise). The result has make-data's format, so
`cluttersearch completion eval --set scenes FILE` evaluates on it. With random clutter scenes
(`random_scenes`) the same inputs serve as training data: the agent's own situation, on scenes
that are not the built-in ones.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..completion.completer import object_inputs
from ..completion.grid import DEFAULT_SIDE
from ..mapping.belief import BELIEF_VOXEL_SIZE, Belief, SensorModel, integrate
from ..mapping.grid import VoxelGrid
from ..perception.segmenters import DEFAULT_SEGMENTER, SegmenterContext, make_segmenter
from ..world.random_scenes import random_scenes as world_random_scenes
from ..world.scene import Scene, SceneError, load_scene
from ..world.sim import SimWorld
from .data import SynthesisConfig, solid_grid

MIN_PURITY = 0.5  # of a segment's pixels on its majority object
TABLE_Z = 0.0  # metres, the table top of the built-in scenes (the completer's default)


def random_scenes(count: int, seed: int) -> list[Scene]:
    """count random clutter scenes (`world.random_scenes`), alternately dense and sparse, drawn
    from one Generator seeded with seed. Their YCB models and catalogue shapes include none of
    the unseen test objects."""
    return world_random_scenes(np.random.default_rng(seed), count,
                               f"random{seed}-" + "{i:04d}-{kind}")


def scene_dataset(scenes: list[Path | Scene], seeds: int, side: int = DEFAULT_SIDE,
                  segmenter: str = DEFAULT_SEGMENTER, progress=None) -> dict[str, Any]:
    """Examples from the first frame of each scene (a file or a Scene) with jitter seeds
    0..seeds-1. A scene that does not settle is left out and counted (meta
    `unsettled_scenes`)."""
    partial, free, gt, records, skipped = [], [], [], [], 0
    unsettled: list[str] = []
    sensor = SensorModel()  # the agent's default sensor model, at its BELIEF_VOXEL_SIZE
    for ref in scenes:
        scene = ref if isinstance(ref, Scene) else load_scene(ref)
        ws = scene.workspace
        seg = make_segmenter(segmenter, SegmenterContext(ws.lower, ws.upper, scene.robot.build()))
        grid = VoxelGrid.over_box(ws.lower, ws.upper, BELIEF_VOXEL_SIZE)
        for seed in range(seeds):
            try:
                world = SimWorld(scene, np.random.default_rng(seed))
            except SceneError as exc:
                if not isinstance(ref, Scene):
                    raise  # a scene file the user named must work
                unsettled.append(f"{scene.name} seed {seed}: {exc.problems[0]}")
                continue
            try:
                obs = world.observe()
                segmentation = seg.segment(obs)
                belief = integrate(Belief(grid, sensor), obs, segmentation)
                inputs = object_inputs(belief, obs, segmentation, side, TABLE_Z)
                if inputs is None:
                    continue
                truth_labels = obs.ground_truth_labels
                names = {o.label: o.spec.name for o in world.objects}
                meshes = {o.label: o.shape.mesh for o in world.objects}
                for b, label in enumerate(inputs.labels):
                    in_segment = segmentation.labels == label
                    owners = truth_labels[in_segment]
                    owners = owners[owners > 0]
                    if len(owners) == 0:
                        skipped += 1
                        continue
                    values, counts = np.unique(owners, return_counts=True)
                    owner = int(values[np.argmax(counts)])
                    purity = counts.max() / np.count_nonzero(in_segment)
                    if purity < MIN_PURITY or owner not in meshes:
                        skipped += 1
                        continue
                    posed = meshes[owner].copy()
                    posed.apply_transform(world.world_from_object(owner))
                    grid_b = inputs.grids[b]
                    partial.append(inputs.partial[b])
                    free.append(inputs.free[b])
                    truth = solid_grid(posed, grid_b, sample_seed=seed)
                    # voxels centred below the table are free by the input's convention
                    truth &= ~(grid_b.centers()[..., 2] < TABLE_Z)
                    gt.append(truth)
                    records.append({"object": names[owner], "scene": scene.name, "seed": seed,
                                    "segment": label, "purity": round(float(purity), 4),
                                    "grid_origin": grid_b.origin.round(6).tolist(),
                                    "pitch": grid_b.pitch,
                                    "camera": belief.camera_position.round(6).tolist()})
            finally:
                world.close()
            if progress:
                progress(f"{scene.name} seed {seed}: {len(records)} examples so far")
    if not records:
        raise ValueError("no object of these scenes gave an example")
    config = asdict(SynthesisConfig(side=side, occlusion="scenes"))
    return {"partial": np.array(partial, np.uint8), "free": np.array(free, np.uint8),
            "gt": np.array(gt, np.uint8),
            "meta": {"seed": None, "config": config,
                     "scenes": [r.name if isinstance(r, Scene) else str(r) for r in scenes],
                     "seeds": seeds, "segmenter": segmenter, "skipped_segments": skipped,
                     "unsettled_scenes": unsettled, "examples": records}}
