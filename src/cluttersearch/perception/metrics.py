"""Unseen-object instance segmentation metrics (as in the OCID / OSD benchmarks).

Overlap precision/recall/F (Xie et al., "Unseen Object Instance Segmentation", 2020): between
every ground-truth object i and predicted segment j, P_ij = |i ∩ j| / |j|, R_ij = |i ∩ j| / |i|,
F_ij their harmonic mean; objects and segments are matched one-to-one by the Hungarian
assignment maximising the summed F; then P = Σ_matched |i ∩ j| / Σ_j |j|, R = Σ_matched |i ∩ j|
/ Σ_i |i| and F = 2PR / (P + R). Also: the fraction of ground-truth objects whose matched IoU is
at least 0.75, over-segmented objects (covered at OVERLAP_SHARE or more by two or more segments)
and under-segmented segments (covering OVERLAP_SHARE or more of two or more objects).
Ground-truth objects smaller than min_pixels are ignored (nothing could find them).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

OVERLAP_SHARE = 0.2
IOU_GOOD = 0.75


@dataclass
class SegmentationScore:
    precision: float
    recall: float
    f_measure: float
    iou75_fraction: float
    objects: int
    segments: int
    over_segmented: int
    under_segmented: int
    # sums kept so that scores can be pooled over many frames
    matched_overlap: float = 0.0
    predicted_pixels: float = 0.0
    true_pixels: float = 0.0
    iou75_objects: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def score_segmentation(predicted: np.ndarray, truth: np.ndarray, min_pixels: int = 150
                       ) -> SegmentationScore:
    """predicted, truth: (H, W) int label images, 0 = background."""
    t_ids, t_sizes = np.unique(truth[truth > 0], return_counts=True)
    t_ids = t_ids[t_sizes >= min_pixels]
    p_ids = np.unique(predicted[predicted > 0])
    keep_truth = np.isin(truth, t_ids)
    t_index = {int(t): k for k, t in enumerate(t_ids)}
    p_index = {int(p): k for k, p in enumerate(p_ids)}
    overlap = np.zeros((len(t_ids), len(p_ids)))
    both = keep_truth & (predicted > 0)
    if np.any(both):
        pairs, counts = np.unique(np.stack([truth[both], predicted[both]]), axis=1,
                                  return_counts=True)
        for (t, p), c in zip(pairs.T, counts, strict=True):
            overlap[t_index[int(t)], p_index[int(p)]] = c
    t_area = np.array([np.count_nonzero(truth == t) for t in t_ids], dtype=np.float64)
    p_area = np.array([np.count_nonzero(predicted == p) for p in p_ids], dtype=np.float64)
    matched = 0.0
    good = 0
    if len(t_ids) and len(p_ids):
        P = overlap / p_area[None, :]
        R = overlap / t_area[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            F = np.nan_to_num(2 * P * R / (P + R))
        rows, cols = linear_sum_assignment(-F)
        matched = float(overlap[rows, cols].sum())
        iou = overlap[rows, cols] / (t_area[rows] + p_area[cols] - overlap[rows, cols])
        good = int(np.count_nonzero(iou >= IOU_GOOD))
    precision = matched / p_area.sum() if p_area.sum() else (1.0 if not len(t_ids) else 0.0)
    recall = matched / t_area.sum() if t_area.sum() else 1.0
    f = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    over = int(np.count_nonzero((overlap / np.maximum(t_area[:, None], 1) >= OVERLAP_SHARE
                                 ).sum(axis=1) >= 2)) if len(p_ids) else 0
    under = int(np.count_nonzero((overlap / np.maximum(t_area[:, None], 1) >= OVERLAP_SHARE
                                  ).sum(axis=0) >= 2)) if len(t_ids) else 0
    return SegmentationScore(precision, recall, f, good / len(t_ids) if len(t_ids) else 1.0,
                             len(t_ids), len(p_ids), over, under, matched,
                             float(p_area.sum()), float(t_area.sum()), good)


def pool(scores: list[SegmentationScore]) -> SegmentationScore:
    """Pixel-pooled overall score of many frames."""
    matched = sum(s.matched_overlap for s in scores)
    pred = sum(s.predicted_pixels for s in scores)
    true = sum(s.true_pixels for s in scores)
    objects = sum(s.objects for s in scores)
    precision = matched / pred if pred else 0.0
    recall = matched / true if true else 0.0
    f = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    good = sum(s.iou75_objects for s in scores)
    return SegmentationScore(precision, recall, f, good / objects if objects else 1.0, objects,
                             sum(s.segments for s in scores),
                             sum(s.over_segmented for s in scores),
                             sum(s.under_segmented for s in scores), matched, pred, true, good)
