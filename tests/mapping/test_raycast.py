"""The compiled ray-casting kernels against slow, obviously-correct references."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.raycast import carve_rays, first_occupied_toward


def segment_hits_box(a, b, lo, hi) -> bool:
    """Slab test: does the segment a->b touch the box [lo, hi]? (reference)"""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if a[k] < lo[k] or a[k] > hi[k]:
                return False
            continue
        ta, tb = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return t0 < t1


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
            lo = grid.origin + np.array(idx) * grid.resolution
            if segment_hits_box(origin, e, lo, lo + grid.resolution):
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
    free, hit = carve_rays(origin, endpoints, grid.origin, grid.resolution, grid.shape)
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
    got = first_occupied_toward(sources, camera, occupied, grid.origin, grid.resolution,
                                grid.shape)
    for s, flat in zip(sources, got, strict=True):
        own = tuple(grid.index_of(s[None])[0])
        best, best_t = -1, np.inf
        for idx in zip(*np.nonzero(occupied), strict=True):
            if idx == own:
                continue
            lo = grid.origin + np.array(idx) * grid.resolution
            hi = lo + grid.resolution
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
