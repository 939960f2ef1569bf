"""The swept columns against a slow reference: every point marked in a mask, then scipy's
binary dilation by the disc."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.sweep import SWEEP_STEPS, dilate, swept_columns

GRID = VoxelGrid.over_box((-0.3, -0.3, 0.0), (0.3, 0.3, 0.2), 0.01)


def _mark(mask, grid, xy):
    ij = np.floor((xy - grid.origin[:2]) / grid.voxel_size).astype(np.int64)
    keep = np.all((ij >= 0) & (ij < np.asarray(grid.shape[:2])), axis=1)
    mask[ij[keep, 0], ij[keep, 1]] = True


def reference(grid, primitive, p, motion, voxels, widen, from_step=0, lifted_clear=False):
    mask = np.zeros(grid.shape[:2], bool)
    carried = lifted_clear and primitive == "pick"
    if voxels is not None and len(voxels):
        xy = grid.centers(voxels)[:, :2]
        if motion is not None:
            yaw = float(np.arctan2(motion[1, 0], motion[0, 0]))
            pivot = xy.mean(axis=0)
            shift = motion[:2, :2] @ pivot + motion[:2, 3] - pivot
            for k, s in enumerate(np.linspace(0.0, 1.0, SWEEP_STEPS + 1)):
                if k < (SWEEP_STEPS if carried else from_step):
                    continue
                R = np.array([[np.cos(s * yaw), -np.sin(s * yaw)],
                              [np.sin(s * yaw), np.cos(s * yaw)]])
                _mark(mask, grid, (xy - pivot) @ R.T + pivot + s * shift)
        elif from_step == 0:
            _mark(mask, grid, xy)
    if primitive == "push" and "start" in p:
        a = np.asarray(p["start"], float)[:2]
        t = np.deg2rad(p["direction_deg"])
        b = a + p["steps"] * p["step_m"] * np.array([np.cos(t), np.sin(t)])
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / grid.voxel_size)) + 1)
        _mark(mask, grid, a + (b - a) * np.linspace(0, 1, n)[:, None])
    elif "grasp" in p and "goal" in p and not carried:
        a, b = np.asarray(p["grasp"], float)[:2], np.asarray(p["goal"], float)[:2]
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / grid.voxel_size)) + 1)
        _mark(mask, grid, a + (b - a) * np.linspace(0, 1, n)[:, None])
    r = int(np.ceil(widen / grid.voxel_size))
    if r > 0 and mask.any():
        yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
        mask = ndimage.binary_dilation(mask, structure=(xx ** 2 + yy ** 2) <= r ** 2)
    return mask


@pytest.mark.parametrize("seed", range(12))
def test_swept_columns_equal_the_reference(seed):
    rng = np.random.default_rng(seed)
    centre = rng.integers(0, 60, 2)
    voxels = np.column_stack([centre + rng.integers(-4, 5, (40, 2)), rng.integers(0, 8, 40)])
    voxels = voxels[np.all((voxels[:, :2] >= 0) & (voxels[:, :2] < 60), axis=1)]
    yaw = rng.uniform(-1.5, 1.5)
    motion = np.eye(4)
    motion[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    motion[:2, 3] = rng.uniform(-0.3, 0.3, 2)
    primitive = ["push", "slide", "pick"][seed % 3]
    if primitive == "push":
        params = {"start": [*rng.uniform(-0.35, 0.35, 2), 0.05], "steps": 15, "step_m": 0.015,
                  "direction_deg": rng.uniform(-180, 180)}
    else:
        params = {"grasp": [*rng.uniform(-0.3, 0.3, 2), 0.04],
                  "goal": list(rng.uniform(-0.3, 0.3, 2))}
    widen = [0.0, 0.02, 0.0475][seed % 3]
    for kwargs in ({}, {"from_step": 1}, {"from_step": 1, "lifted_clear": True}):
        got = swept_columns(GRID, primitive, params, motion, voxels, widen, **kwargs)
        np.testing.assert_array_equal(got, reference(GRID, primitive, params, motion, voxels,
                                                     widen, **kwargs))
    assert not swept_columns(GRID, "pick", {}, None, None, 0.05).any()


def test_dilate_is_the_binary_dilation_by_the_disc():
    mask = np.zeros(GRID.shape[:2], bool)
    mask[[0, 30, 59], [5, 30, 59]] = True
    yy, xx = np.mgrid[-3:4, -3:4]
    np.testing.assert_array_equal(dilate(mask, GRID, 0.03), ndimage.binary_dilation(
        mask, structure=(xx ** 2 + yy ** 2) <= 9))


@pytest.mark.parametrize("widen", [0.0, 0.012, 0.05])
def test_mark_points_equals_the_numpy_form(widen):
    """mark_points (compiled) against _mark(_columns(...)): points inside, outside and on
    the grid's edges, repeated columns, none at all."""
    from cluttersearch.mapping.sweep import _columns, _mark, mark_points

    grid = VoxelGrid.over_box((-0.2, -0.3, 0.0), (0.2, 0.3, 0.1), 0.01)
    rng = np.random.default_rng(int(widen * 1000))
    for count in (0, 1, 40, 700):
        xy = rng.uniform([-0.25, -0.35], [0.25, 0.35], (count, 2))
        if count > 1:
            xy[0] = grid.origin[:2]  # a corner column
            xy[-1] = xy[-2]  # a repeated point
        assert np.array_equal(mark_points(grid, xy, widen), _mark(grid, _columns(grid, xy),
                                                                    widen))
