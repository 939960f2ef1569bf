"""clear_approach: where a joint path first comes near the belief's occupied or hidden space,
against the slow reference that tests every configuration on the way."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.planning.clear import CLEAR_STEP_RAD, clear_approach, clear_approach_reference

GRID = VoxelGrid.over_box((-0.5, -0.5, 0.0), (0.5, 0.5, 0.5), 0.01)


def one_sphere(q: np.ndarray) -> np.ndarray:
    """A 2 cm sphere at (q0, q1, 0.1) metres: joints 0 and 1 move it over the table."""
    return np.array([[q[0], q[1], 0.1, 0.02]])


def wall(x0: float, x1: float) -> np.ndarray:
    near = np.zeros(GRID.shape, np.uint8)
    xs = GRID.origin[0] + (np.arange(GRID.shape[0]) + 0.5) * GRID.voxel_size
    near[(xs > x0) & (xs < x1)] = 1
    return near


def q(x: float, y: float = 0.0) -> np.ndarray:
    return np.array([x, y, 0, 0, 0, 0, 0], dtype=np.float64)


def test_the_path_is_split_at_the_last_clear_configuration():
    path = np.array([q(-0.4), q(0.0), q(0.4)])
    out, index = clear_approach(path, one_sphere, wall(0.2, 0.3), GRID, margin=0.025)
    assert index == 2 and len(out) == 4  # a waypoint inserted on the second edge
    assert out[2] == pytest.approx(q(0.15))  # 0.15 + 0.045 < 0.2; 0.20 is inside
    assert np.array_equal(out[[0, 1, 3]], path)
    assert clear_approach_reference(path, one_sphere, wall(0.2, 0.3), GRID, 0.025) == 12


def test_a_clear_path_is_kept_whole_and_a_blocked_start_marks_nothing():
    path = np.array([q(-0.4), q(0.0), q(0.1)])
    out, index = clear_approach(path, one_sphere, wall(0.3, 0.4), GRID, margin=0.05)
    assert index == 2 and np.array_equal(out, path)
    out, index = clear_approach(path, one_sphere, wall(-0.45, -0.35), GRID, margin=0.05)
    assert index == 0 and np.array_equal(out, path)


def test_clear_approach_agrees_with_the_reference_on_random_paths(rng):
    for _ in range(30):
        path = np.array([q(*rng.uniform(-0.45, 0.45, 2)) for _ in range(int(rng.integers(2, 5)))])
        near = np.zeros(GRID.shape, np.uint8)
        for _ in range(3):
            i, j = rng.integers(0, 100, 2)
            near[i:i + 8, j:j + 8, :] = 1
        margin = float(rng.uniform(0.0, 0.05))
        out, index = clear_approach(path, one_sphere, near, GRID, margin)
        count = clear_approach_reference(path, one_sphere, near, GRID, margin)
        samples = [path[0]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            n = max(1, int(np.ceil(np.max(np.abs(b - a)) / CLEAR_STEP_RAD)))
            samples += [a + (b - a) * (k / n) for k in range(1, n + 1)]
        if count == 0:
            assert index == 0
        else:  # the marked waypoint is the last clear configuration checked
            assert out[index] == pytest.approx(samples[count - 1])
        assert np.array_equal(out[0], path[0]) and np.array_equal(out[-1], path[-1])
