"""Compiled (numba) ray-casting kernels on a dense voxel grid.

Rays are clipped to the grid box and traversed with Amanatides and Woo's exact voxel walk.
The kernels use scalars only (no per-ray allocation) so they run in parallel at full speed.
The slow, obviously-correct references live in tests/mapping/test_raycast.py.
"""

from __future__ import annotations

import numba
import numpy as np

_BIG = 1e30


@numba.njit(cache=True, inline="always")
def _axis_setup(p, d, lo, res, n):
    """Start index, step, first crossing parameter and crossing spacing along one axis."""
    i = int(np.floor((p - lo) / res))
    i = min(max(i, 0), n - 1)
    if d > 0:
        return i, 1, ((lo + (i + 1) * res) - p) / d, res / d
    if d < 0:
        return i, -1, ((lo + i * res) - p) / d, -res / d
    return i, 0, _BIG, _BIG


@numba.njit(cache=True, inline="always")
def _direction(ax, ay, az, bx, by, bz):
    """Unit direction from a to b and the distance between them (length 0: no direction)."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    if length < 1e-9:
        return 0.0, 0.0, 0.0, 0.0
    return dx / length, dy / length, dz / length, length


@numba.njit(cache=True, inline="always")
def _clip(ox, oy, oz, dx, dy, dz, length, lo, hi):
    """[t0, t1] of o + t d, t in [0, length], inside the box lo..hi; t0 > t1 when none."""
    t0, t1 = 0.0, length
    for o, d, a_lo, a_hi in ((ox, dx, lo[0], hi[0]), (oy, dy, lo[1], hi[1]),
                             (oz, dz, lo[2], hi[2])):
        if abs(d) < 1e-12:
            if o < a_lo or o > a_hi:
                return 1.0, 0.0
        else:
            ta = (a_lo - o) / d
            tb = (a_hi - o) / d
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    return t0, t1


@numba.njit(cache=True)
def _walk(ox, oy, oz, dx, dy, dz, t0, t1, lo, res, nx, ny, nz, mark, stop_on,
          end_flat, skip_flat):
    """Walk the voxels of o + t d for t in [t0, t1).

    mark (uint8 grid, may be size 0): set to 1 on each voxel walked, stopping before end_flat.
    stop_on (uint8 grid, may be size 0): return the flat index of the first voxel (other than
    skip_flat) where it is nonzero. Returns -1 when the walk ends without such a voxel.
    """
    t = t0 + 1e-9
    px, py, pz = ox + dx * t, oy + dy * t, oz + dz * t
    i, si, ti, di = _axis_setup(px, dx, lo[0], res, nx)
    j, sj, tj, dj = _axis_setup(py, dy, lo[1], res, ny)
    k, sk, tk, dk = _axis_setup(pz, dz, lo[2], res, nz)
    ti += t
    tj += t
    tk += t
    marking = mark.size > 0
    stopping = stop_on.size > 0
    while t < t1:
        if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
            break
        flat = (i * ny + j) * nz + k
        if flat == end_flat:
            break
        if marking:
            mark[i, j, k] = 1
        if stopping and flat != skip_flat and stop_on[i, j, k] != 0:
            return flat
        if ti <= tj and ti <= tk:
            t = ti
            i += si
            ti += di
        elif tj <= tk:
            t = tj
            j += sj
            tj += dj
        else:
            t = tk
            k += sk
            tk += dk
    return -1


@numba.njit(cache=True, parallel=True)
def carve_rays(origin_point, endpoints, grid_origin, res, shape):
    """Mark the voxels each ray passes before its end point (free) and the end voxel (hit).

    origin_point: (3,) float64 sensor position; endpoints: (N, 3) float64 measured points,
    metres, grid frame. Returns (free, hit): (nx, ny, nz) uint8 each. A ray's end voxel is hit
    only when the end point lies inside the grid; otherwise the ray is free to the grid's edge.
    """
    nx, ny, nz = shape
    free = np.zeros(shape, np.uint8)
    hit = np.zeros(shape, np.uint8)
    none = np.zeros((0, 0, 0), np.uint8)
    lo = grid_origin
    hi = grid_origin + np.array([nx, ny, nz]) * res
    ox, oy, oz = origin_point[0], origin_point[1], origin_point[2]
    for r in numba.prange(endpoints.shape[0]):
        ex, ey, ez = endpoints[r, 0], endpoints[r, 1], endpoints[r, 2]
        dx, dy, dz, length = _direction(ox, oy, oz, ex, ey, ez)
        if length == 0.0:
            continue
        ei = int(np.floor((ex - lo[0]) / res))
        ej = int(np.floor((ey - lo[1]) / res))
        ek = int(np.floor((ez - lo[2]) / res))
        end_flat = -1
        if 0 <= ei < nx and 0 <= ej < ny and 0 <= ek < nz:
            hit[ei, ej, ek] = 1
            end_flat = (ei * ny + ej) * nz + ek
        t0, t1 = _clip(ox, oy, oz, dx, dy, dz, length, lo, hi)
        if t0 <= t1:
            _walk(ox, oy, oz, dx, dy, dz, t0, t1, lo, res, nx, ny, nz, free, none,
                  end_flat, -1)
    return free, hit


@numba.njit(cache=True, parallel=True)
def first_occupied_toward(sources, target_point, occupied, grid_origin, res, shape):
    """For each source point, walk toward target_point (the camera) and return the flat index
    of the first voxel with `occupied` nonzero, other than the source's own voxel, or -1.

    sources: (N, 3) float64 metres; occupied: (nx, ny, nz) uint8. Returns (N,) int64.
    """
    nx, ny, nz = shape
    n = sources.shape[0]
    out = np.full(n, -1, np.int64)
    none = np.zeros((0, 0, 0), np.uint8)
    lo = grid_origin
    hi = grid_origin + np.array([nx, ny, nz]) * res
    tx, ty, tz = target_point[0], target_point[1], target_point[2]
    for r in numba.prange(n):
        sx, sy, sz = sources[r, 0], sources[r, 1], sources[r, 2]
        dx, dy, dz, length = _direction(sx, sy, sz, tx, ty, tz)
        if length == 0.0:
            continue
        t0, t1 = _clip(sx, sy, sz, dx, dy, dz, length, lo, hi)
        if t0 > t1:
            continue
        own = ((int(np.floor((sx - lo[0]) / res)) * ny + int(np.floor((sy - lo[1]) / res))) * nz
               + int(np.floor((sz - lo[2]) / res)))
        out[r] = _walk(sx, sy, sz, dx, dy, dz, t0, t1, lo, res, nx, ny, nz, none, occupied,
                       -1, own)
    return out


@numba.njit(cache=True)
def label_points(points, point_labels, grid_origin, res, labels):
    """Write each point's label (> 0) into the voxel it falls in, in point order (the last
    point of a voxel wins, deterministically). points: (N, 3) float64; point_labels: (N,)
    int32; labels: (nx, ny, nz) int32, updated in place."""
    nx, ny, nz = labels.shape
    for n in range(points.shape[0]):
        lab = point_labels[n]
        if lab <= 0:
            continue
        i = int(np.floor((points[n, 0] - grid_origin[0]) / res))
        j = int(np.floor((points[n, 1] - grid_origin[1]) / res))
        k = int(np.floor((points[n, 2] - grid_origin[2]) / res))
        if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
            labels[i, j, k] = lab


@numba.njit(cache=True)
def splat_zbuffer(points_cam, fx, fy, cx, cy, width, height, half_size):
    """Z-buffer of voxels seen from a camera: each voxel centre (camera frame, (N, 3) metres)
    is drawn as a square of its projected footprint (half_size metres). -> (H, W) float64
    depth of the nearest voxel front, inf where empty."""
    z = np.full((height, width), np.inf)
    for n in range(points_cam.shape[0]):
        px, py, pz = points_cam[n, 0], points_cam[n, 1], points_cam[n, 2]
        if pz <= 1e-3:
            continue
        u = fx * px / pz + cx
        v = fy * py / pz + cy
        ru = fx * half_size / pz
        rv = fy * half_size / pz
        u0 = max(int(np.floor(u - ru + 0.5)), 0)
        u1 = min(int(np.floor(u + ru + 0.5)), width - 1)
        v0 = max(int(np.floor(v - rv + 0.5)), 0)
        v1 = min(int(np.floor(v + rv + 0.5)), height - 1)
        front = pz - half_size
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
                if front < z[vv, uu]:
                    z[vv, uu] = front
    return z
