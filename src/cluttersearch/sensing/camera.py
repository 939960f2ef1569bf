"""Pinhole camera geometry (OpenCV convention: x right, y down, z forward)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def intrinsics_from_fov(width: int, height: int, fov_y_deg: float) -> np.ndarray:
    """(3, 3) float64 K for square pixels; pixel (u, v) integer indices are pixel centres."""
    fy = (height / 2.0) / np.tan(np.deg2rad(fov_y_deg) / 2.0)
    return np.array([[fy, 0.0, (width - 1) / 2.0], [0.0, fy, (height - 1) / 2.0], [0, 0, 1.0]])


def look_at(position, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) world_from_camera (OpenCV frame) of a camera at `position` looking at `target`."""
    position = np.asarray(position, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.cross(forward, np.array([1.0, 0.0, 0.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    world_from_camera = np.eye(4)
    world_from_camera[:3, 0] = right
    world_from_camera[:3, 1] = down
    world_from_camera[:3, 2] = forward
    world_from_camera[:3, 3] = position
    return world_from_camera


@dataclass(frozen=True)
class PinholeCamera:
    """K: (3, 3); world_from_camera: (4, 4); width, height: pixels."""

    K: np.ndarray
    world_from_camera: np.ndarray
    width: int
    height: int

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """points_world: (N, 3) metres -> (uv (N, 2) float64 pixels, depth (N,) metres)."""
        camera_from_world = np.linalg.inv(self.world_from_camera)
        p = points_world @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.K[0, 0] * p[:, 0] / z + self.K[0, 2]
            v = self.K[1, 1] * p[:, 1] / z + self.K[1, 2]
        return np.column_stack([u, v]), z

    def rays_world(self) -> np.ndarray:
        """(H, W, 3) unit ray directions in the world frame through every pixel centre."""
        return pixel_rays(self.K, self.world_from_camera, self.width, self.height)


def pixel_rays(K: np.ndarray, world_from_camera: np.ndarray, width: int, height: int
               ) -> np.ndarray:
    """(H, W, 3) float64 unit directions, world frame, through each pixel centre."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    d = np.stack([x, y, np.ones_like(x)], axis=-1)
    d = d @ world_from_camera[:3, :3].T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def backproject(depth: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray,
                mask: np.ndarray | None = None) -> np.ndarray:
    """depth: (H, W) float metres (0 or NaN = no return) -> (N, 3) float64 world points of the
    valid pixels (and of `mask`, (H, W) bool, if given), in row-major pixel order."""
    valid = np.isfinite(depth) & (depth > 0)
    if mask is not None:
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth[v, u].astype(np.float64)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    p = np.column_stack([x, y, z])
    return p @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]


def valid_depth(depth: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels with a usable return (finite and > 0)."""
    return np.isfinite(depth) & (depth > 0)
