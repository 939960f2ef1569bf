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
    splat_into(z, points_cam, fx, fy, cx, cy, half_size)
    return z


@numba.njit(cache=True)
def splat_into(z, points_cam, fx, fy, cx, cy, half_size):
    """Draw voxels into an existing (H, W) float64 z-buffer in place (as splat_zbuffer; the
    buffer of a union of voxel sets is the elementwise minimum of theirs, so a buffer of the
    voxels that stay can be reused for every motion of the others)."""
    height, width = z.shape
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


@numba.njit(cache=True)
def backproject_valid(depth, K, world_from_camera):
    """depth: (H, W) float metres (NaN or <= 0: no return) -> ((N, 3) float64 world points of
    the valid pixels in row-major order, (H, W) bool valid). The compiled form of
    sensing.camera.backproject (the same arithmetic, one pass, no temporaries)."""
    height, width = depth.shape
    valid = np.zeros((height, width), np.bool_)
    count = 0
    for v in range(height):
        for u in range(width):
            z = depth[v, u]
            if np.isfinite(z) and z > 0:
                valid[v, u] = True
                count += 1
    points = np.empty((count, 3), np.float64)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    r = world_from_camera
    n = 0
    for v in range(height):
        for u in range(width):
            if valid[v, u]:
                z = np.float64(depth[v, u])
                x = (u - cx) / fx * z
                y = (v - cy) / fy * z
                points[n, 0] = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + r[0, 3]
                points[n, 1] = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + r[1, 3]
                points[n, 2] = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + r[2, 3]
                n += 1
    return points, valid


@numba.njit(cache=True)
def voxel_rays(origin_point, endpoints, grid_origin, res, shape):
    """The measured rays that stand for all the others: one per distinct end voxel.

    An end point inside the grid marks its voxel hit; the first point of each hit voxel is kept.
    Of the points outside the grid whose rays cross it, the first of each voxel where such rays
    leave the grid is kept. Kept rays are measured rays, so none passes through a surface the
    camera saw. Returns (kept (M,) int64 indices into endpoints, in order; end_flat (M,)
    int64 flat index of each kept ray's end voxel, -1 when it ends outside the grid; hit
    (nx, ny, nz) bool).
    """
    nx, ny, nz = shape
    hit = np.zeros(shape, np.bool_)
    leaves = np.zeros(shape, np.bool_)
    n = endpoints.shape[0]
    kept = np.empty(n, np.int64)
    end_flat = np.empty(n, np.int64)
    lo = grid_origin
    hi = grid_origin + np.array([nx, ny, nz]) * res
    ox, oy, oz = origin_point[0], origin_point[1], origin_point[2]
    m = 0
    for r in range(n):
        ex, ey, ez = endpoints[r, 0], endpoints[r, 1], endpoints[r, 2]
        ei = int(np.floor((ex - lo[0]) / res))
        ej = int(np.floor((ey - lo[1]) / res))
        ek = int(np.floor((ez - lo[2]) / res))
        if 0 <= ei < nx and 0 <= ej < ny and 0 <= ek < nz:
            if hit[ei, ej, ek]:
                continue
            hit[ei, ej, ek] = True
            end_flat[m] = (ei * ny + ej) * nz + ek
        else:
            dx, dy, dz, length = _direction(ox, oy, oz, ex, ey, ez)
            if length == 0.0:
                continue
            t0, t1 = _clip(ox, oy, oz, dx, dy, dz, length, lo, hi)
            if t0 > t1:
                continue
            ei = min(max(int(np.floor((ox + dx * t1 - lo[0]) / res)), 0), nx - 1)
            ej = min(max(int(np.floor((oy + dy * t1 - lo[1]) / res)), 0), ny - 1)
            ek = min(max(int(np.floor((oz + dz * t1 - lo[2]) / res)), 0), nz - 1)
            if leaves[ei, ej, ek]:
                continue
            leaves[ei, ej, ek] = True
            end_flat[m] = -1
        kept[m] = r
        m += 1
    return kept[:m], end_flat[:m], hit


