"""Which machine and libraries an episode ran on, for its record.

An episode is fixed by its seed on one machine: rerun there, it repeats step for step. On
another CPU or another build of the numeric libraries the contact simulation's last bits
differ, and after a few actions the same seed gives another episode (docs/experiments.md,
"Reproducibility across machines"). The record says where it was made, so that a reader
comparing two runs knows whether they can be identical or only alike.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

LIBRARIES = ("numpy", "scipy", "mujoco", "numba", "onnxruntime", "trimesh")
"""The libraries whose versions a record names: those the episode's numbers pass through."""


def _cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what `platform` says, else ""."""
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.lower().startswith("model name") and ":" in line:
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or ""


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def platform_info() -> dict[str, object]:
    """{"machine": "x86_64", "cpu": model name, "system": "Linux", "python": "3.11.9",
    "libraries": {name: version or None}}, read anew for each record."""
    return {"machine": platform.machine(), "cpu": _cpu_model(), "system": platform.system(),
            "python": platform.python_version(),
            "libraries": {name: _version(name) for name in LIBRARIES}}
