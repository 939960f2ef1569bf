"""Completion dataset synthesis: the paper's constraints, the recentring, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.cli import main
from cluttersearch.completion.grid import CAMERA_SHIFT, ENLARGE, grid_for_partial
from cluttersearch.training.data import (
    CLUTTER_FRONT_DEG,
    SynthesisConfig,
    clutter_neighbours,
    load_dataset,
    make_dataset,
    obstacle_mask,
    random_rotation,
    synthesize_example,
)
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


def test_clutter_neighbours_stand_on_the_table_beside_the_object(box):
    rng = np.random.default_rng(3)
    for _ in range(10):
        target = box.copy()
        target.apply_transform(np.vstack([np.column_stack([random_rotation(rng), np.zeros(3)]),
                                          [0, 0, 0, 1]]))
        target.apply_translation(-target.bounds.mean(axis=0))
        neighbours = clutter_neighbours(target, rng)
        assert 1 <= len(neighbours) <= 4
        target_radius = np.linalg.norm(target.vertices[:, :2], axis=1).max()
        for k, mesh in enumerate(neighbours):
            assert mesh.bounds[0, 2] == pytest.approx(target.bounds[0, 2])  # same table
            centre = mesh.bounds.mean(axis=0)[:2]
            radius = np.linalg.norm(mesh.vertices[:, :2] - centre, axis=1).max()
            # bounding circles touch, with a gap of at most a quarter of the neighbour's
            assert target_radius + radius - 1e-9 <= np.linalg.norm(centre)
            assert np.linalg.norm(centre) <= target_radius + 1.25 * radius + 1e-9
            if k == 0:  # the first stands toward the camera (+x)
                azimuth = np.degrees(np.arctan2(centre[1], centre[0]))
                assert abs(azimuth) <= CLUTTER_FRONT_DEG + 1e-6


def test_clutter_examples_keep_the_constraints_and_the_table():
    rng = np.random.default_rng(5)
    config = SynthesisConfig(side=24, occlusion="clutter")
    mesh = build_shape("cylinder", {"radius": 0.04, "height": 0.15}).mesh
    free_clutter, free_alone, hidden = [], [], []
    for _ in range(6):
        rotation = random_rotation(rng)
        ex = synthesize_example(mesh, rotation, "clutter", config, rng)
        alone = synthesize_example(mesh, rotation, "none", config, rng)
        if ex is None:
            continue
        assert ex.partial.any()
        assert not np.any(ex.partial & ~ex.gt) and not np.any(ex.free & ex.gt)
        # everything below the table (the object's lowest point) is free, unless object
        posed = mesh.copy()
        posed.apply_translation(-posed.bounds.mean(axis=0))
        posed.vertices = posed.vertices @ rotation.T
        table_z = posed.bounds[0, 2] - posed.bounds.mean(axis=0)[2]
        below = ex.grid.centers()[..., 2] < table_z - 1e-9
        assert np.all(ex.free[below & ~ex.gt])
        free_clutter.append(ex.free[~below].sum())
        free_alone.append(alone.free[~below].sum())
        hidden.append(ex.occluded_fraction)
    assert len(hidden) >= 4
    # the neighbours' volumes and shadows are not free, so less is known free above the table
    assert np.mean(free_clutter) < np.mean(free_alone)
    assert max(hidden) > 0.05  # some neighbour hides part of the object
    with pytest.raises(ValueError, match="needs an rng"):
        synthesize_example(mesh, np.eye(3), "clutter", config)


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
    a = make_dataset(objects, 2, 2, SynthesisConfig(side=16), seed=7)
    b = make_dataset(objects, 2, 2, SynthesisConfig(side=16), seed=7)
    for key in ("partial", "free", "gt"):
        assert np.array_equal(a[key], b[key])
    assert a["meta"] == b["meta"]
    c = make_dataset(objects, 2, 2, SynthesisConfig(side=16), seed=8)
    assert not np.array_equal(a["gt"], c["gt"])


def test_make_data_command(tmp_path, box):
    mesh_path = tmp_path / "box.stl"
    box.export(mesh_path)
    out = tmp_path / "data.npz"
    assert main(["completion", "make-data", "--out", str(out), "--objects", "none", "--meshes",
                 str(mesh_path), "--examples", "3", "--catalogue", "2", "--occlusion",
                 "quadrant", "--side", "16", "--seed", "3"]) == 0
    data = load_dataset(out)
    assert data["partial"].shape == (5, 16, 16, 16)
    assert data["meta"]["seed"] == 3 and data["meta"]["config"]["occlusion"] == "quadrant"
    assert [e["object"] for e in data["meta"]["examples"]][:3] == ["box"] * 3
    assert main(["completion", "make-data", "--out", str(out), "--objects", "none",
                 "--meshes", "no_such_mesh"]) == 2


def test_a_bad_dataset_file_is_a_clear_error(tmp_path, box):
    from cluttersearch.training.data import DatasetError, save_dataset

    with pytest.raises(DatasetError, match="no such dataset file"):
        load_dataset(tmp_path / "nope.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a zip archive")
    with pytest.raises(DatasetError, match="junk.npz: not a readable"):
        load_dataset(junk)
    other = tmp_path / "other.npz"
    np.savez(other, partial=np.zeros((1, 4, 4, 4), np.uint8))
    with pytest.raises(DatasetError, match="missing free, gt, meta"):
        load_dataset(other)
    data = make_dataset([("box", box)], 2, 0, SynthesisConfig(side=8), seed=0)
    data["gt"] = data["gt"][:1]
    with pytest.raises(DatasetError, match="inconsistent arrays"):
        load_dataset(save_dataset(tmp_path / "cut.npz", data))
    assert main(["completion", "eval", "--set", "s", str(tmp_path / "nope.npz")]) == 2


def test_training_on_datasets_of_different_sizes_is_refused(tmp_path, box):
    pytest.importorskip("torch", reason="training needs the [train] extra")
    from cluttersearch.training.data import save_dataset

    paths = []
    for n in (8, 16):
        data = make_dataset([("box", box)], 2, 0, SynthesisConfig(side=n), seed=0)
        paths.append(str(save_dataset(tmp_path / f"d{n}.npz", data)))
    assert main(["completion", "train", "--data", *paths, "--out", str(tmp_path / "run"),
                 "--steps", "1", "--batch", "2"]) == 2
    assert main(["completion", "train", "--data", str(tmp_path / "none.npz"), "--out",
                 str(tmp_path / "run")]) == 2
