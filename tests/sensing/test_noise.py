"""The depth noise model: the numba dropout kernel against the numpy original, and the noisy
frame it gives."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.sensing.noise import KinectNoise, drop_probability
from tests.mapping.test_belief_and_shadows import box_scene_observation


def drop_probability_reference(z: np.ndarray, K: np.ndarray, noise: KinectNoise) -> np.ndarray:
    """The model as first written, in whole-array numpy (slow, obviously the formula)."""
    h, w = z.shape
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    points = np.stack([x, y, z], axis=-1)
    normal = np.cross(np.gradient(points, axis=1), np.gradient(points, axis=0))
    norm = np.linalg.norm(normal, axis=-1)
    ray = points / np.maximum(np.linalg.norm(points, axis=-1, keepdims=True), 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(normal * ray, axis=-1)) / norm
    angle = np.rad2deg(np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), 0.0, 1.0)))
    p_graze = np.clip((angle - noise.grazing_start_deg) / (90.0 - noise.grazing_start_deg),
                      0.0, 1.0)
    jump = np.zeros_like(z)
    jump[:, 1:] = np.maximum(jump[:, 1:], np.abs(np.diff(z, axis=1)))
    jump[:, :-1] = np.maximum(jump[:, :-1], np.abs(np.diff(z, axis=1)))
    jump[1:, :] = np.maximum(jump[1:, :], np.abs(np.diff(z, axis=0)))
    jump[:-1, :] = np.maximum(jump[:-1, :], np.abs(np.diff(z, axis=0)))
    p_edge = np.where(jump > noise.edge_jump, noise.edge_dropout, 0.0)
    return 1.0 - (1.0 - p_graze) * (1.0 - p_edge)


def _frame() -> tuple[np.ndarray, np.ndarray]:
    obs, _ = box_scene_observation([((0.05, -0.03, 0.0), (0.09, 0.03, 0.15)),
                                    ((-0.15, 0.10, 0.0), (-0.11, 0.14, 0.09))], 160, 120)
    return obs.depth.astype(np.float64), obs.K


@pytest.mark.parametrize("shape", [(120, 160), (3, 5), (5, 2), (2, 2)])
def test_the_kernel_equals_the_numpy_reference(shape):
    z, K = _frame()
    if shape != z.shape:
        z = np.random.default_rng(0).uniform(0.0, 2.0, shape)
        z[0, 0] = 0.0
    noise = KinectNoise()
    fast = drop_probability(np.ascontiguousarray(z), K[0, 0], K[1, 1], K[0, 2], K[1, 2],
                            noise.grazing_start_deg, noise.edge_jump, noise.edge_dropout)
    np.testing.assert_allclose(fast, drop_probability_reference(z, K, noise), rtol=0,
                               atol=1e-12)


def test_the_noisy_frame_keeps_the_draws_and_drops_edges_and_grazing_surfaces():
    z, K = _frame()
    noise = KinectNoise()
    out = noise.apply(z.astype(np.float32), K, np.random.default_rng(3))
    rng = np.random.default_rng(3)  # the same draws, in the same order, by hand
    gauss = rng.standard_normal(z.shape)
    drop = rng.random(z.shape) < drop_probability_reference(z, K, noise)
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    expected = np.where((z > 0) & ~drop, z + gauss * sigma, 0.0).astype(np.float32)
    assert out.dtype == np.float32 and out.shape == z.shape
    np.testing.assert_array_equal(out, expected)
    assert 0 < np.count_nonzero((z > 0) & (out == 0)) < np.count_nonzero(z > 0) // 2
