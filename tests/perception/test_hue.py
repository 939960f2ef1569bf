"""Measuring the target's hue band from a photo (perception/hue.py, `cluttersearch target hue`)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from cluttersearch.cli import main
from cluttersearch.perception.hue import measure_hue_band
from cluttersearch.perception.target import ColorTargetDetector


def frame_with_target(tmp_path):
    """A rendered frame of a scene with the softball in plain view and a blue box, as a PNG,
    and the box around the ball's pixels (from the simulator's labels)."""
    from cluttersearch.world.scene import load_scene
    from cluttersearch.world.sim import SimWorld

    scene_file = tmp_path / "open.toml"
    scene_file.write_text(
        'format = 1\nname = "open"\n[target]\nmesh = "ycb:054_softball"\n'
        'color = [200, 225, 76]\nposition = [0.0, 0.1]\n'
        '[[objects]]\nshape = "box"\nsize = [0.06, 0.06, 0.1]\nposition = [0.05, -0.2]\n'
        'color = [40, 60, 200]\n')
    with SimWorld(load_scene(scene_file), np.random.default_rng(0)) as world:
        obs = world.observe()
        ys, xs = np.nonzero(obs.ground_truth_labels == world.target_label)
    assert len(xs) > 200
    path = tmp_path / "camera.png"
    Image.fromarray(obs.rgb).save(path)
    return path, obs.rgb, (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)


def test_the_band_of_the_softball_holds_its_hue_and_the_default_detector_agrees(tmp_path):
    path, rgb, box = frame_with_target(tmp_path)
    band = measure_hue_band(rgb, box)
    lo, hi = band.hue_range
    assert lo < 70.0 < hi and hi - lo < 60.0  # RGB (200, 225, 76): hue 70 degrees
    assert band.pixels > 100 and band.outside_share < 0.05
    # the colour test with the measured band takes most of the ball's pixels
    x0, y0, x1, y1 = box
    mask = ColorTargetDetector(hue_range=band.hue_range).pixel_mask(rgb)[y0:y1, x0:x1]
    assert mask.mean() > 0.5
    out = tmp_path / "band.json"
    assert main(["target", "hue", str(path), "--box", *map(str, box), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["hue_range"] == [round(lo, 1), round(hi, 1)]


def test_bad_boxes_and_files_get_a_clear_error(tmp_path, capsys):
    rgb = np.zeros((40, 60, 3), np.uint8)
    with pytest.raises(ValueError, match="not inside the 60 x 40 image"):
        measure_hue_band(rgb, (10, 10, 70, 20))
    with pytest.raises(ValueError, match="saturated and bright enough"):
        measure_hue_band(rgb, (0, 0, 30, 30))  # black: nothing to measure
    rgb[:, :30] = (230, 30, 30)  # red (hue 0) and magenta-red (hue 355): across 0/360
    rgb[:, 30:] = (230, 30, 50)
    with pytest.raises(ValueError, match="across 0/360"):
        measure_hue_band(rgb, (0, 0, 60, 40))
    garbage = tmp_path / "x.png"
    garbage.write_bytes(b"not an image")
    assert main(["target", "hue", str(garbage), "--box", "0", "0", "5", "5"]) == 2
    assert "x.png: not a readable image" in capsys.readouterr().err
    png = tmp_path / "black.png"
    Image.fromarray(np.zeros((40, 60, 3), np.uint8)).save(png)
    assert main(["target", "hue", str(png), "--box", "0", "0", "99", "5"]) == 1
    assert "black.png: box [0, 0, 99, 5]" in capsys.readouterr().err
