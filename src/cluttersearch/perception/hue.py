"""Measure a target's hue band from a photo of it, for a scene's `[target] hue_range`.

The colour test (perception/target.py: ColorTargetDetector) calls a pixel the target's when
its hue lies in a band and it is saturated and bright enough. Under another camera or light
the softball's hue moves, so the band is measured, not guessed: the pixels inside a box drawn
around the target, kept when they pass the detector's saturation and value minima, give the
band (their 2nd to 98th hue percentiles widened by a margin); the rest of the image says how
much clutter the band would also take for the target.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .target import ColorTargetDetector, rgb_to_hsv

BAND_PERCENTILES = (2.0, 98.0)
BAND_MARGIN_DEG = 3.0
MIN_PIXELS = 50  # fewer kept pixels than this: too few to measure a band


@dataclass(frozen=True)
class HueBand:
    """hue_range: [min, max] degrees for the scene file; pixels: box pixels measured;
    median_deg: their median hue; outside_share: share of the saturated, bright pixels
    outside the box whose hue falls in the band (look-alikes the colour test would take)."""

    hue_range: tuple[float, float]
    pixels: int
    box_pixels: int
    median_deg: float
    outside_share: float

    def as_dict(self) -> dict:
        return {**asdict(self), "hue_range": [round(v, 1) for v in self.hue_range]}


def measure_hue_band(rgb: np.ndarray, box: tuple[int, int, int, int],
                     detector: ColorTargetDetector | None = None) -> HueBand:
    """rgb: (H, W, 3) uint8; box: (x0, y0, x1, y1) pixels, x1 and y1 excluded, around the
    target. Raises ValueError when the box is empty or outside the image, or holds fewer
    than MIN_PIXELS saturated, bright pixels."""
    detector = detector or ColorTargetDetector()
    h, w = rgb.shape[:2]
    x0, y0, x1, y1 = (int(v) for v in box)
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise ValueError(f"box {list(box)} is not inside the {w} x {h} image with x0 < x1 and "
                         "y0 < y1")
    hsv = rgb_to_hsv(rgb)
    vivid = (hsv[..., 1] >= detector.min_saturation) & (hsv[..., 2] >= detector.min_value)
    inside = np.zeros((h, w), bool)
    inside[y0:y1, x0:x1] = True
    hues = hsv[..., 0][inside & vivid]
    if len(hues) < MIN_PIXELS:
        raise ValueError(f"only {len(hues)} pixels in the box are saturated and bright enough "
                         f"(saturation >= {detector.min_saturation}, value >= "
                         f"{detector.min_value}); draw the box on the target itself")
    lo, hi = np.percentile(hues, BAND_PERCENTILES)
    if hi - lo > 180.0:
        raise ValueError(f"the box's hues span {lo:.0f}-{hi:.0f} degrees: a band across 0/360 "
                         "(red) or a box on several colours; the colour test takes one "
                         "[min, max] band")
    lo, hi = max(0.0, lo - BAND_MARGIN_DEG), min(360.0, hi + BAND_MARGIN_DEG)
    median = float(np.median(hues))
    out_hues = hsv[..., 0][~inside & vivid]
    in_band = (out_hues >= lo) & (out_hues <= hi)
    share = float(in_band.mean()) if len(out_hues) else 0.0
    return HueBand((float(lo), float(hi)), int(len(hues)), int(inside.sum()), median, share)
