"""The colour classifier and the oracle segmenter."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.perception.segmenters import (
    OracleSegmenter,
    PerceptionError,
    SegmenterContext,
    make_segmenter,
)
from cluttersearch.perception.target import ColorTargetDetector, rgb_to_hsv
from cluttersearch.types import Observation, Segmentation


def test_hsv_of_the_softball_colour():
    h, s, v = rgb_to_hsv(np.array([[200, 225, 76]], np.uint8))[0]
    assert h == pytest.approx(70.1, abs=0.5) and s > 0.6 and v > 0.85


def test_segment_is_target_only_above_tau():
    rgb = np.zeros((10, 10, 3), np.uint8)
    rgb[:, :] = (196, 40, 32)  # red
    labels = np.zeros((10, 10), np.int32)
    labels[:, :5] = 1
    labels[:, 5:] = 2
    rgb[:, 5:8] = (200, 225, 76)  # 3 of 5 columns of segment 2 are target-coloured
    seg = ColorTargetDetector().detect(rgb, Segmentation(labels, "test"))
    assert seg.target_label == 2
    rgb[:, 5:8] = (196, 40, 32)
    rgb[:, 5:7] = (200, 225, 76)  # 2 of 5 = 0.4 < tau 0.5
    assert ColorTargetDetector().detect(rgb, Segmentation(labels, "test")).target_label == 0


def test_oracle_needs_ground_truth_and_drops_no_return_pixels():
    depth = np.ones((4, 4), np.float32)
    depth[0, 0] = 0.0
    depth[1, 1] = np.nan
    obs = Observation(np.zeros((4, 4, 3), np.uint8), depth, np.eye(3), np.eye(4), np.zeros(7),
                      np.ones((4, 4), np.int32))
    seg = OracleSegmenter().segment(obs)
    assert seg.source == "oracle" and seg.labels[0, 0] == 0 and seg.labels[1, 1] == 0
    real = Observation(obs.rgb, depth, np.eye(3), np.eye(4), np.zeros(7), None)
    with pytest.raises(PerceptionError, match="ground-truth"):
        OracleSegmenter().segment(real)
    with pytest.raises(ValueError, match="available: scenecut, oracle"):
        make_segmenter("sam", SegmenterContext((0, 0, 0), (1, 1, 1)))


@pytest.mark.parametrize("band", [(58.0, 95.0), (0.0, 30.0), (300.0, 360.0), (170.0, 250.0)])
def test_the_compiled_pixel_mask_matches_the_numpy_reference(band):
    grid = np.arange(0, 256, 3)
    colours = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(0)
    colours = np.vstack([colours, rng.integers(0, 256, (200_000, 3)),
                         [[0, 0, 0], [255, 255, 255], [200, 225, 76], [255, 0, 0]]])
    image = colours.astype(np.uint8).reshape(1, -1, 3)
    for detector in (ColorTargetDetector(hue_range=band),
                     ColorTargetDetector(hue_range=band, min_saturation=0.05, min_value=0.05)):
        assert np.array_equal(detector.pixel_mask(image), detector.pixel_mask_reference(image))
