"""Torch-free inference of a completion network exported to ONNX (onnxruntime), batched, with
the paper's constraints enforced: every observed voxel stays occupied and no completed voxel
lies in known free space.

A model is checked when it is loaded (`OnnxCompleter`), before any episode uses it: an input
`occupied` (and, for the free-space network, `free`) of shape (B, 1, n, n, n) with n one of
SIDES, an output `probability` of the same shape, and a finite output in [0, 1] on a
probe input. A shipped model (in completion/weights/) must have the SHA-256 its model card
records (a changed shipped file is an error); a model of one's own is used with a warning
that it is not a shipped one.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import numpy as np

OCCUPIED_WEIGHT = 0.85  # the reconstruction loss's weight on occupied voxels (3D-RecGAN)


def calibrated_threshold(occupancy_probability: float = 0.5,
                         occupied_weight: float = OCCUPIED_WEIGHT) -> float:
    """The network output that means `occupancy_probability`. A network trained with BCE
    weighted w on occupied and 1 - w on empty voxels outputs, where a voxel is occupied with
    probability q, p = w q / (w q + (1 - w) (1 - q)); so q = 0.5 ("more likely occupied than
    not") is p = w = 0.85, and 3D-RecGAN's threshold p = 0.5 means q = 1 - w = 0.15."""
    w, q = occupied_weight, occupancy_probability
    return w * q / (w * q + (1 - w) * (1 - q))


THRESHOLD = calibrated_threshold()  # 0.85: occupied when more likely than not
AGENT_THRESHOLD = 0.95
"""On the network output (calibrated occupancy probability 0.77: calibrated_threshold(0.77) is
0.9499): what the agents complete at (AgentConfig.completion_threshold) since 0.10.0, chosen
on development scenes (docs/decision-layer.md, "How sure completion must be"); the
completion's own quality figures use THRESHOLD."""
SIDES = (16, 32, 64)  # voxels per object-grid side the networks and grids are built for
# (the shipped models: 32; 16 trains in seconds, for tests)
log = logging.getLogger(__name__)


class WeightsMissing(FileNotFoundError):
    pass


class WeightsUnreadable(ValueError):
    """A completion model file that onnxruntime cannot load (corrupt, truncated, not ONNX,
    or a network without the expected inputs)."""


def enforce_constraints(completed: np.ndarray, partial: np.ndarray, free: np.ndarray
                        ) -> np.ndarray:
    """(..., n, n, n) bool: partial ⊆ result and result ∩ free = ∅."""
    return (completed | partial) & ~free


class OnnxCompleter:
    """model.onnx with inputs occupied and (for the free-space network) free, (B, 1, n, n, n)
    float32, and output probability."""

    def __init__(self, path: str | Path, threads: int = 1):
        path = Path(path)
        if not path.exists():
            raise WeightsMissing(f"{path}: no completion model there (train one with "
                                 "`cluttersearch completion train`, or use a shipped one)")
        if not path.is_file():
            raise WeightsUnreadable(f"{path}: not a regular file; a completion model is an "
                                    ".onnx file")
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise ImportError("completion inference needs onnxruntime: "
                              "pip install onnxruntime") from exc
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        try:
            self.session = ort.InferenceSession(str(path), options,
                                                providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own Fail/InvalidProtobuf types
            first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc)
            raise WeightsUnreadable(f"{path}: not a loadable ONNX completion model "
                                    f"({first_line})") from exc
        # networks without the free-space encoder export without the (unused) free input
        self.path = path
        self.inputs = {i.name for i in self.session.get_inputs()}
        self.side = _check_signature(path, self.session)
        _check_shipped(path)
        probe = self._probe()
        if not np.all(np.isfinite(probe)) or probe.min() < 0.0 or probe.max() > 1.0:
            finite = probe[np.isfinite(probe)]
            span = f"{finite.min():.3g}..{finite.max():.3g}" if len(finite) else "none finite"
            raise WeightsUnreadable(f"{path}: the model's output on a probe input is not a "
                                    f"probability (range {span}, "
                                    f"{int(np.sum(~np.isfinite(probe)))} values not finite)")

    def _probe(self) -> np.ndarray:
        """The output on a fixed input: a 6-voxel cube seen, free space in front of it."""
        n = self.side
        partial = np.zeros((1, n, n, n), bool)
        free = np.zeros((1, n, n, n), bool)
        c = n // 2
        partial[0, c - 3:c + 3, c - 3:c + 3, c - 3:c + 3] = True
        free[0, : c - 3] = True
        return self.probabilities(partial, free)

    def probabilities(self, partial: np.ndarray, free: np.ndarray) -> np.ndarray:
        """partial, free: (B, n, n, n) bool -> (B, n, n, n) float32 probabilities."""
        feed = {"occupied": partial[:, None].astype(np.float32)}
        if "free" in self.inputs:
            feed["free"] = free[:, None].astype(np.float32)
        out = self.session.run(["probability"], feed)[0]
        if out.shape != (len(partial), 1, *partial.shape[1:]):
            raise WeightsUnreadable(f"{self.path}: output of shape {out.shape} for an input of "
                                    f"shape {(len(partial), 1, *partial.shape[1:])}")
        return out[:, 0]

    def complete(self, partial: np.ndarray, free: np.ndarray,
                 threshold: float = THRESHOLD) -> np.ndarray:
        """(B, n, n, n) bool completed grids, constraints enforced."""
        return enforce_constraints(self.probabilities(partial, free) >= threshold, partial, free)


def _check_signature(path: Path, session) -> int:
    """The grid side n of a model with the inputs and output the module docstring names."""
    inputs = {i.name: i.shape for i in session.get_inputs()}
    outputs = {o.name: o.shape for o in session.get_outputs()}
    shape = inputs.get("occupied")
    expect = "(B, 1, n, n, n)"
    if (shape is None or len(shape) != 5 or not all(isinstance(v, int) for v in shape[1:])
            or shape[1] != 1 or len(set(shape[2:])) != 1):
        raise WeightsUnreadable(f"{path}: not a completion model (expects an input 'occupied' "
                                f"of shape {expect}; found {inputs})")
    n = int(shape[-1])
    if n not in SIDES:
        raise WeightsUnreadable(f"{path}: a {n}^3 grid; the pipeline takes "
                                f"{' or '.join(f'{r}^3' for r in SIDES)}")
    unknown = set(inputs) - {"occupied", "free"}
    if unknown or ("free" in inputs and list(inputs["free"])[1:] != list(shape[1:])):
        raise WeightsUnreadable(f"{path}: inputs {inputs}; expected 'occupied' and optionally "
                                f"'free', both {expect}")
    out = outputs.get("probability")
    if out is None or len(out) != 5 or list(out[1:]) != [1, n, n, n]:
        raise WeightsUnreadable(f"{path}: expects an output 'probability' of shape "
                                f"(B, 1, {n}, {n}, {n}); found {outputs}")
    return n


def _check_shipped(path: Path) -> None:
    """A shipped model has the SHA-256 its model card records; another is used with a
    warning."""
    from . import WEIGHTS_DIR

    card_path = WEIGHTS_DIR / "model_card.json"
    card = json.loads(card_path.read_text()) if card_path.exists() else {}
    entry = card.get(path.stem) if path.resolve().parent == WEIGHTS_DIR.resolve() else None
    if entry is None or "sha256" not in entry:
        log.warning("%s is not one of the shipped completion models (its figures are not "
                    "the documented ones)", path)
        return
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest != entry["sha256"]:
        raise WeightsUnreadable(f"{path}: a shipped model changed on disk (SHA-256 {digest[:12]}"
                                f"..., the model card records {entry['sha256'][:12]}...); "
                                "reinstall the package or restore the file")
