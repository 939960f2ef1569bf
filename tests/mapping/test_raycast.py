"""The compiled ray-casting kernels against slow, obviously-correct references."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.raycast import (
    backproject_valid,
    carve_rays,
    carve_voxel_rays,
    first_occupied_toward,
)
from cluttersearch.sensing.camera import backproject


def segment_slab(a, b, lo, hi) -> tuple[float, float] | None:
    """Slab test (reference): (t0, t1), the part of a + t (b - a), t in [0, 1], inside the box
    [lo, hi], or None when the segment misses it."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if a[k] < lo[k] or a[k] > hi[k]:
                return None
            continue
        ta, tb = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return (t0, t1) if t0 <= t1 else None


def segment_hits_box(a, b, lo, hi) -> bool:
    """Does the segment a->b pass through the box [lo, hi] (more than touch it)?"""
    part = segment_slab(a, b, lo, hi)
    return part is not None and part[0] < part[1]


def reference_carve(origin, endpoints, grid: VoxelGrid):
    free = np.zeros(grid.shape, np.uint8)
    hit = np.zeros(grid.shape, np.uint8)
    for e in endpoints:
        end = tuple(grid.index_of(e[None])[0])
        end_inside = bool(grid.inside(np.array([end]))[0])
        if end_inside:
            hit[end] = 1
        for idx in np.ndindex(*grid.shape):
            if end_inside and idx == end:
                continue
            lo = grid.origin + np.array(idx) * grid.voxel_size
            if segment_hits_box(origin, e, lo, lo + grid.voxel_size):
                # voxels beyond the end voxel along the ray are not passed
                free[idx] = 1
    return free, hit


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_carve_equals_reference_on_random_rays(seed):
    rng = np.random.default_rng(seed)
    grid = VoxelGrid(np.array([-0.05, -0.04, 0.0]), 0.01, (7, 9, 5))
    origin = np.array([0.3, 0.2, 0.25]) + rng.uniform(-0.02, 0.02, 3)
    endpoints = rng.uniform(grid.origin - 0.02, grid.upper + 0.02, size=(int(
        rng.integers(5, 17)), 3))
    free, hit = carve_rays(origin, endpoints, grid.origin, grid.voxel_size, grid.shape)
    ref_free, ref_hit = reference_carve(origin, endpoints, grid)
    assert np.array_equal(hit, ref_hit)
    # the kernel stops a ray at its end voxel; the reference segment also ends at the end point,
    # so the two agree except where another ray's end voxel sits on this ray (both mark it)
    assert np.array_equal(free, ref_free)


def test_first_occupied_matches_brute_force():
    rng = np.random.default_rng(3)
    grid = VoxelGrid(np.zeros(3), 0.01, (10, 10, 10))
    occupied = (rng.random(grid.shape) < 0.08).astype(np.uint8)
    camera = np.array([0.3, 0.25, 0.3])
    sources = rng.uniform(0.0, 0.1, size=(40, 3))
    got = first_occupied_toward(sources, camera, occupied, grid.origin, grid.voxel_size,
                                grid.shape)
    for s, flat in zip(sources, got, strict=True):
        own = tuple(grid.index_of(s[None])[0])
        best, best_t = -1, np.inf
        for idx in zip(*np.nonzero(occupied), strict=True):
            if idx == own:
                continue
            lo = grid.origin + np.array(idx) * grid.voxel_size
            hi = lo + grid.voxel_size
            d = camera - s
            t0, t1 = 0.0, 1.0
            ok = True
            for k in range(3):
                ta, tb = (lo[k] - s[k]) / d[k], (hi[k] - s[k]) / d[k]
                t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
            ok = t0 < t1
            if ok and t0 < best_t:
                best_t, best = t0, int(np.ravel_multi_index(idx, grid.shape))
        assert flat == best


def segment_exit(a, b, lo, hi) -> float | None:
    """Largest t in [0, 1] with a + t (b - a) in the box [lo, hi], or None (reference)."""
    part = segment_slab(a, b, lo, hi)
    return None if part is None else part[1]


