"""Synthetic RGB-D frames with a known answer: axis-aligned boxes on a table at z = 0, ray-cast
exactly (a slow, obviously-correct renderer for tests)."""

from __future__ import annotations

import numpy as np

from cluttersearch.robot.model import dual_iiwa7
from cluttersearch.sensing.camera import intrinsics_from_fov, look_at
from cluttersearch.types import Observation


def render_boxes(boxes, camera=(0.85, 0.0, 0.75), width=320, height=240) -> Observation:
    """boxes: (lo, hi, rgb, label) each; label 0 is table. The table is grey-beige; depth is
    z-depth in metres; ground_truth_labels hold the labels."""
    K = intrinsics_from_fov(width, height, 45.0)
    T = look_at(camera, (0.0, 0.0, 0.0))
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)],
                    -1) @ T[:3, :3].T
    o = T[:3, 3]
    t_table = -o[2] / rays[..., 2]
    best = np.where(t_table > 0, t_table, np.inf)
    labels = np.zeros((height, width), np.int32)
    rgb = np.zeros((height, width, 3), np.uint8)
    rgb[:] = (200, 180, 150)
    shade = 0.6 + 0.4 * np.abs(rays[..., 2] / np.linalg.norm(rays, axis=-1))
    for lo, hi, colour, label in boxes:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo - o) / rays, (hi - o) / rays
        t0 = np.max(np.minimum(ta, tb), -1)
        t1 = np.min(np.maximum(ta, tb), -1)
        hit = (t0 < t1) & (t0 > 0) & (t0 < best)
        best = np.where(hit, t0, best)
        labels = np.where(hit, label, labels)
        rgb[hit] = (np.array(colour) * shade[hit, None]).astype(np.uint8)
    depth = np.where(np.isfinite(best), best, 0.0).astype(np.float32)  # t = z-depth here
    return Observation(rgb, depth, K, T, dual_iiwa7().parked(), labels)
