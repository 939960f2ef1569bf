"""A frame's world points: computed once per frame, read-only, right."""

import numpy as np
import pytest

from cluttersearch.perception.geometry import _organized_points, organized_points
from cluttersearch.types import Observation


def frame(depth: float) -> Observation:
    K = np.array([[500.0, 0, 32], [0, 500.0, 24], [0, 0, 1]])
    world_from_camera = np.eye(4)
    world_from_camera[:3, 3] = (0.1, -0.2, 1.0)
    d = np.full((48, 64), depth, np.float32)
    d[0, 0] = 0.0  # no return
    return Observation(np.zeros((48, 64, 3), np.uint8), d, K, world_from_camera, {})


def test_points_are_kept_for_the_last_frame_only_and_cannot_be_changed():
    a, b = frame(1.0), frame(2.0)
    pa = organized_points(a)
    assert organized_points(a) is pa
    assert np.isnan(pa[0, 0]).all()
    assert np.allclose(pa[24, 32], (0.1, -0.2, 2.0))  # the principal point, 1 m along z
    with pytest.raises(ValueError):
        pa[1, 1] = 0.0
    pb = organized_points(b)
    assert pb is not pa and np.allclose(pb[24, 32], (0.1, -0.2, 3.0))
    assert np.array_equal(organized_points(a), _organized_points(a), equal_nan=True)
