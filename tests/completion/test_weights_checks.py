"""Completion weights are validated on load: names, shapes, a finite probability on a probe,
and the shipped files' checksums."""

from __future__ import annotations

import logging
import shutil

import numpy as np
import pytest

onnx = pytest.importorskip("onnx", reason="building test models needs onnx (the [test] or "
                           "[train] extra)")
from onnx import TensorProto, helper  # noqa: E402

from cluttersearch.completion import WEIGHTS_DIR, infer  # noqa: E402
from cluttersearch.completion.infer import OnnxCompleter, WeightsUnreadable  # noqa: E402


def _model(path, n=32, output="probability", op="Sigmoid", out_shape=None, inputs=("occupied",)):
    """A one-node model: output = op(occupied)."""
    shape = ["batch", 1, n, n, n]
    ins = [helper.make_tensor_value_info(name, TensorProto.FLOAT, shape) for name in inputs]
    nodes, inits = [], []
    if op == "NaN":  # 0 / 0
        inits.append(helper.make_tensor("zero", TensorProto.FLOAT, [1], [0.0]))
        nodes.append(helper.make_node("Mul", ["occupied", "zero"], ["z"]))
        nodes.append(helper.make_node("Div", ["z", "z"], [output]))
    elif op == "Scalar":
        nodes.append(helper.make_node("ReduceMean", ["occupied"], [output], keepdims=0))
    else:
        nodes.append(helper.make_node(op, ["occupied"], [output]))
    out = helper.make_tensor_value_info(output, TensorProto.FLOAT,
                                        shape if out_shape is None else out_shape)
    graph = helper.make_graph(nodes, "m", ins, [out], initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, path)
    return path


def test_a_well_formed_model_of_ones_own_loads_with_a_warning(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger=infer.__name__):
        network = OnnxCompleter(_model(tmp_path / "mine.onnx"))
    assert network.side == 32
    assert "not one of the shipped completion models" in caplog.text


@pytest.mark.parametrize("kwargs, words", [
    ({"output": "occupancy"}, "expects an output 'probability'"),
    ({"op": "Scalar", "out_shape": []}, "expects an output 'probability'"),
    ({"op": "NaN"}, "not a probability"),
    ({"op": "Identity"}, None),  # outputs 0 and 1 on the probe: a probability, accepted
    ({"n": 8}, r"a 8\^3 grid"),
    ({"n": 16}, None),  # the test suite's tiny networks
    ({"inputs": ("occupied", "depth")}, "expected 'occupied' and optionally 'free'"),
])
def test_a_model_that_is_not_a_completion_network_is_refused(tmp_path, kwargs, words):
    path = _model(tmp_path / "bad.onnx", **kwargs)
    if words is None:
        OnnxCompleter(path)
        return
    with pytest.raises(WeightsUnreadable, match=words):
        OnnxCompleter(path)


def test_an_output_outside_zero_one_is_refused(tmp_path):
    with pytest.raises(WeightsUnreadable, match="not a probability"):
        OnnxCompleter(_model(tmp_path / "exp.onnx", op="Exp"))


def test_a_changed_shipped_file_is_an_error(tmp_path, monkeypatch):
    fake_dir = tmp_path / "weights"
    fake_dir.mkdir()
    shutil.copy(WEIGHTS_DIR / "model_card.json", fake_dir / "model_card.json")
    data = bytearray((WEIGHTS_DIR / "c_free_occluded.onnx").read_bytes())
    (fake_dir / "c_free_occluded.onnx").write_bytes(bytes(data))
    import cluttersearch.completion as completion

    monkeypatch.setattr(completion, "WEIGHTS_DIR", fake_dir)
    OnnxCompleter(fake_dir / "c_free_occluded.onnx")  # unchanged: accepted
    # 200 bytes changed in the middle of a weight tensor: still loadable, no longer shipped
    data[len(data) // 2: len(data) // 2 + 200] = bytes(200)
    (fake_dir / "c_free_occluded.onnx").write_bytes(bytes(data))
    with pytest.raises(WeightsUnreadable, match="a shipped model changed on disk"):
        OnnxCompleter(fake_dir / "c_free_occluded.onnx")


def test_every_shipped_model_passes_its_checks():
    for path in sorted(WEIGHTS_DIR.glob("*.onnx")):
        network = OnnxCompleter(path)
        assert network.side in infer.SIDES
        assert np.isfinite(network._probe()).all()


def test_a_folder_or_device_is_no_model(tmp_path):
    for path in (tmp_path, "/dev/null"):
        with pytest.raises(WeightsUnreadable, match="not a regular file"):
            OnnxCompleter(path)
