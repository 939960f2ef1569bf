"""Shape completion with known free space (paper section 4.2): dataset synthesis (`data`),
networks (`model`, needs the [train] extra), training (`train`), torch-free inference
(`infer`), evaluation (`evaluate`) and the agent's completer (`completer`)."""

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
AGENT_MODEL = WEIGHTS_DIR / "f_free_scenes.onnx"
"""The completion agents' network: free space, trained on the agent's own inputs as well
(docs/completion.md); since 0.18.0, before `c_free_occluded.onnx`, which overfills the
occluders into the ball's place (docs/decision-layer.md, "The network that overfills less")."""


def model_name(path) -> str:
    """How records name a completion model: "shipped:FILE" for one of the package's weights
    (so that a record does not depend on where the checkout lies), else its path."""
    path = Path(path)
    if path.parent.resolve() == WEIGHTS_DIR:
        return f"shipped:{path.name}"
    return str(path)
