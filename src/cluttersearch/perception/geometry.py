"""Per-pixel geometry of an RGB-D frame: world points, normals, the table plane, the robot mask.

All images are (H, W); points and normals (H, W, 3) float64 in the world (table) frame, NaN where
the depth has no return.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from ..types import Observation


def organized_points(observation: Observation) -> np.ndarray:
    """(H, W, 3) world points of every pixel; NaN where depth is 0 or NaN. One compiled pass
    (`_organized_points`); before 0.14.0 numpy's (`organized_points_reference`), whose
    matrix product goes through BLAS: the two differ by a few 1e-16 m, and this one gives
    the same bits on every machine."""
    return _organized_points(np.ascontiguousarray(observation.depth),
                             np.ascontiguousarray(observation.K, dtype=np.float64),
                             np.ascontiguousarray(observation.world_from_camera,
                                                  dtype=np.float64))


@numba.njit(cache=True)
def _organized_points(depth, K, world_from_camera):
    h, w = depth.shape
    out = np.empty((h, w, 3))
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    T = world_from_camera
    for i in range(h):
        for j in range(w):
            z = np.float64(depth[i, j])
            if not (np.isfinite(z) and z > 0):
                out[i, j, 0] = out[i, j, 1] = out[i, j, 2] = np.nan
                continue
            x = (j - cx) / fx * z
            y = (i - cy) / fy * z
            for r in range(3):
                out[i, j, r] = x * T[r, 0] + y * T[r, 1] + z * T[r, 2] + T[r, 3]
    return out


def organized_points_reference(observation: Observation) -> np.ndarray:
    """`organized_points` in numpy (the form before 0.14.0, kept for the tests)."""
    depth = observation.depth.astype(np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    K = observation.K
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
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
    clutter may cover most of the table). points: (N, 3) world metres. None if N < 3. The
    hypotheses are scored in one compiled pass (`_plane_hypotheses`, from the same random
    draws as `fit_table_plane_reference`)."""
    n = len(points)
    if n < 3:
        return None
    sample = np.ascontiguousarray(points[rng.choice(n, size=min(n, 8000), replace=False)],
                                  dtype=np.float64)
    cos_tilt = float(np.cos(np.deg2rad(max_tilt_deg)))
    picks = np.array([rng.choice(len(sample), 3, replace=False) for _ in range(iterations)],
                     np.int64).reshape(-1, 3)
    kept, inliers, normals, offsets = _plane_hypotheses(sample, picks, cos_tilt, tolerance)
    found = [(int(inliers[k]), -float(offsets[k]) / normals[k, 2], normals[k],
              float(offsets[k])) for k in np.flatnonzero(kept)]
    if not found:
        return None
    return _best_plane(found, sample, tolerance, min_fraction_of_best)


@numba.njit(cache=True)
def _plane_hypotheses(sample, picks, cos_tilt, tolerance):
    """RANSAC's hypotheses, one per row of (K, 3) picks into the (N, 3) sample: ((K,) bool
    kept (not degenerate, tilted at most acos(cos_tilt)), (K,) int64 inliers within
    tolerance metres, (K, 3) unit normals pointing up, (K,) offsets)."""
    k_all = picks.shape[0]
    kept = np.zeros(k_all, np.bool_)
    inliers = np.zeros(k_all, np.int64)
    normals = np.zeros((k_all, 3))
    offsets = np.zeros(k_all)
    for k in range(k_all):
        a, b, c = sample[picks[k, 0]], sample[picks[k, 1]], sample[picks[k, 2]]
        u0, u1, u2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        v0, v1, v2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
        n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
        norm = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if norm < 1e-9:
            continue
        n0, n1, n2 = n0 / norm, n1 / norm, n2 / norm
        if n2 < 0:
            n0, n1, n2 = -n0, -n1, -n2
        if n2 < cos_tilt:
            continue
        offset = -(n0 * a[0] + n1 * a[1] + n2 * a[2])
        count = 0
        for i in range(sample.shape[0]):
            if abs(n0 * sample[i, 0] + n1 * sample[i, 1] + n2 * sample[i, 2] + offset) < tolerance:
                count += 1
        kept[k] = True
        inliers[k] = count
        normals[k, 0], normals[k, 1], normals[k, 2] = n0, n1, n2
        offsets[k] = offset
    return kept, inliers, normals, offsets


def fit_table_plane_reference(points: np.ndarray, rng: np.random.Generator,
                              iterations: int = 100, tolerance: float = 0.006,
                              max_tilt_deg: float = 15.0, min_fraction_of_best: float = 0.3
                              ) -> Plane | None:
    """`fit_table_plane` with numpy's hypotheses (the form before 0.14.0, kept for the
    tests; its dot products go through BLAS, so its planes differ by about 1e-16)."""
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
    return _best_plane(found, sample, tolerance, min_fraction_of_best)


def _best_plane(found: list[tuple[int, float, np.ndarray, float]], sample: np.ndarray,
                tolerance: float, min_fraction_of_best: float) -> Plane:
    """Among the hypotheses (inliers, height at the origin, normal, offset) with at least
    min_fraction_of_best of the best's inliers, the lowest, refined by SVD on its inliers."""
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
