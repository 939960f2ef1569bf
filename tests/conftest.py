"""Shared fixtures: small scenes built in code, the shared YCB folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cluttersearch  # noqa: F401  (chooses MuJoCo's GL backend before any test imports mujoco)

SHARED_YCB = Path(__file__).resolve().parents[2] / "shared" / "objects" / "ycb"
SCENES = Path(__file__).resolve().parents[1] / "src" / "cluttersearch" / "scenes"


@pytest.fixture(scope="session")
def shared_ycb() -> Path:
    if not SHARED_YCB.is_dir():
        pytest.skip(f"the shared YCB test meshes are not at {SHARED_YCB} (they lie beside a "
                    "checkout in the developers' workplace)")
    return SHARED_YCB


def scene_dict(**overrides):
    data = {
        "format": 1,
        "name": "test",
        "target": {"shape": "sphere", "radius": 0.04, "color": [200, 225, 76],
                   "position": [-0.05, 0.1]},
        "objects": [],
    }
    data.update(overrides)
    return data


@pytest.fixture
def rng():
    return np.random.default_rng(0)
