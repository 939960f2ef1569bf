"""A Kinect-like depth noise model.

Axial noise grows with range (Nguyen, Izadi, Lovell 2012: sigma_z = 0.0012 + 0.0019 (z - 0.4)^2
metres); pixels are dropped (depth 0) where the surface is seen at a grazing angle (dropout
probability rising linearly from 0 at GRAZING_START to 1 at 90 degrees) and on depth edges
(neighbouring depth jump above EDGE_JUMP metres, dropped with EDGE_DROPOUT probability).
The dropout probability is a numba kernel (`drop_probability`: 0.13 s of numpy temporaries per
640 x 480 frame before 0.3.0); tests hold the numpy original as its reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

GRAZING_START_DEG = 70.0
EDGE_JUMP = 0.03
EDGE_DROPOUT = 0.5


@dataclass(frozen=True)
class KinectNoise:
    grazing_start_deg: float = GRAZING_START_DEG
    edge_jump: float = EDGE_JUMP
    edge_dropout: float = EDGE_DROPOUT

    def apply(self, depth: np.ndarray, K: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """depth: (H, W) float32 metres, 0 = no return -> noisy copy (same shape and dtype).
        Draws rng.standard_normal then rng.random, each of depth's shape."""
        z = np.ascontiguousarray(depth, dtype=np.float64)
        gauss = rng.standard_normal(z.shape)
        p_drop = drop_probability(z, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]),
                                  float(K[1, 2]), self.grazing_start_deg, self.edge_jump,
                                  self.edge_dropout)
        drop = rng.random(z.shape) < p_drop
        sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
        return np.where((z > 0) & ~drop, z + gauss * sigma, 0.0).astype(np.float32)


@numba.njit(cache=True)
def _gradient(a: np.ndarray, i: int, j: int, h: int, w: int, axis: int) -> float:
    """np.gradient of a (H, W) array at (i, j) along axis 1 (u) or 0 (v): central inside,
    one-sided at the border."""
    if axis == 1:
        if w == 1:
            return 0.0
        if j == 0:
            return a[i, 1] - a[i, 0]
        if j == w - 1:
            return a[i, w - 1] - a[i, w - 2]
        return (a[i, j + 1] - a[i, j - 1]) / 2.0
    if h == 1:
        return 0.0
    if i == 0:
        return a[1, j] - a[0, j]
    if i == h - 1:
        return a[h - 1, j] - a[h - 2, j]
    return (a[i + 1, j] - a[i - 1, j]) / 2.0


@numba.njit(cache=True)
def drop_probability(z: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                     grazing_start_deg: float, edge_jump: float, edge_dropout: float
                     ) -> np.ndarray:
    """(H, W) float64 probability that each pixel of depth z ((H, W) float64 metres) is
    dropped: from the grazing angle of the surface (normal from the depth gradients, camera
    frame) and from depth edges (module docstring). The arithmetic of `drop_probability_
    reference` (tests) pixel by pixel, without its (H, W, 3) temporaries."""
    h, w = z.shape
    x = np.empty((h, w))
    y = np.empty((h, w))
    for i in range(h):
        for j in range(w):
            x[i, j] = (j - cx) / fx * z[i, j]
            y[i, j] = (i - cy) / fy * z[i, j]
    out = np.empty((h, w))
    to_deg = 180.0 / np.pi
    for i in range(h):
        for j in range(w):
            ux = _gradient(x, i, j, h, w, 1)
            uy = _gradient(y, i, j, h, w, 1)
            uz = _gradient(z, i, j, h, w, 1)
            vx = _gradient(x, i, j, h, w, 0)
            vy = _gradient(y, i, j, h, w, 0)
            vz = _gradient(z, i, j, h, w, 0)
            nx = uy * vz - uz * vy
            ny = uz * vx - ux * vz
            nz = ux * vy - uy * vx
            norm = np.sqrt(nx * nx + ny * ny + nz * nz)
            px, py, pz = x[i, j], y[i, j], z[i, j]
            length = max(np.sqrt(px * px + py * py + pz * pz), 1e-9)
            dot = nx * (px / length) + ny * (py / length) + nz * (pz / length)
            cos = abs(dot) / norm if norm > 0 else (np.nan if dot == 0 else np.inf)
            if np.isnan(cos):
                cos = 1.0
            cos = min(max(cos, 0.0), 1.0)
            angle = np.arccos(cos) * to_deg
            p_graze = min(max((angle - grazing_start_deg) / (90.0 - grazing_start_deg), 0.0),
                          1.0)
            jump = 0.0
            if j > 0:
                jump = max(jump, abs(z[i, j] - z[i, j - 1]))
            if j < w - 1:
                jump = max(jump, abs(z[i, j + 1] - z[i, j]))
            if i > 0:
                jump = max(jump, abs(z[i, j] - z[i - 1, j]))
            if i < h - 1:
                jump = max(jump, abs(z[i + 1, j] - z[i, j]))
            p_edge = edge_dropout if jump > edge_jump else 0.0
            out[i, j] = 1.0 - (1.0 - p_graze) * (1.0 - p_edge)
    return out
