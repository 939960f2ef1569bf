"""The paper's target classifier: per-pixel colour matching in HSV, then a vote per segment.

A pixel is target when its hue lies in hue_range (degrees), its saturation is at least
min_saturation and its value at least min_value (both 0-1). A segment is the target when the
fraction of its pixels classified as target exceeds tau_target (paper: 0.5). The defaults fit
the yellow-green softball, RGB (200, 225, 76), hue 70 degrees.

The per-pixel test runs compiled (`band_mask`: one pass, no temporaries; about 4x the numpy
form on a 640 x 480 frame), with `rgb_to_hsv` kept as its reference (`pixel_mask_reference`):
the two gave the same mask on every one of the 2^24 colours, for four hue bands; the tests
compare them on a grid of colours and random ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..types import Segmentation


def rgb_to_hsv(rgb: np.ndarray) -> np.ndarray:
    """rgb: (..., 3) uint8 -> (..., 3) float64 hue degrees [0, 360), saturation, value [0, 1]."""
    c = rgb.astype(np.float64) / 255.0
    maxc = c.max(axis=-1)
    minc = c.min(axis=-1)
    delta = maxc - minc
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    safe = np.where(delta > 0, delta, 1.0)
    hue = np.where(maxc == r, ((g - b) / safe) % 6.0,
                   np.where(maxc == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0)) * 60.0
    hue = np.where(delta > 0, hue, 0.0)
    sat = np.where(maxc > 0, delta / np.where(maxc > 0, maxc, 1.0), 0.0)
    return np.stack([hue, sat, maxc], axis=-1)


@numba.njit(cache=True)
def band_mask(rgb: np.ndarray, hue_lo: float, hue_hi: float, min_saturation: float,
              min_value: float) -> np.ndarray:
    """(N, 3) uint8 -> (N,) bool: hue within [hue_lo, hue_hi] degrees, saturation and value
    at least their minimums, computed as `rgb_to_hsv` does."""
    n = rgb.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        r = rgb[i, 0] / 255.0
        g = rgb[i, 1] / 255.0
        b = rgb[i, 2] / 255.0
        maxc = max(r, g, b)
        if maxc < min_value:
            continue
        delta = maxc - min(r, g, b)
        sat = delta / maxc if maxc > 0 else 0.0
        if sat < min_saturation:
            continue
        if delta > 0:
            if maxc == r:
                hue = ((g - b) / delta) % 6.0 * 60.0
            elif maxc == g:
                hue = ((b - r) / delta + 2.0) * 60.0
            else:
                hue = ((r - g) / delta + 4.0) * 60.0
        else:
            hue = 0.0
        out[i] = hue_lo <= hue <= hue_hi
    return out


@dataclass(frozen=True)
class ColorTargetDetector:
    hue_range: tuple[float, float] = (58.0, 95.0)  # degrees, the target's hue band
    min_saturation: float = 0.40  # a target pixel's least HSV saturation, 0-1
    min_value: float = 0.30  # a target pixel's least HSV value, 0-1
    tau_target: float = 0.5  # share of a segment's pixels in the band to call it target-coloured

    def pixel_mask(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 -> (H, W) bool target-coloured pixels (`band_mask`)."""
        rgb = np.asarray(rgb, np.uint8)
        flat = np.ascontiguousarray(rgb.reshape(-1, 3))
        return band_mask(flat, float(self.hue_range[0]), float(self.hue_range[1]),
                         float(self.min_saturation), float(self.min_value)
                         ).reshape(rgb.shape[:-1])

    def pixel_mask_reference(self, rgb: np.ndarray) -> np.ndarray:
        """`pixel_mask` from `rgb_to_hsv` (numpy; the reference)."""
        hsv = rgb_to_hsv(rgb)
        return ((hsv[..., 0] >= self.hue_range[0]) & (hsv[..., 0] <= self.hue_range[1])
                & (hsv[..., 1] >= self.min_saturation) & (hsv[..., 2] >= self.min_value))

    def near_band(self, rgb, margin_deg: float = 10.0) -> bool:
        """True when a flat colour (3,) uint8 could pass for the target under the camera's
        lighting: its hue within margin_deg of hue_range, with at least 3/4 of the minimum
        saturation and value (a scene generator keeps clutter colours out of this band)."""
        h, sat, val = rgb_to_hsv(np.asarray(rgb, np.uint8).reshape(1, 3))[0]
        lo, hi = self.hue_range
        return bool(lo - margin_deg <= h <= hi + margin_deg
                    and sat >= 0.75 * self.min_saturation and val >= 0.75 * self.min_value)

    def ranked(self, mask: np.ndarray, labels: np.ndarray) -> list[int]:
        """Labels ((H, W) int32) whose share of target-coloured pixels (mask (H, W) bool)
        exceeds tau_target, highest share first (ties: the lower label)."""
        counts = np.bincount(labels.ravel())
        hits = np.bincount(labels.ravel(), weights=mask.ravel(), minlength=len(counts))
        share = np.divide(hits, counts, out=np.zeros(len(counts)), where=counts > 0)
        share[0] = 0.0
        order = np.argsort(-share, kind="stable")
        return [int(k) for k in order if share[k] > self.tau_target]

    def detect(self, rgb: np.ndarray, segmentation: Segmentation) -> Segmentation:
        """The segmentation with target_label set (0 when no segment passes tau_target)."""
        ranked = self.ranked(self.pixel_mask(rgb), segmentation.labels)
        return Segmentation(labels=segmentation.labels, source=segmentation.source,
                            target_label=ranked[0] if ranked else 0)
