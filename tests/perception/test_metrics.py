"""The segmentation metrics on hand-made label images with known scores."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.perception.metrics import pool, score_segmentation


def test_perfect_segmentation():
    truth = np.zeros((40, 40), int)
    truth[:20, :20] = 1
    truth[20:, 20:] = 2
    s = score_segmentation(truth * 7, truth, min_pixels=1)  # ids need not match
    assert (s.precision, s.recall, s.f_measure, s.iou75_fraction) == (1, 1, 1, 1)
    assert s.over_segmented == s.under_segmented == 0


def test_known_partial_scores():
    truth = np.zeros((10, 10), int)
    truth[:, :5] = 1  # 50 px
    truth[:, 5:] = 2  # 50 px
    pred = np.zeros((10, 10), int)
    pred[:, :8] = 1  # covers all of 1 and 30 px of 2
    s = score_segmentation(pred, truth, min_pixels=1)
    # segment 1 matches object 1: overlap 50; precision 50/80, recall 50/100
    assert s.precision == pytest.approx(50 / 80)
    assert s.recall == pytest.approx(0.5)
    assert s.f_measure == pytest.approx(2 * 0.625 * 0.5 / 1.125)
    assert s.iou75_fraction == 0.0  # IoU 50/80 < 0.75, object 2 unmatched
    assert s.under_segmented == 1 and s.over_segmented == 0


def test_over_segmentation_and_pooling():
    truth = np.zeros((10, 10), int)
    truth[:, :] = 1
    pred = np.zeros((10, 10), int)
    pred[:5] = 1
    pred[5:] = 2
    s = score_segmentation(pred, truth, min_pixels=1)
    assert s.over_segmented == 1 and s.precision == 0.5 and s.recall == 0.5
    both = pool([s, score_segmentation(truth, truth, min_pixels=1)])
    assert both.precision == pytest.approx(150 / 200) and both.objects == 2


def test_small_objects_are_ignored_and_empty_is_defined():
    truth = np.zeros((10, 10), int)
    truth[0, 0] = 1
    s = score_segmentation(np.zeros_like(truth), truth, min_pixels=5)
    assert s.objects == 0 and s.recall == 1.0
