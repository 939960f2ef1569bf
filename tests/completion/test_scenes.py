"""The in-scene completion benchmark: the agent's own inputs with the simulator's truth."""

from __future__ import annotations

import numpy as np

from cluttersearch.cli import main
from cluttersearch.training.data import load_dataset
from cluttersearch.training.scenes import scene_dataset
from cluttersearch.world.scene import find_scene


def test_scene_examples_are_the_agents_inputs_with_true_shapes():
    data = scene_dataset([find_scene("A")], seeds=1, side=16)
    examples = data["meta"]["examples"]
    assert len(examples) == len(data["partial"]) >= 2  # scene A: the target and one other
    assert {e["scene"] for e in examples} == {"A"}
    for k, e in enumerate(examples):
        partial, free, gt = data["partial"][k], data["free"][k], data["gt"][k]
        assert partial.shape == (16, 16, 16)
        assert e["purity"] >= 0.5
        # the visible surface lies on the true object (up to depth noise and voxel edges)
        assert (partial & gt).sum() >= 0.5 * partial.sum()
        # the true object hides in unknown space: little of it is in the free input (some, at
        # its boundary, where a 1 cm belief voxel carved free holds finer grid voxel centres)
        assert (free & gt).sum() <= 0.2 * gt.sum()
        assert gt.sum() > partial.sum()  # the truth is solid, the view a surface


def test_scene_data_command_writes_an_evaluable_set(tmp_path):
    out = tmp_path / "scenes.npz"
    assert main(["completion", "scene-data", "--out", str(out), "--scenes", "A", "--seeds", "1",
                 "--side", "16"]) == 0
    data = load_dataset(out)
    assert data["meta"]["seeds"] == 1 and len(data["meta"]["examples"]) == len(data["gt"])
    assert np.any(data["gt"])
    assert main(["completion", "scene-data", "--out", str(out), "--scenes", "no_such"]) == 2


def test_random_training_scenes_are_reproducible_and_hold_no_unseen_test_object(tmp_path):
    from cluttersearch.training.data import TEST_YCB
    from cluttersearch.training.scenes import random_scenes

    first, again = random_scenes(6, seed=3), random_scenes(6, seed=3)
    assert [s.objects for s in first] == [s.objects for s in again]
    assert [s.objects for s in first] != [s.objects for s in random_scenes(6, seed=4)]
    meshes = {o.mesh for s in random_scenes(40, seed=0) for o in s.all_objects if o.mesh}
    assert "ycb:054_softball" in meshes  # the target, so the names are what is compared
    assert not any(f"ycb:{name}" in meshes for name in TEST_YCB)
    out = tmp_path / "train.npz"
    assert main(["completion", "scene-data", "--out", str(out), "--random", "2",
                 "--random-seed", "5", "--seeds", "1", "--side", "16"]) == 0
    meta = load_dataset(out)["meta"]
    assert {e["scene"] for e in meta["examples"]} <= {s.name for s in random_scenes(2, seed=5)}
    assert len(meta["scenes"]) == 2 and isinstance(meta["unsettled_scenes"], list)
