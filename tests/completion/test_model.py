"""The completion networks, training, ONNX export and torch-free inference."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the [train] extra (PyTorch) is not installed")

from cluttersearch.completion.infer import (  # noqa: E402
    OnnxCompleter,
    WeightsMissing,
    enforce_constraints,
)
from cluttersearch.training.data import SynthesisConfig, make_dataset, save_dataset  # noqa: E402
from cluttersearch.training.model import CompletionNet, weighted_bce  # noqa: E402
from cluttersearch.training.train import TrainConfig, train  # noqa: E402
from cluttersearch.world.shapes import build_shape  # noqa: E402


@pytest.mark.parametrize("use_free", [False, True])
def test_output_shape_and_range(use_free):
    net = CompletionNet(use_free)
    x = torch.rand(2, 1, 32, 32, 32)
    y = net(x, torch.rand(2, 1, 32, 32, 32) if use_free else None)
    assert y.shape == (2, 1, 32, 32, 32)
    assert float(y.min()) >= 0.0 and float(y.max()) <= 1.0


def test_64_cubed_is_supported():
    y = CompletionNet(True)(torch.zeros(1, 1, 64, 64, 64), torch.zeros(1, 1, 64, 64, 64))
    assert y.shape == (1, 1, 64, 64, 64)


def test_weighted_bce_weights_occupied_voxels():
    target = torch.tensor([[1.0, 0.0]])  # (batch, voxels)
    miss_occupied = weighted_bce(torch.tensor([[0.1, 0.0]]), target)
    miss_empty = weighted_bce(torch.tensor([[1.0, 0.9]]), target)
    assert float(miss_occupied) > float(miss_empty)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("completion")
    box = build_shape("box", {"size": (0.06, 0.1, 0.14)}).mesh
    data = make_dataset([("box", box)], 16, 16, SynthesisConfig(side=16), seed=0)
    path = save_dataset(root / "train.npz", data)
    record = train(path, root / "run", TrainConfig(variant="free", steps=40, batch_size=8,
                                                    checkpoint_every=20, learning_rate=1e-3,
                                                    adversarial_warmup=0.5))
    return root, path, record


def test_short_training_lowers_the_loss(tiny_run):
    root, _, record = tiny_run
    history = json.loads((root / "run" / "history.json").read_text())["history"]
    first = np.mean([h["reconstruction"] for h in history[:5]])
    warmed = np.mean([h["reconstruction"] for h in history[15:20]])  # end of the warm-up
    assert warmed < 0.9 * first
    assert record["steps"] == 40


def test_resume_continues_from_the_checkpoint(tiny_run):
    root, path, _ = tiny_run
    record = train(path, root / "run", TrainConfig(variant="free", steps=45, batch_size=8,
                                                    checkpoint_every=20, learning_rate=1e-3,
                                                    adversarial_warmup=0.5), resume=True)
    history = json.loads((root / "run" / "history.json").read_text())["history"]
    assert record["steps"] == 45 and len(history) == 45


def test_onnx_matches_torch(tiny_run):
    root, path, _ = tiny_run
    from safetensors.torch import load_file

    net = CompletionNet(True)
    net.load_state_dict(load_file(root / "run" / "model.safetensors"))
    net.eval()
    rng = np.random.default_rng(0)
    partial = rng.random((3, 16, 16, 16)) < 0.1
    free = rng.random((3, 16, 16, 16)) < 0.3
    with torch.no_grad():
        expected = net(torch.from_numpy(partial[:, None].astype(np.float32)),
                       torch.from_numpy(free[:, None].astype(np.float32))).numpy()[:, 0]
    got = OnnxCompleter(root / "run" / "model.onnx").probabilities(partial, free)
    assert np.allclose(got, expected, atol=1e-5)


def test_constraints_are_enforced():
    rng = np.random.default_rng(1)
    completed = rng.random((2, 8, 8, 8)) < 0.5
    partial = rng.random((2, 8, 8, 8)) < 0.2
    free = (rng.random((2, 8, 8, 8)) < 0.3) & ~partial
    out = enforce_constraints(completed, partial, free)
    assert np.all(out[partial]) and not np.any(out[free])


def test_missing_weights_file_is_a_clear_error(tmp_path):
    with pytest.raises(WeightsMissing, match="no completion model"):
        OnnxCompleter(tmp_path / "nope.onnx")


def test_completer_fills_the_belief_within_the_constraints(tiny_run):
    from cluttersearch.completion.completer import BeliefCompleter
    from cluttersearch.mapping.belief import Belief, integrate
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.mapping.shadows import compute_shadows
    from cluttersearch.types import Segmentation
    from tests.synthetic import render_boxes

    root, _, _ = tiny_run
    obs = render_boxes([((-0.05, -0.05, 0.0), (0.03, 0.05, 0.15), (190, 40, 40), 1)])
    seg = Segmentation(obs.ground_truth_labels, "test")
    grid = VoxelGrid.over_box((-0.4, -0.6, -0.02), (0.4, 0.6, 0.5), 0.01)
    belief = integrate(Belief(grid), obs, seg)
    observed = belief.object_voxels[1].copy()
    free_before = belief.free.copy()
    shadows_before = compute_shadows(belief, obs)
    completer = BeliefCompleter(root / "run" / "model.onnx")
    added = completer.complete(belief, obs, seg)
    voxels = belief.object_voxels[1]
    as_set = {tuple(v) for v in voxels}
    assert all(tuple(v) in as_set for v in observed)  # observed voxels stay
    assert not np.any(free_before[tuple(voxels.T)])  # nothing in known free space
    assert added[1] == int(belief.completed.sum())
    assert np.all(belief.labels[belief.completed] == 1)
    assert belief.occupied[belief.completed].all()
    assert len(shadows_before.voxels) > 0


def test_shipped_weights_reproduce_their_stored_outputs():
    from cluttersearch.completion import WEIGHTS_DIR
    from cluttersearch.training.ship import SHIPPED

    ref_path = WEIGHTS_DIR / "reference.npz"
    ref = np.load(ref_path)
    partial, free = ref["partial"].astype(bool), ref["free"].astype(bool)
    for key, name in SHIPPED.items():
        got = OnnxCompleter(WEIGHTS_DIR / f"{name}.onnx").probabilities(partial, free)
        assert np.allclose(got, ref[key], atol=1e-5), name


def test_completion_eval_on_any_meshes(tmp_path):
    from cluttersearch.cli import main
    from cluttersearch.completion import WEIGHTS_DIR

    mesh = tmp_path / "cyl.stl"
    build_shape("cylinder", {"radius": 0.04, "height": 0.12}).mesh.export(mesh)
    out = tmp_path / "eval.json"
    assert main(["completion", "eval", "--model", "c", str(WEIGHTS_DIR / "c_free_occluded.onnx"),
                 "--objects", str(mesh), "--examples", "3", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert len(result["rows"]) == 3 and result["rows"][0]["object"] == "cyl"
    assert {"visible", "prism", "c"} <= set(result["summary"]["objects"])


def test_eval_with_constraints_scores_the_constrained_output(tmp_path):
    from cluttersearch.completion import WEIGHTS_DIR
    from cluttersearch.completion.infer import THRESHOLD, enforce_constraints
    from cluttersearch.training.data import SynthesisConfig, make_dataset, save_dataset
    from cluttersearch.training.evaluate import chamfer, evaluate_sets

    mesh = build_shape("box", {"size": (0.05, 0.1, 0.15)}).mesh
    data = make_dataset([("box", mesh)], 3, 0, SynthesisConfig(occlusion="quadrant"), seed=1)
    path = save_dataset(tmp_path / "set.npz", data)
    model = WEIGHTS_DIR / "b_recgan_occluded.onnx"  # blind to free space, so it fills some
    raw = evaluate_sets({"b": str(model)}, {"s": str(path)})
    constrained = evaluate_sets({"b": str(model)}, {"s": str(path)}, constraints=True)
    assert constrained["constraints"] and not raw["constraints"]
    partial, free = data["partial"].astype(bool), data["free"].astype(bool)
    output = OnnxCompleter(model).probabilities(partial, free) >= THRESHOLD
    fixed = enforce_constraints(output, partial, free)
    assert np.any(output != fixed)  # the constraints change something on this set
    for k, row in enumerate(constrained["rows"]):
        pitch = data["meta"]["examples"][k]["pitch"]
        assert row["b_chamfer"] == pytest.approx(chamfer(fixed[k], data["gt"][k] > 0, pitch))
        assert raw["rows"][k]["b_chamfer"] == pytest.approx(
            chamfer(output[k], data["gt"][k] > 0, pitch))
        gt = data["gt"][k] > 0
        assert row["b_overfill"] == pytest.approx((fixed[k] & ~gt).sum() / gt.sum())
        assert row["b_missed"] == pytest.approx((gt & ~fixed[k]).sum() / gt.sum())
        assert row["visible_overfill"] == 0.0  # the synthesized view lies on the object
    summary = constrained["summary"]["s"]["b"]
    assert summary["overfill_median"] == pytest.approx(
        np.median([r["b_overfill"] for r in constrained["rows"]]))


def test_ship_copies_weights_with_card_and_reference(tiny_run, tmp_path):
    from cluttersearch.training.ship import ship

    root, data_path, _ = tiny_run
    record = json.loads((root / "run" / "history.json").read_text())["record"]
    card = ship({"c": root / "run"}, data_path, weights_dir=tmp_path)
    entry = card["c_free_occluded"]
    assert entry["steps"] == record["steps"] and entry["resolution"] == 16
    assert json.loads((tmp_path / "model_card.json").read_text()) == card
    ref = np.load(tmp_path / "reference.npz")
    got = OnnxCompleter(tmp_path / "c_free_occluded.onnx").probabilities(
        ref["partial"].astype(bool), ref["free"].astype(bool))
    assert np.allclose(got, ref["c"], atol=1e-6)
    with pytest.raises(FileNotFoundError, match="finished training run"):
        ship({"a": tmp_path / "nothing"}, data_path, weights_dir=tmp_path)


def test_eval_reports_t_tests_per_set(tmp_path):
    from scipy.stats import ttest_rel

    from cluttersearch.completion import WEIGHTS_DIR
    from cluttersearch.training.data import SynthesisConfig, make_dataset, save_dataset
    from cluttersearch.training.evaluate import evaluate_sets

    mesh = build_shape("cylinder", {"radius": 0.03, "height": 0.1}).mesh
    sets = {}
    for seed, name in ((1, "one"), (2, "two")):
        data = make_dataset([("cyl", mesh)], 4, 0, SynthesisConfig(occlusion="quadrant"), seed)
        sets[name] = str(save_dataset(tmp_path / f"{name}.npz", data))
    result = evaluate_sets({"c": str(WEIGHTS_DIR / "c_free_occluded.onnx")}, sets)
    for name in sets:
        rows = [r for r in result["rows"] if r["set"] == name]
        test = result["t_tests_per_set"][name]["c vs prism"]
        expected = ttest_rel([r["c_chamfer"] for r in rows], [r["prism_chamfer"] for r in rows])
        assert test["n"] == 4 and test["t"] == pytest.approx(expected.statistic)
    assert result["t_tests"]["c vs prism"]["n"] == 8  # and over both sets together


def test_resume_refuses_a_checkpoint_that_would_run_code(tmp_path, tiny_run):
    """A pickle that calls a function when loaded is refused (weights_only=True), so is a
    file that is not a checkpoint; nothing runs."""
    import pickle

    from cluttersearch.training.train import CheckpointError

    root, path, _ = tiny_run
    run = tmp_path / "run"
    run.mkdir()
    marker = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    (run / "checkpoint.pt").write_bytes(pickle.dumps({"step": Evil()}))
    config = TrainConfig(variant="free", steps=2, batch_size=8, checkpoint_every=1)
    with pytest.raises(CheckpointError, match="not a training checkpoint"):
        train(path, run, config, resume=True)
    assert not marker.exists()
    import torch

    torch.save({"step": 1}, run / "checkpoint.pt")
    with pytest.raises(CheckpointError, match="missing"):
        train(path, run, config, resume=True)
