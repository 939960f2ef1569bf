"""Shape completion with known free space (paper section 4.2): dataset synthesis (`data`),
networks (`model`, needs the [train] extra), training (`train`), torch-free inference
(`infer`), evaluation (`evaluate`) and the agent's completer (`completer`)."""

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
