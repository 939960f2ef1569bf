"""The SHA-256 of a file an episode record names (its scene file, its completion model), so
that a campaign can tell whether a record was made from the same inputs."""

from __future__ import annotations

import hashlib
from pathlib import Path


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
