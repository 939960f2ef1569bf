"""A Kinect-like depth noise model.

Axial noise grows with range (Nguyen, Izadi, Lovell 2012: sigma_z = 0.0012 + 0.0019 (z - 0.4)^2
metres); pixels are dropped (depth 0) where the surface is seen at a grazing angle (dropout
probability rising linearly from 0 at GRAZING_START to 1 at 90 degrees) and on depth edges
(neighbouring depth jump above EDGE_JUMP metres, dropped with EDGE_DROPOUT probability).
"""

from __future__ import annotations

from dataclasses import dataclass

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
        """depth: (H, W) float32 metres, 0 = no return -> noisy copy (same shape and dtype)."""
        depth = depth.astype(np.float32, copy=True)
        valid = depth > 0
        z = depth.astype(np.float64)
        sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
        noisy = z + rng.standard_normal(z.shape) * sigma
        # surface normal angle from depth gradients (camera frame)
        h, w = depth.shape
        u, v = np.meshgrid(np.arange(w), np.arange(h))
        x = (u - K[0, 2]) / K[0, 0] * z
        y = (v - K[1, 2]) / K[1, 1] * z
        points = np.stack([x, y, z], axis=-1)
        du = np.gradient(points, axis=1)
        dv = np.gradient(points, axis=0)
        normal = np.cross(du, dv)
        norm = np.linalg.norm(normal, axis=-1)
        ray = points / np.maximum(np.linalg.norm(points, axis=-1, keepdims=True), 1e-9)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.abs(np.sum(normal * ray, axis=-1)) / norm
        angle = np.rad2deg(np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), 0.0, 1.0)))
        p_graze = np.clip((angle - self.grazing_start_deg) / (90.0 - self.grazing_start_deg),
                          0.0, 1.0)
        jump = np.zeros_like(z)
        jump[:, 1:] = np.maximum(jump[:, 1:], np.abs(np.diff(z, axis=1)))
        jump[:, :-1] = np.maximum(jump[:, :-1], np.abs(np.diff(z, axis=1)))
        jump[1:, :] = np.maximum(jump[1:, :], np.abs(np.diff(z, axis=0)))
        jump[:-1, :] = np.maximum(jump[:-1, :], np.abs(np.diff(z, axis=0)))
        p_edge = np.where(jump > self.edge_jump, self.edge_dropout, 0.0)
        p_drop = 1.0 - (1.0 - p_graze) * (1.0 - p_edge)
        drop = rng.random(z.shape) < p_drop
        out = np.where(valid & ~drop, noisy, 0.0).astype(np.float32)
        return out
