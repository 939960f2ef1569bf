"""Per-pixel geometry of an RGB-D frame: world points, normals, the table plane, the robot mask.

All images are (H, W); points and normals (H, W, 3) float64 in the world (table) frame, NaN where
the depth has no return.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from ..types import Observation


@functools.lru_cache(maxsize=4)
def _pixel_grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """((H, W), (H, W)) float64 column and row of every pixel, read-only."""
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    u.flags.writeable = v.flags.writeable = False
    return u, v


def organized_points(observation: Observation) -> np.ndarray:
    """(H, W, 3) world points of every pixel; NaN where depth is 0 or NaN."""
    depth = observation.depth.astype(np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    K = observation.K
    u, v = _pixel_grid(*depth.shape)
    z = np.where(valid, depth, np.nan)
    cam = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=-1)
    T = observation.world_from_camera
    return cam @ T[:3, :3].T + T[:3, 3]


def estimate_normals(points: np.ndarray, camera_position: np.ndarray, window: int = 5
                     ) -> np.ndarray:
    """(H, W, 3) unit normals facing the camera, from smoothed image-space tangents; NaN where
    undefined. points: (H, W, 3) with NaN holes. The smoothing is scipy's; the tangents'
    cross product, its normalisation and the flip toward the camera are one compiled pass
    (`_normals_of_smoothed`, the same arithmetic in the same order as
    `estimate_normals_reference`)."""
    valid = np.all(np.isfinite(points), axis=-1)
    filled = np.where(valid[..., None], points, 0.0)
    weight = ndimage.uniform_filter(valid.astype(np.float64), window)
    smooth = np.stack([ndimage.uniform_filter(filled[..., k], window) for k in range(3)], -1)
    smooth = smooth / np.maximum(weight, 1e-9)[..., None]
    return _normals_of_smoothed(smooth, np.ascontiguousarray(points, dtype=np.float64), valid,
                                np.asarray(camera_position, np.float64))


@numba.njit(cache=True)
def _normals_of_smoothed(smooth, points, valid, camera):
    """(H, W, 3) the unit cross product of the central differences of (H, W, 3) smoothed
    points along the rows and the columns (zero at the image's border), turned toward the
    (3,) camera; NaN where (H, W) valid is False or the product vanishes."""
    h, w = smooth.shape[0], smooth.shape[1]
    out = np.empty((h, w, 3))
    for i in range(h):
        for j in range(w):
            a0 = a1 = a2 = 0.0
            b0 = b1 = b2 = 0.0
            if 0 < j < w - 1:
                a0 = smooth[i, j + 1, 0] - smooth[i, j - 1, 0]
                a1 = smooth[i, j + 1, 1] - smooth[i, j - 1, 1]
                a2 = smooth[i, j + 1, 2] - smooth[i, j - 1, 2]
            if 0 < i < h - 1:
                b0 = smooth[i + 1, j, 0] - smooth[i - 1, j, 0]
                b1 = smooth[i + 1, j, 1] - smooth[i - 1, j, 1]
                b2 = smooth[i + 1, j, 2] - smooth[i - 1, j, 2]
            n0 = a1 * b2 - a2 * b1
            n1 = a2 * b0 - a0 * b2
            n2 = a0 * b1 - a1 * b0
            norm = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if not valid[i, j] or norm < 1e-12:
                out[i, j, 0] = out[i, j, 1] = out[i, j, 2] = np.nan
                continue
            scale = max(norm, 1e-12)
            n0, n1, n2 = n0 / scale, n1 / scale, n2 / scale
            t0 = camera[0] - points[i, j, 0]
            t1 = camera[1] - points[i, j, 1]
            t2 = camera[2] - points[i, j, 2]
            if n0 * t0 + n1 * t1 + n2 * t2 < 0:
                n0, n1, n2 = -n0, -n1, -n2
            out[i, j, 0], out[i, j, 1], out[i, j, 2] = n0, n1, n2
    return out


def estimate_normals_reference(points: np.ndarray, camera_position: np.ndarray, window: int = 5
                     ) -> np.ndarray:
    """`estimate_normals` in numpy (the form before 0.14.0, kept for the tests)."""
    valid = np.all(np.isfinite(points), axis=-1)
    filled = np.where(valid[..., None], points, 0.0)
    weight = ndimage.uniform_filter(valid.astype(np.float64), window)
    smooth = np.stack([ndimage.uniform_filter(filled[..., k], window) for k in range(3)], -1)
    smooth = smooth / np.maximum(weight, 1e-9)[..., None]
    du = np.zeros_like(smooth)
    dv = np.zeros_like(smooth)
    du[:, 1:-1] = smooth[:, 2:] - smooth[:, :-2]
    dv[1:-1] = smooth[2:] - smooth[:-2]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    n = n / np.maximum(norm, 1e-12)
    to_camera = camera_position - points
    flip = np.sum(n * to_camera, axis=-1) < 0
    n[flip] *= -1
    n[~valid | (norm[..., 0] < 1e-12)] = np.nan
    return n


@dataclass(frozen=True)
class Plane:
    """Points p with normal . p + offset = 0; normal (3,) unit, pointing up (z > 0)."""

    normal: np.ndarray
    offset: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance above the plane, metres, for (..., 3) points."""
        return points @ self.normal + self.offset


def fit_table_plane(points: np.ndarray, rng: np.random.Generator, iterations: int = 100,
                    tolerance: float = 0.006, max_tilt_deg: float = 15.0,
                    min_fraction_of_best: float = 0.3) -> Plane | None:
    """RANSAC for the table: among near-horizontal planes (tilt below max_tilt_deg) with at least
    min_fraction_of_best of the best plane's inliers, the lowest (box tops are planes too, and
    clutter may cover most of the table). points: (N, 3) world metres. None if N < 3."""
    n = len(points)
    if n < 3:
        return None
    sample = points[rng.choice(n, size=min(n, 8000), replace=False)]
    cos_tilt = np.cos(np.deg2rad(max_tilt_deg))
    found: list[tuple[int, float, np.ndarray, float]] = []
    for _ in range(iterations):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-9:
            continue
        normal /= norm
        if normal[2] < 0:
            normal = -normal
        if normal[2] < cos_tilt:
            continue
        offset = -float(normal @ a)
        inliers = int(np.count_nonzero(np.abs(sample @ normal + offset) < tolerance))
        found.append((inliers, -offset / normal[2], normal, offset))
    if not found:
        return None
    best = max(f[0] for f in found)
    candidates = [f for f in found if f[0] >= min_fraction_of_best * best]
    _, _, normal, offset = min(candidates, key=lambda f: f[1])
    inliers = sample[np.abs(sample @ normal + offset) < tolerance]
    centre = inliers.mean(axis=0)
    _, _, vt = np.linalg.svd(inliers - centre, full_matrices=False)
    refined = vt[2] if vt[2][2] > 0 else -vt[2]
    return Plane(refined, -float(refined @ centre))


def spheres_near_box(spheres: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     margin: float) -> np.ndarray:
    """The rows of (S, 4) spheres (centre, radius; metres) that, grown by margin, may reach
    the axis-aligned box lower-upper (3,): those farther from it hold none of its points, so
    `points_in_spheres` of points inside the box gives the same answer with the rest. Kept
    generously (1 mm more), never dropped wrongly."""
    nearest = np.clip(spheres[:, :3], lower, upper)
    reach = spheres[:, 3] + margin + 1e-3
    return spheres[((spheres[:, :3] - nearest) ** 2).sum(axis=1) <= reach ** 2]


@numba.njit(cache=True, parallel=True)
def points_in_spheres(points, spheres, margin):
    """(N,) bool: which of (N, 3) points lie within any (S, 4) sphere grown by margin metres."""
    out = np.zeros(points.shape[0], np.bool_)
    for i in numba.prange(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        for s in range(spheres.shape[0]):
            r = spheres[s, 3] + margin
            dx, dy, dz = px - spheres[s, 0], py - spheres[s, 1], pz - spheres[s, 2]
            if dx * dx + dy * dy + dz * dz < r * r:
                out[i] = True
                break
    return out


@numba.njit(cache=True)
def valid_and_inside(points, lower, upper):
    """((H, W) bool, (H, W) bool): the pixels whose (H, W, 3) point is finite, and those of
    them within the box lower-upper (3,) metres, bounds included (one pass; the numpy form is
    `valid_and_inside_reference`)."""
    h, w = points.shape[0], points.shape[1]
    valid = np.zeros((h, w), np.bool_)
    inside = np.zeros((h, w), np.bool_)
    for i in range(h):
        for j in range(w):
            x, y, z = points[i, j, 0], points[i, j, 1], points[i, j, 2]
            if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)):
                continue
            valid[i, j] = True
            inside[i, j] = (lower[0] <= x <= upper[0] and lower[1] <= y <= upper[1]
                            and lower[2] <= z <= upper[2])
    return valid, inside


def valid_and_inside_reference(points: np.ndarray, lower: np.ndarray, upper: np.ndarray
                               ) -> tuple[np.ndarray, np.ndarray]:
    """`valid_and_inside` in numpy (kept for the tests)."""
    valid = np.all(np.isfinite(points), axis=-1)
    return valid, valid & np.all((points >= lower) & (points <= upper), axis=-1)
