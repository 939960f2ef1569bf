"""Ship trained runs as the package's weights: copy each run's `model.onnx` into
`completion/weights/NAME.onnx`, write `model_card.json` from the runs' training records, and
`reference.npz` (each model's SHA-256 in the card: a changed shipped file is refused on load):
a few fixed inputs and every shipped model's output on them, which the tests
compare against (so a changed export, runtime or file is caught). Torch-free.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np

from ..completion import WEIGHTS_DIR
from ..completion.infer import OnnxCompleter
from .data import load_dataset

SHIPPED = {"a": "a_recgan_unoccluded", "b": "b_recgan_occluded", "c": "c_free_occluded",
           "d": "d_free_clutter", "e": "e_recgan_clutter", "f": "f_free_scenes",
           "g": "g_recgan_scenes"}
REFERENCE_EXAMPLES = 2


def ship(runs: dict[str, Path], reference_data: Path, weights_dir: Path = WEIGHTS_DIR) -> dict:
    """runs: key of SHIPPED -> run folder of `completion train`; reference_data: a dataset
    whose first REFERENCE_EXAMPLES examples become the stored reference inputs. Returns the
    model card."""
    unknown = set(runs) - set(SHIPPED)
    if unknown:
        raise ValueError(f"unknown weights {sorted(unknown)} (expected {sorted(SHIPPED)})")
    card = {}
    card_path = weights_dir / "model_card.json"
    if card_path.exists():
        card = json.loads(card_path.read_text())
    for key, run in runs.items():
        run = Path(run)
        onnx, history = run / "model.onnx", run / "history.json"
        for path in (onnx, history):
            if not path.exists():
                raise FileNotFoundError(f"{path}: missing (is {run} a finished training run?)")
        record = json.loads(history.read_text())["record"]
        shutil.copyfile(onnx, weights_dir / f"{SHIPPED[key]}.onnx")
        config = record["config"]
        card[SHIPPED[key]] = {
            "variant": record["variant"],
            "training_data": " + ".join(Path(p).name for p in record["data"].split()),
            "examples": record["examples"], "steps": record["steps"],
            "seconds": record["seconds"], "batch_size": config["batch_size"],
            "threads": config.get("threads"), "learning_rate": config["learning_rate"],
            "seed": config["seed"],
            "final_reconstruction_loss": round(float(record["final_reconstruction"]), 2),
            "resolution": OnnxCompleter(onnx).side,  # the model card's key
            "sha256": hashlib.sha256(onnx.read_bytes()).hexdigest()}
    card_path.write_text(json.dumps(card, indent=1) + "\n")
    data = load_dataset(reference_data)
    partial = data["partial"][:REFERENCE_EXAMPLES]
    free = data["free"][:REFERENCE_EXAMPLES]
    outputs = {key: OnnxCompleter(weights_dir / f"{name}.onnx").probabilities(partial, free)
               for key, name in SHIPPED.items() if (weights_dir / f"{name}.onnx").exists()}
    np.savez_compressed(weights_dir / "reference.npz", partial=partial.astype(np.uint8),
                        free=free.astype(np.uint8), **outputs)
    return card