@numba.njit(cache=True, parallel=True)
def carve_voxel_rays(origin_point, endpoints, grid_origin, res, shape):
    """carve_rays on the rays `voxel_rays` keeps (one per end voxel, like OctoMap's
    discretize=True but casting the measured ray, not one to the voxel's centre): the same hit
    voxels as every ray gives, and free voxels a subset of every ray's: on D1's first frame
    (283k points, 21k rays kept) 307,873 of one ray per point's 309,096 (0.4 % missed). The
    missed voxels lie all along the rays, not only near surfaces: a bundle stays about a voxel
    wide across the whole grid (the camera is a metre away), and 694 of the 1,223 are more
    than 10 voxels from any hit voxel, 657 in columns where rays leave the grid past the
    table's edge. Not the default: the agents succeeded less often with it on the paper's
    scenes, though not on random ones (docs/benchmarks.md). The depth image must be at least
    as dense as the voxels where it matters: at 160x120 a box's bottom voxels, seen through
    once it is gone, are crossed only by rays left out.

    origin_point: (3,) float64 sensor position; endpoints: (N, 3) float64 metres, grid frame.
    Returns (hit, carved): (nx, ny, nz) bool each, disjoint.
    """
    nx, ny, nz = shape
    kept, end_flat, hit = voxel_rays(origin_point, endpoints, grid_origin, res, shape)
    free = np.zeros(shape, np.uint8)
    none = np.zeros((0, 0, 0), np.uint8)
    lo = grid_origin
    hi = grid_origin + np.array([nx, ny, nz]) * res
    ox, oy, oz = origin_point[0], origin_point[1], origin_point[2]
    for m in numba.prange(kept.shape[0]):
        r = kept[m]
        ex, ey, ez = endpoints[r, 0], endpoints[r, 1], endpoints[r, 2]
        dx, dy, dz, length = _direction(ox, oy, oz, ex, ey, ez)
        if length == 0.0:
            continue
        t0, t1 = _clip(ox, oy, oz, dx, dy, dz, length, lo, hi)
        if t0 <= t1:
            _walk(ox, oy, oz, dx, dy, dz, t0, t1, lo, res, nx, ny, nz, free, none,
                  end_flat[m], -1)
    carved = np.zeros(shape, np.bool_)
    for i in numba.prange(nx):
        for j in range(ny):
            for k in range(nz):
                carved[i, j, k] = free[i, j, k] != 0 and not hit[i, j, k]
    return hit, carved


PROJECTIVE_BLOCK = 8  # pixels per side of the max-depth blocks that reject hidden voxels


@numba.njit(cache=True, inline="always")
def _ray_exit(u, v, fx, fy, cx, cy, R, ox, oy, oz, x0, y0, z0, res):
    """Where pixel (u, v)'s ray (from the camera through the pixel, parametrised by camera
    z, metres) leaves the box [x0, x0 + res) x ...: its camera z there, or +inf when the ray
    misses the box or leaves it behind the camera."""
    xn, yn = (u - cx) / fx, (v - cy) / fy
    wx = R[0, 0] * xn + R[0, 1] * yn + R[0, 2]  # world direction, per metre of camera z
    wy = R[1, 0] * xn + R[1, 1] * yn + R[1, 2]
    wz = R[2, 0] * xn + R[2, 1] * yn + R[2, 2]
    t_in, t_out = -_BIG, _BIG
    for o, w, lo in ((ox, wx, x0), (oy, wy, y0), (oz, wz, z0)):
        if abs(w) < 1e-15:
            if o < lo or o >= lo + res:
                return np.inf
        else:
            ta = (lo - o) / w
            tb = (lo + res - o) / w
            if ta > tb:
                ta, tb = tb, ta
            t_in = max(t_in, ta)
            t_out = min(t_out, tb)
    return t_out if t_in < t_out and t_out > 0.0 else np.inf


@numba.njit(cache=True, inline="always")
def _pixel_carves(u, v, depth_m, fx, fy, cx, cy, R, ox, oy, oz, x0, y0, z0, res):
    """Whether pixel (u, v)'s ray (from the camera through the pixel to its measured depth
    depth_m, camera z, metres) leaves the box [x0, x0 + res) x ... before it ends: the box
    is then carved free by that ray, as the voxel walk of carve_rays would mark it."""
    return depth_m > _ray_exit(u, v, fx, fy, cx, cy, R, ox, oy, oz, x0, y0, z0, res)