def reference_voxel_carve(origin, endpoints, grid: VoxelGrid):
    """One measured ray per distinct voxel, spelled out: the first point of each hit voxel,
    and the first outside point of each voxel where rays to outside points leave the grid;
    their rays carve as every ray does (reference_carve); hit voxels are every point's."""
    kept, ends, leaves = [], set(), set()
    for e in endpoints:
        idx = tuple(int(i) for i in grid.index_of(e[None])[0])
        if grid.inside(np.array([idx]))[0]:
            if idx not in ends:
                ends.add(idx)
                kept.append(e)
            continue
        t = segment_exit(origin, e, grid.origin, grid.upper)
        if t is None:
            continue
        out = np.clip(grid.index_of((origin + t * (e - origin))[None])[0], 0,
                      np.asarray(grid.shape) - 1)
        if tuple(out) not in leaves:
            leaves.add(tuple(out))
            kept.append(e)
    free, _ = reference_carve(origin, np.array(kept), grid)
    _, hit = reference_carve(origin, endpoints, grid)
    return hit.astype(bool), free.astype(bool) & ~hit.astype(bool)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_voxel_carve_equals_reference_one_ray_per_voxel(seed):
    rng = np.random.default_rng(10 + seed)
    grid = VoxelGrid(np.array([-0.05, -0.04, 0.0]), 0.01, (7, 9, 5))
    origin = np.array([0.3, 0.2, 0.25]) + rng.uniform(-0.02, 0.02, 3)
    inside = rng.uniform(grid.origin, grid.upper, size=(int(rng.integers(10, 30)), 3))
    # repeated voxels: several points per voxel, as a depth image gives
    inside = np.vstack([inside, inside[:5] + rng.uniform(-0.002, 0.002, (5, 3))])
    outside = rng.uniform(grid.origin - 0.1, grid.upper + 0.1, size=(20, 3))
    endpoints = rng.permutation(np.vstack([inside, outside]))
    hit, carved = carve_voxel_rays(origin, endpoints, grid.origin, grid.voxel_size, grid.shape)
    ref_hit, ref_carved = reference_voxel_carve(origin, endpoints, grid)
    assert np.array_equal(hit, ref_hit)
    assert np.array_equal(carved, ref_carved)
    # the hit voxels are exactly those of one ray per point
    _, exact_hit = carve_rays(origin, endpoints, grid.origin, grid.voxel_size, grid.shape)
    assert np.array_equal(hit, exact_hit.astype(bool))


def test_voxel_carve_is_close_to_one_ray_per_point():
    """Dense points on a plane (a depth image's table): one ray per voxel misses a few of the
    free voxels that one ray per point carves, and adds none."""
    grid = VoxelGrid(np.zeros(3), 0.01, (20, 20, 10))
    xs, ys = np.meshgrid(np.linspace(0.001, 0.199, 120), np.linspace(0.001, 0.199, 120))
    plane = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.015)])
    origin = np.array([0.5, 0.1, 0.6])
    free, hit = carve_rays(origin, plane, grid.origin, grid.voxel_size, grid.shape)
    exact = free.astype(bool) & ~hit.astype(bool)
    _, carved = carve_voxel_rays(origin, plane, grid.origin, grid.voxel_size, grid.shape)
    assert carved.sum() > 1000
    assert not (carved & ~exact).any()  # measured rays only: never more free space
    assert (exact & ~carved).sum() < 0.05 * exact.sum()


