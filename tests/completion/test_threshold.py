"""The network output threshold calibrated to the weighted reconstruction loss."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from cluttersearch.completion.infer import OCCUPIED_WEIGHT, THRESHOLD, calibrated_threshold


@pytest.mark.parametrize("q", [0.15, 0.3, 0.5, 0.8])
def test_threshold_is_the_loss_minimiser_for_that_occupancy_probability(q):
    w = OCCUPIED_WEIGHT

    def expected_loss(p):  # a voxel occupied with probability q, predicted p
        return -(w * q * np.log(p) + (1 - w) * (1 - q) * np.log(1 - p))

    best = minimize_scalar(expected_loss, bounds=(1e-6, 1 - 1e-6), method="bounded",
                           options={"xatol": 1e-9}).x
    assert calibrated_threshold(q) == pytest.approx(best, abs=1e-5)


def test_default_threshold_means_more_likely_occupied_than_not():
    assert THRESHOLD == pytest.approx(0.85)
    assert calibrated_threshold(1 - OCCUPIED_WEIGHT) == pytest.approx(0.5)  # 3D-RecGAN's 0.5