@numba.njit(cache=True, parallel=True)
def _lattice_projection(world_from_camera, fx, fy, cx, cy, grid_origin, res, shape):
    """Camera depth and pixel coordinates of every voxel corner: (nx+1, ny+1, nz+1) float64
    z (metres; <= 1e-3 behind the camera), u and v (pixels; undefined where z is)."""
    nx, ny, nz = shape
    R = world_from_camera[:3, :3]
    ox, oy, oz = world_from_camera[0, 3], world_from_camera[1, 3], world_from_camera[2, 3]
    z = np.empty((nx + 1, ny + 1, nz + 1))
    u = np.empty((nx + 1, ny + 1, nz + 1))
    v = np.empty((nx + 1, ny + 1, nz + 1))
    for i in numba.prange(nx + 1):
        px = grid_origin[0] + i * res - ox
        for j in range(ny + 1):
            py = grid_origin[1] + j * res - oy
            for k in range(nz + 1):
                pz = grid_origin[2] + k * res - oz
                qx = R[0, 0] * px + R[1, 0] * py + R[2, 0] * pz
                qy = R[0, 1] * px + R[1, 1] * py + R[2, 1] * pz
                qz = R[0, 2] * px + R[1, 2] * py + R[2, 2] * pz
                z[i, j, k] = qz
                if qz > 1e-3:
                    u[i, j, k] = fx * qx / qz + cx
                    v[i, j, k] = fy * qy / qz + cy
                else:
                    u[i, j, k] = 0.0
                    v[i, j, k] = 0.0
    return z, u, v


@numba.njit(cache=True, inline="always")
def _return(z):
    """A depth pixel as float64 metres, -1 where it holds no return (NaN, inf or <= 0): the
    frame read in place instead of a converted copy (a float32 widens exactly)."""
    return np.float64(z) if np.isfinite(z) and z > 0 else -1.0


@numba.njit(cache=True, parallel=True)
def _block_max(depth, block):
    """(H, W) depth -> (ceil(H / block), ceil(W / block)) float64: the largest return of
    each block x block tile, -1 where none of its pixels has one (_return)."""
    height, width = depth.shape
    hb, wb = (height + block - 1) // block, (width + block - 1) // block
    block_max = np.full((hb, wb), -1.0)
    for bv in numba.prange(hb):
        for v in range(bv * block, min((bv + 1) * block, height)):
            for u in range(width):
                value = _return(depth[v, u])
                if value > block_max[bv, u // block]:
                    block_max[bv, u // block] = value
    return block_max


@numba.njit(cache=True)
def _end_voxels(points, grid_origin, res, shape):
    """(N, 3) grid-frame metres -> (nx, ny, nz) bool: the voxels holding a point."""
    nx, ny, nz = shape
    hit = np.zeros(shape, np.bool_)
    for n in range(points.shape[0]):
        i = int(np.floor((points[n, 0] - grid_origin[0]) / res))
        j = int(np.floor((points[n, 1] - grid_origin[1]) / res))
        k = int(np.floor((points[n, 2] - grid_origin[2]) / res))
        if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
            hit[i, j, k] = True
    return hit


@numba.njit(cache=True, inline="always")
def _footprint(lz, lu, lv, i, j, k):
    """Voxel (i, j, k)'s eight corners projected: (behind the camera, zmin, zmax metres
    along the optical axis, umin, umax, vmin, vmax pixels)."""
    zmin, zmax = _BIG, -_BIG
    umin, umax, vmin, vmax = _BIG, -_BIG, _BIG, -_BIG
    for c in range(8):
        a, b, e = i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)
        qz = lz[a, b, e]
        if qz <= 1e-3:
            return True, zmin, zmax, umin, umax, vmin, vmax
        zmin, zmax = min(zmin, qz), max(zmax, qz)
        umin, umax = min(umin, lu[a, b, e]), max(umax, lu[a, b, e])
        vmin, vmax = min(vmin, lv[a, b, e]), max(vmax, lv[a, b, e])
    return False, zmin, zmax, umin, umax, vmin, vmax


@numba.njit(cache=True, parallel=True)
def _voxel_footprints(K, world_from_camera, grid_origin, res, shape, height, width, box):
    """What carve_projective needs of each voxel that does not depend on the frame's depth:
    fills box (nx, ny, nz, 6) ints with its footprint's pixel bounds u0, u1, v0, v1 and the
    pixel nearest its centre uc, vc (u0 = -1: behind the camera or outside the image), and
    returns (near, centre): (nx, ny, nz) float64 camera z of its nearest corner, and the
    depth past which its centre pixel's ray carves it (max of its farthest corner and where
    that ray leaves it, _ray_exit; +inf when that ray cannot)."""
    nx, ny, nz = shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    R = world_from_camera[:3, :3].copy()
    ox, oy, oz = world_from_camera[0, 3], world_from_camera[1, 3], world_from_camera[2, 3]
    lz, lu, lv = _lattice_projection(world_from_camera, fx, fy, cx, cy, grid_origin, res,
                                     shape)
    near = np.full(shape, np.inf)
    centre = np.full(shape, np.inf)
    for ij in numba.prange(nx * ny):
        i, j = ij // ny, ij % ny
        x0 = grid_origin[0] + i * res
        y0 = grid_origin[1] + j * res
        for k in range(nz):
            box[i, j, k, 0] = -1
            behind, zmin, zmax, umin, umax, vmin, vmax = _footprint(lz, lu, lv, i, j, k)
            if behind:
                continue
            u0 = max(int(np.floor(umin)), 0)
            u1 = min(int(np.ceil(umax)), width - 1)
            v0 = max(int(np.floor(vmin)), 0)
            v1 = min(int(np.ceil(vmax)), height - 1)
            if u0 > u1 or v0 > v1:
                continue
            uc = min(max(int(np.floor((umin + umax) / 2 + 0.5)), u0), u1)
            vc = min(max(int(np.floor((vmin + vmax) / 2 + 0.5)), v0), v1)
            box[i, j, k, 0], box[i, j, k, 1], box[i, j, k, 2] = u0, u1, v0
            box[i, j, k, 3], box[i, j, k, 4], box[i, j, k, 5] = v1, uc, vc
            near[i, j, k] = zmin
            z0 = grid_origin[2] + k * res
            centre[i, j, k] = max(zmax, _ray_exit(uc, vc, fx, fy, cx, cy, R, ox, oy, oz,
                                                  x0, y0, z0, res))
    return near, centre


FOOTPRINT_MEMO = 2  # cameras (pose, intrinsics, image size, grid) whose footprints are kept
_footprint_memo: list[tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]]] = []


