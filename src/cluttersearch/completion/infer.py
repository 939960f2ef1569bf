"""Torch-free inference of a completion network exported to ONNX (onnxruntime), batched, with
the paper's constraints enforced: every observed voxel stays occupied and no completed voxel
lies in known free space."""

from __future__ import annotations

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
        self.inputs = {i.name for i in self.session.get_inputs()}
        shape = self.session.get_inputs()[0].shape
        if "occupied" not in self.inputs or len(shape) != 5 or not isinstance(shape[-1], int):
            raise WeightsUnreadable(
                f"{path}: not a completion model (expects an input 'occupied' of shape "
                f"(B, 1, n, n, n); found {sorted(self.inputs)} with shape {shape})")
        self.resolution = int(shape[-1])

    def probabilities(self, partial: np.ndarray, free: np.ndarray) -> np.ndarray:
        """partial, free: (B, n, n, n) bool -> (B, n, n, n) float32 probabilities."""
        feed = {"occupied": partial[:, None].astype(np.float32)}
        if "free" in self.inputs:
            feed["free"] = free[:, None].astype(np.float32)
        return self.session.run(["probability"], feed)[0][:, 0]

    def complete(self, partial: np.ndarray, free: np.ndarray,
                 threshold: float = THRESHOLD) -> np.ndarray:
        """(B, n, n, n) bool completed grids, constraints enforced."""
        return enforce_constraints(self.probabilities(partial, free) >= threshold, partial, free)
