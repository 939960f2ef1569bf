"""Shape completion with known free space (paper section 4.2): dataset synthesis (`data`),
networks (`model`, needs the [train] extra), training (`train`), torch-free inference
(`infer`), evaluation (`evaluate`) and the agent's completer (`completer`)."""

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"


def model_name(path) -> str:
    """How records name a completion model: "shipped:FILE" for one of the package's weights
    (so that a record does not depend on where the checkout lies), else its path."""
    path = Path(path)
    if path.parent.resolve() == WEIGHTS_DIR:
        return f"shipped:{path.name}"
    return str(path)
