"""Completion dataset synthesis: the paper's constraints, the recentring, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.cli import main
from cluttersearch.completion.data import (
    SynthesisConfig,
    load_dataset,
    make_dataset,
    obstacle_mask,
    random_rotation,
    synthesize_example,
)
from cluttersearch.completion.grid import CAMERA_SHIFT, ENLARGE, grid_for_partial
from cluttersearch.world.shapes import build_shape


@pytest.fixture(scope="module")
def box():
    return build_shape("box", {"size": (0.06, 0.12, 0.18)}).mesh


@pytest.mark.parametrize("occlusion", ["none", "quadrant", "random"])
def test_partial_within_truth_and_free_outside(box, occlusion):
    rng = np.random.default_rng(0)
    for _ in range(3):
        ex = synthesize_example(box, random_rotation(rng), occlusion, SynthesisConfig(), rng)
        assert ex is not None
        assert ex.partial.any() and ex.free.any()
        assert not np.any(ex.partial & ~ex.gt)
        assert not np.any(ex.free & ex.gt)
        if occlusion == "none":
            assert ex.occluded_fraction == 0
        else:  # the obstacle hides part of the object, never all of it
            assert 0.05 < ex.occluded_fraction < 0.75


def test_quadrant_mask_blocks_one_quadrant_of_the_silhouette():
    silhouette = np.zeros((96, 96), bool)
    silhouette[20:60, 30:50] = True  # bounding box centre: row 40, column 40
    rng = np.random.default_rng(0)
    for _ in range(8):
        mask = obstacle_mask("quadrant", silhouette, rng)
        assert (mask & silhouette).sum() == silhouette.sum() // 4
        rows, cols = np.nonzero(mask)
        # a rectangle from the silhouette's centre to two image edges
        assert mask.sum() == (rows.max() - rows.min() + 1) * (cols.max() - cols.min() + 1)
        assert rows.min() in (0, 40) and rows.max() in (39, 95)
        assert cols.min() in (0, 40) and cols.max() in (39, 95)


def test_random_mask_hides_the_drawn_share_of_the_silhouette():
    silhouette = np.zeros((96, 96), bool)
    silhouette[10:80, 25:70] = True
    rng = np.random.default_rng(2)
    shares = [(obstacle_mask("random", silhouette, rng) & silhouette).sum() / silhouette.sum()
              for _ in range(20)]
    assert min(shares) > 0.08 and max(shares) < 0.52
    with pytest.raises(ValueError, match="unknown occlusion"):
        obstacle_mask("half", silhouette, rng)


def test_occlusion_hides_part_of_the_object(box):
    rotation = np.eye(3)
    full = synthesize_example(box, rotation, "none", SynthesisConfig())
    masked = np.zeros((96, 96), bool)
    masked[:, :48] = True  # half the view blocked
    half = synthesize_example(box, rotation, masked, SynthesisConfig())
    assert half.partial.sum() < 0.8 * full.partial.sum()
    assert half.free.sum() < full.free.sum()
    assert 0.2 < half.occluded_fraction < 0.8


def test_partial_is_recentred_and_shifted_toward_the_camera():
    rng = np.random.default_rng(1)
    points = rng.uniform([-0.05, -0.02, 0.0], [0.03, 0.04, 0.1], size=(500, 3))
    camera = np.array([0.6, 0.0, 0.5])
    grid = grid_for_partial(points, camera, 32)
    lo, hi = points.min(0), points.max(0)
    assert grid.edge == pytest.approx((hi - lo).max() * (1 + 2 * ENLARGE))
    offset = (lo + hi) / 2 - grid.center
    toward = (camera - (lo + hi) / 2) / np.linalg.norm(camera - (lo + hi) / 2)
    assert offset == pytest.approx(toward * CAMERA_SHIFT * grid.edge)


def test_dataset_is_reproducible_from_its_seed(box):
    objects = [("box", box)]
    a = make_dataset(objects, 2, 2, SynthesisConfig(resolution=16), seed=7)
    b = make_dataset(objects, 2, 2, SynthesisConfig(resolution=16), seed=7)
    for key in ("partial", "free", "gt"):
        assert np.array_equal(a[key], b[key])
    assert a["meta"] == b["meta"]
    c = make_dataset(objects, 2, 2, SynthesisConfig(resolution=16), seed=8)
    assert not np.array_equal(a["gt"], c["gt"])


def test_make_data_command(tmp_path, box):
    mesh_path = tmp_path / "box.stl"
    box.export(mesh_path)
    out = tmp_path / "data.npz"
    assert main(["completion", "make-data", "--out", str(out), "--objects", "none", "--meshes",
                 str(mesh_path), "--examples", "3", "--catalogue", "2", "--occlusion",
                 "quadrant", "--resolution", "16", "--seed", "3"]) == 0
    data = load_dataset(out)
    assert data["partial"].shape == (5, 16, 16, 16)
    assert data["meta"]["seed"] == 3 and data["meta"]["config"]["occlusion"] == "quadrant"
    assert [e["object"] for e in data["meta"]["examples"]][:3] == ["box"] * 3
    assert main(["completion", "make-data", "--out", str(out), "--objects", "none",
                 "--meshes", "no_such_mesh"]) == 2