def test_backproject_valid_matches_numpy_backproject():
    rng = np.random.default_rng(4)
    depth = rng.uniform(0.3, 1.5, (12, 16)).astype(np.float32)
    depth[2, 3] = np.nan
    depth[5, :4] = 0.0
    K = np.array([[20.0, 0, 8.0], [0, 21.0, 6.0], [0, 0, 1]])
    angle = 0.7
    world_from_camera = np.eye(4)
    world_from_camera[:3, :3] = [[np.cos(angle), -np.sin(angle), 0],
                                 [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    world_from_camera[:3, 3] = [0.2, -0.1, 0.9]
    points, valid = backproject_valid(depth, K, world_from_camera)
    assert np.array_equal(valid, np.isfinite(depth) & (depth > 0))
    np.testing.assert_allclose(points, backproject(depth, K, world_from_camera), atol=1e-12)


def _projective_against_rays(depth, K, world_from_camera, grid):
    from cluttersearch.mapping.raycast import backproject_valid, carve_projective

    T = np.ascontiguousarray(world_from_camera, dtype=np.float64)
    points, _ = backproject_valid(depth, K, T)
    free, hit = carve_rays(T[:3, 3].copy(), points, grid.origin, grid.voxel_size, grid.shape)
    exact = free.astype(bool) & ~hit.astype(bool)
    p_hit, p_carved = carve_projective(depth, K, T, points, grid.origin, grid.voxel_size,
                                       grid.shape)
    return hit.astype(bool), exact, p_hit, p_carved


@pytest.mark.parametrize("holes", [False, True])
def test_projective_carving_equals_every_pixels_ray_on_boxes(holes):
    from tests.mapping.test_belief_and_shadows import box_scene_observation

    obs, _ = box_scene_observation([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.10)),
                                    ((0.08, 0.02, 0.0), (0.12, 0.09, 0.17)),
                                    ((-0.15, -0.12, 0.0), (-0.10, 0.0, 0.05))], 200, 150)
    depth = obs.depth.copy()
    if holes:  # no return: NaN, infinite and zero pixels cast no ray
        depth[40:80, 30:90] = np.nan
        depth[:, 150:] = 0.0
        depth[100:120, 20:60] = np.inf
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    hit, exact, p_hit, p_carved = _projective_against_rays(depth, obs.K, obs.world_from_camera,
                                                           grid)
    assert exact.sum() > 10_000
    assert np.array_equal(p_hit, hit)
    assert np.array_equal(p_carved, exact)


def test_projective_carving_equals_every_pixels_ray_on_a_random_depth_image():
    rng = np.random.default_rng(8)
    depth = rng.uniform(0.5, 1.4, (60, 80)).astype(np.float32)  # every pixel a silhouette
    depth[rng.random(depth.shape) < 0.1] = 0.0
    # the rays of a centred pixel graze voxel edges exactly (a tie either kernel may break
    # its own way), so the principal point and the camera are off any voxel boundary here
    K = np.array([[70.3, 0, 39.71], [0, 70.3, 29.43], [0, 0, 1]])
    from cluttersearch.sensing.camera import look_at

    T = look_at((0.7013, 0.2031, 0.6007), (0.0, 0.0, 0.05))
    grid = VoxelGrid.over_box((-0.25, -0.25, -0.02), (0.25, 0.25, 0.3), 0.01)
    hit, exact, p_hit, p_carved = _projective_against_rays(depth, K, T, grid)
    assert exact.sum() > 1000 and hit.sum() > 100
    assert np.array_equal(p_hit, hit)
    assert np.array_equal(p_carved, exact)


def test_voxel_footprints_are_remembered_per_camera_and_bounded():
    """voxel_footprints gives the same (read-only) arrays for the same camera and image size,
    new ones for a moved camera or another image size, keeps at most FOOTPRINT_MEMO cameras,
    and carve_projective from remembered footprints equals the voxel walk."""
    from cluttersearch.mapping import raycast
    from tests.mapping.test_belief_and_shadows import box_scene_observation

    obs, _ = box_scene_observation([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.10))], 120, 90)
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    T = np.ascontiguousarray(obs.world_from_camera, dtype=np.float64)

    def footprints(camera: np.ndarray, image=(90, 120)):
        return raycast.voxel_footprints(camera, obs.K, image, grid.origin, grid.voxel_size,
                                        grid.shape)

    raycast._footprint_memo.clear()
    first = footprints(T)
    assert all(not a.flags.writeable for a in first)
    assert first[0].dtype == np.int16 and first[0].shape == (*grid.shape, 6)
    assert all(a is b for a, b in zip(first, footprints(T), strict=True))
    assert footprints(T, (91, 120))[0] is not first[0]
    moved = T.copy()
    moved[0, 3] += 0.05
    assert not np.array_equal(footprints(moved)[1], first[1])
    for dx in (0.1, 0.15, 0.2):
        shifted = T.copy()
        shifted[0, 3] += dx
        footprints(shifted)
    assert len(raycast._footprint_memo) == raycast.FOOTPRINT_MEMO
    for _ in range(2):  # computed, then remembered: the same voxels as every pixel's ray
        hit, exact, p_hit, p_carved = _projective_against_rays(obs.depth, obs.K, T, grid)
        assert np.array_equal(p_hit, hit) and np.array_equal(p_carved, exact)