def voxel_footprints(world_from_camera: np.ndarray, K: np.ndarray, image_shape: tuple[int, int],
                     grid_origin: np.ndarray, res: float, shape: tuple[int, int, int]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """_voxel_footprints for this camera, image size and grid as (box, near, centre),
    remembered for the last FOOTPRINT_MEMO cameras: a fixed head camera sees every voxel at
    the same pixels every frame, so only the depth comparisons are left per frame (about
    15 MB a camera, int16 pixel bounds for images under 32,000 pixels a side). The arrays
    are shared: read only."""
    T = np.ascontiguousarray(world_from_camera, dtype=np.float64)
    K = np.ascontiguousarray(K, dtype=np.float64)
    origin = np.ascontiguousarray(grid_origin, dtype=np.float64)
    height, width = (int(v) for v in image_shape)
    shape = tuple(int(v) for v in shape)
    key = b"".join((T.tobytes(), K.tobytes(), origin.tobytes(),
                    np.array([res, *shape, height, width], np.float64).tobytes()))
    for n, (k, value) in enumerate(_footprint_memo):
        if k == key:
            if n:
                _footprint_memo.insert(0, _footprint_memo.pop(n))
            return value
    box = np.empty((*shape, 6), np.int16 if max(height, width) < 32000 else np.int32)
    near, centre = _voxel_footprints(K, T, origin, float(res), shape, height, width, box)
    value = (box, near, centre)
    for array in value:
        array.flags.writeable = False
    _footprint_memo.insert(0, (key, value))
    del _footprint_memo[FOOTPRINT_MEMO:]
    return value


def carve_projective(depth, K, world_from_camera, points, grid_origin, res, shape):
    """Every pixel's ray, cast from the voxels' side: each voxel looks up the pixels its box
    projects onto and is carved free when one of their rays leaves it before its measured
    end (`_pixel_carves`, exact per ray), the end voxels of `points` being hit. The same
    sets as carve_rays up to floating-point ties (a ray through a voxel's edge or corner),
    found faster because most voxels are settled by one pixel: a voxel whose centre's pixel
    sees past its far corner is free, one that no pixel of its footprint sees past its near
    corner (max depth over PROJECTIVE_BLOCK blocks) is hidden, and only the rest (near
    surfaces and silhouettes) test each pixel of their footprint.

    depth: (H, W) float32 metres along the optical axis (NaN, inf or <= 0: no return);
    K: (3, 3); world_from_camera: (4, 4); points: (N, 3) float64, the valid pixels
    back-projected (backproject_valid), grid frame metres. Returns (hit, carved): (nx, ny,
    nz) bool each, disjoint. What does not depend on the depth (each voxel's footprint) is
    remembered per camera (voxel_footprints).
    """
    box, near, centre = voxel_footprints(world_from_camera, K, depth.shape, grid_origin, res,
                                         shape)
    return _carve_projective(depth, np.ascontiguousarray(K, dtype=np.float64),
                             np.ascontiguousarray(world_from_camera, dtype=np.float64),
                             points, grid_origin, res, shape, box, near, centre)


@numba.njit(cache=True, parallel=True)
def _carve_projective(depth, K, world_from_camera, points, grid_origin, res, shape, box, near,
                      centre):
    """carve_projective given the voxels' footprints (voxel_footprints)."""
    nx, ny, nz = shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    R = world_from_camera[:3, :3].copy()
    ox, oy, oz = world_from_camera[0, 3], world_from_camera[1, 3], world_from_camera[2, 3]
    B = PROJECTIVE_BLOCK
    block_max = _block_max(depth, B)
    hit = _end_voxels(points, grid_origin, res, shape)
    carved = np.zeros(shape, np.bool_)
    for ij in numba.prange(nx * ny):  # columns, not rows: the threads share the work evenly
        i, j = ij // ny, ij % ny
        x0 = grid_origin[0] + i * res
        y0 = grid_origin[1] + j * res
        for k in range(nz):
            if hit[i, j, k]:
                continue
            u0 = np.int64(box[i, j, k, 0])
            if u0 < 0:
                continue
            u1, v0, v1 = np.int64(box[i, j, k, 1]), np.int64(box[i, j, k, 2]), np.int64(
                box[i, j, k, 3])
            uc, vc = np.int64(box[i, j, k, 4]), np.int64(box[i, j, k, 5])
            if _return(depth[vc, uc]) > centre[i, j, k]:
                carved[i, j, k] = True
                continue
            zmin = near[i, j, k]
            seen_past = -1.0
            for bv in range(v0 // B, v1 // B + 1):
                for bu in range(u0 // B, u1 // B + 1):
                    seen_past = max(seen_past, block_max[bv, bu])
            if seen_past <= zmin:
                continue
            z0 = grid_origin[2] + k * res
            found = False
            for vv in range(v0, v1 + 1):
                if found:
                    break
                for uu in range(u0, u1 + 1):
                    dp = _return(depth[vv, uu])
                    if dp > zmin and _pixel_carves(uu, vv, dp, fx, fy, cx,
                                                   cy, R, ox, oy, oz, x0, y0, z0,
                                                   res):
                        found = True
                        break
            carved[i, j, k] = found
    return hit, carved


@numba.njit(cache=True)
def occupied_label_order(labels, log_odds, observed, completed, threshold):
    """Clear the labels of voxels that are not occupied (observed with log_odds > threshold,
    or completed; in place) and group the rest: (flat, starts, values) with flat (M,) int64
    the labelled voxels' flat indices, ascending within each label, labels ascending;
    values (L,) int32 the labels and starts (L + 1,) int64 where each begins in flat.
    threshold: the comparison's dtype (numpy compares float32 log-odds with a float32)."""
    lab = labels.ravel()
    lo, seen, done = log_odds.ravel(), observed.ravel(), completed.ravel()
    top = 0
    for n in range(lab.size):
        if lab[n] != 0 and not ((seen[n] and lo[n] > threshold) or done[n]):
            lab[n] = 0
        elif lab[n] > top:
            top = lab[n]
    counts = np.zeros(top + 2, np.int64)
    for n in range(lab.size):
        if lab[n] > 0:
            counts[lab[n] + 1] += 1
    for m in range(1, top + 2):
        counts[m] += counts[m - 1]
    offsets = counts[:-1].copy()  # where each label's next voxel goes
    flat = np.empty(counts[-1], np.int64)
    for n in range(lab.size):
        if lab[n] > 0:
            flat[offsets[lab[n]]] = n
            offsets[lab[n]] += 1
    used = 0
    for m in range(1, top + 1):
        if counts[m + 1] > counts[m]:
            used += 1
    values = np.empty(used, np.int32)
    starts = np.empty(used + 1, np.int64)
    u = 0
    for m in range(1, top + 1):
        if counts[m + 1] > counts[m]:
            values[u], starts[u] = m, counts[m]
            u += 1
    starts[used] = counts[-1]
    return flat, starts, values


@numba.njit(cache=True, parallel=True)
def update_log_odds(log_odds, observed, hit, carved, hit_step, miss_step, low, high):
    """OctoMap's scan update in place: log_odds (nx, ny, nz) float32 += hit_step where hit,
    += miss_step where carved (disjoint), every voxel clamped to [low, high]; observed (bool)
    |= hit | carved. Steps and bounds float32, as numpy's in-place forms compute them."""
    nx, ny, nz = log_odds.shape
    for i in numba.prange(nx):
        for j in range(ny):
            for k in range(nz):
                value = log_odds[i, j, k]
                if hit[i, j, k]:
                    value = np.float32(value + hit_step)
                    observed[i, j, k] = True
                elif carved[i, j, k]:
                    value = np.float32(value + miss_step)
                    observed[i, j, k] = True
                log_odds[i, j, k] = min(max(value, low), high)
