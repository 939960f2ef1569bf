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
        mask = obstacle_mask(occlusion, 96, rng)
        ex = synthesize_example(box, random_rotation(rng), mask, SynthesisConfig())
        assert ex is not None
        assert ex.partial.any() and ex.free.any()
        assert not np.any(ex.partial & ~ex.gt)
        assert not np.any(ex.free & ex.gt)
        if occlusion == "quadrant":
            assert ex.occluded_fraction == pytest.approx(0.25)


def test_occlusion_hides_part_of_the_object(box):
    rotation = np.eye(3)
    full = synthesize_example(box, rotation, obstacle_mask("none", 96, None), SynthesisConfig())
    masked = np.zeros((96, 96), bool)
    masked[:, :48] = True  # half the view blocked
    half = synthesize_example(box, rotation, masked, SynthesisConfig())
    assert half.partial.sum() < 0.8 * full.partial.sum()
    assert half.free.sum() < full.free.sum()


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
