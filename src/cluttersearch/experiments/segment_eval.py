"""`cluttersearch segment eval`: a segmenter against the simulator's ground truth on the built-in
scenes (each with several jitter seeds) and on freshly generated random clutter scenes."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..perception.metrics import SegmentationScore, pool, score_segmentation
from ..perception.segmenters import SegmenterContext, make_segmenter
from ..world.random_scenes import random_scenes
from ..world.scene import Scene, SceneError, load_scene
from ..world.sim import SimWorld


def category(scene: Scene) -> str:
    if scene.name.startswith("C") or "sparse" in scene.description:
        return "sparse"
    if scene.name.startswith("D") or "dense" in scene.description:
        return "dense"
    return "other"


@dataclass
class EvalRow:
    scene: str
    seed: int
    category: str
    score: SegmentationScore
    seconds: float


@dataclass
class EvalResult:
    rows: list[EvalRow] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def pooled(self, cat: str | None = None) -> SegmentationScore:
        return pool([r.score for r in self.rows if cat is None or r.category == cat])

    def as_dict(self) -> dict:
        cats = sorted({r.category for r in self.rows})
        return {
            "frames": [{"scene": r.scene, "seed": r.seed, "category": r.category,
                        "seconds": round(r.seconds, 4), **r.score.as_dict()} for r in self.rows],
            "by_category": {c: self.pooled(c).as_dict() for c in cats},
            "overall": self.pooled().as_dict(),
            "skipped": self.skipped,
        }


def evaluate(scenes: list[Scene], seeds: int, random_count: int, segmenter: str = "scenecut",
             random_seed: int = 0, renderer: str = "auto", progress=print) -> EvalResult:
    result = EvalResult()
    jobs: list[tuple[Scene, int]] = [(s, k) for s in scenes for k in range(seeds)]
    jobs += [(s, 0) for s in random_scenes(np.random.default_rng(random_seed), random_count)]
    for scene, seed in jobs:
        try:
            world = SimWorld(scene, np.random.default_rng(seed), renderer=renderer)
        except SceneError as exc:
            result.skipped.append(f"{scene.name} seed {seed}: {exc.problems[0]}")
            continue
        observation = world.observe()
        seg = make_segmenter(segmenter, SegmenterContext(scene.workspace.lower,
                                                         scene.workspace.upper,
                                                         scene.robot.build()))
        t = time.perf_counter()
        labels = seg.segment(observation).labels
        seconds = time.perf_counter() - t
        score = score_segmentation(labels, observation.ground_truth_labels)
        row = EvalRow(scene.name, seed, category(scene), score, seconds)
        result.rows.append(row)
        world.close()
        if progress:
            progress(f"{scene.name:18s} seed {seed}  P {score.precision:.3f} R {score.recall:.3f} "
                     f"F {score.f_measure:.3f}  IoU>=0.75 {score.iou75_fraction:.2f}  objects "
                     f"{score.objects:2d} segments {score.segments:2d} over {score.over_segmented}"
                     f" under {score.under_segmented}  {seconds * 1000:.0f} ms")
    return result


def summary_table(result: EvalResult) -> str:
    lines = ["| set | frames | objects | precision | recall | F-measure | IoU >= 0.75 | over | "
             "under |", "|---|---|---|---|---|---|---|---|---|"]
    for cat in sorted({r.category for r in result.rows}) + [None]:
        s = result.pooled(cat)
        frames = sum(1 for r in result.rows if cat is None or r.category == cat)
        lines.append(f"| {cat or 'all'} | {frames} | {s.objects} | {s.precision:.3f} | "
                     f"{s.recall:.3f} | {s.f_measure:.3f} | {s.iou75_fraction:.2f} | "
                     f"{s.over_segmented} | {s.under_segmented} |")
    return "\n".join(lines)


def run_cli(scene_paths: list[str], seeds: int, random_count: int, json_path: Path | None,
            segmenter: str) -> int:
    scenes = [load_scene(p) for p in scene_paths]
    result = evaluate(scenes, seeds, random_count, segmenter)
    print(summary_table(result))
    times = [r.seconds for r in result.rows]
    if times:
        print(f"segmenter time per frame: median {np.median(times) * 1000:.0f} ms, max "
              f"{max(times) * 1000:.0f} ms")
    for s in result.skipped:
        print(f"skipped: {s}")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(result.as_dict(), indent=2))
        print(f"wrote {json_path}")
    return 0
