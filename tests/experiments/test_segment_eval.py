"""`cluttersearch segment eval` and the random scene generator."""

from __future__ import annotations

import json

import numpy as np

from cluttersearch.cli import main
from cluttersearch.world.random_scenes import random_scene
from tests.conftest import SCENES


def test_random_scenes_are_valid_and_reproducible():
    a = random_scene(np.random.default_rng(5), True, "r")
    b = random_scene(np.random.default_rng(5), True, "r")
    assert a == b
    assert 5 <= len(a.objects) <= 12
    assert a.target.mesh == "ycb:054_softball"
    sparse = random_scene(np.random.default_rng(6), False, "s")
    assert "sparse" in sparse.description


def test_segment_eval_writes_per_frame_and_overall_figures(tmp_path, capsys):
    out = tmp_path / "seg.json"
    code = main(["segment", "eval", "--scenes", str(SCENES / "C1.toml"), "--seeds", "1",
                 "--random", "1", "--json", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| sparse |" in printed and "F-measure" in printed
    data = json.loads(out.read_text())
    assert len(data["frames"]) + len(data["skipped"]) == 2
    assert {"precision", "recall", "f_measure", "iou75_fraction", "over_segmented",
            "under_segmented"} <= set(data["overall"])
    assert data["frames"][0]["f_measure"] > 0.8
