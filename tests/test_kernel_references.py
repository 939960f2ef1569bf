"""Compiled kernels against slow, obviously-correct references on random inputs of uneven
sizes: the point labelling of the belief, the z-buffer splat of the information term, and the
robot-point test of segmentation. (The other kernels are held to their references beside
their modules' tests.)"""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.mapping.raycast import label_points, splat_zbuffer
from cluttersearch.perception.geometry import points_in_spheres


def label_points_reference(points, point_labels, origin, voxel_size, shape):
    """One point at a time, in order: the last labelled point in a voxel wins."""
    labels = np.zeros(shape, np.int32)
    for point, label in zip(points, point_labels, strict=True):
        index = tuple(int(v) for v in np.floor((point - origin) / voxel_size))
        if label > 0 and all(0 <= i < n for i, n in zip(index, shape, strict=True)):
            labels[index] = label
    return labels


@pytest.mark.parametrize("count", [0, 1, 37, 500])
def test_label_points_equals_its_reference(count):
    rng = np.random.default_rng(count)
    origin, voxel_size, shape = np.array([-0.1, -0.2, 0.0]), 0.02, (11, 17, 6)
    points = rng.uniform([-0.15, -0.25, -0.05], [0.15, 0.2, 0.15], (count, 3))
    point_labels = rng.integers(-1, 5, count).astype(np.int32)  # 0 and -1: no label
    labels = np.zeros(shape, np.int32)
    label_points(np.ascontiguousarray(points), point_labels, origin, voxel_size, labels)
    assert np.array_equal(labels, label_points_reference(points, point_labels, origin,
                                                         voxel_size, shape))
    assert labels.any() or count < 37  # the larger sets do label voxels


def splat_zbuffer_reference(points_cam, fx, fy, cx, cy, width, height, half_size):
    """Pixel by pixel: the nearest voxel front whose projected square covers the pixel."""
    z = np.full((height, width), np.inf)
    for px, py, pz in points_cam:
        if pz <= 1e-3:
            continue
        u, v = fx * px / pz + cx, fy * py / pz + cy
        ru, rv = fx * half_size / pz, fy * half_size / pz
        for row in range(height):
            for col in range(width):
                inside_u = np.floor(u - ru + 0.5) <= col <= np.floor(u + ru + 0.5)
                inside_v = np.floor(v - rv + 0.5) <= row <= np.floor(v + rv + 0.5)
                if inside_u and inside_v:
                    z[row, col] = min(z[row, col], pz - half_size)
    return z


@pytest.mark.parametrize("count", [0, 1, 23, 120])
def test_splat_zbuffer_equals_its_reference(count):
    rng = np.random.default_rng(10 + count)
    points = rng.uniform([-0.3, -0.2, -0.1], [0.3, 0.2, 1.2], (count, 3))  # some behind
    args = (60.0, 55.0, 20.5, 14.5, 41, 29, 0.01)
    z = splat_zbuffer(np.ascontiguousarray(points), *args)
    assert np.array_equal(z, splat_zbuffer_reference(points, *args))
    assert np.isfinite(z).any() or count < 23  # the larger sets do draw


def points_in_spheres_reference(points, spheres, margin):
    out = np.zeros(len(points), bool)
    for i, point in enumerate(points):
        for sphere in spheres:
            if np.sum((point - sphere[:3]) ** 2) < (sphere[3] + margin) ** 2:
                out[i] = True
    return out


@pytest.mark.parametrize("count, spheres", [(0, 3), (1, 1), (300, 0), (257, 13)])
def test_points_in_spheres_equals_its_reference(count, spheres):
    rng = np.random.default_rng(100 + count)
    points = rng.uniform(-0.5, 0.5, (count, 3))
    balls = np.concatenate([rng.uniform(-0.5, 0.5, (spheres, 3)),
                            rng.uniform(0.01, 0.2, (spheres, 1))], axis=1)
    for margin in (0.0, 0.03):
        inside = points_in_spheres(points, balls, margin)
        assert np.array_equal(inside, points_in_spheres_reference(points, balls, margin))
    if count > 1 and spheres > 1:  # some points inside, some not
        assert inside.any() and not inside.all()


@pytest.mark.parametrize("seed", range(5))
def test_spheres_far_from_the_points_box_hold_none_of_its_points(seed):
    """scenecut drops the robot's spheres that cannot reach the foreground's bounding box
    (geometry.spheres_near_box) before points_in_spheres: the same points are robot."""
    from cluttersearch.perception.geometry import spheres_near_box

    rng = np.random.default_rng(seed)
    points = rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 0.3], (500, 3))
    balls = np.concatenate([rng.uniform(-1.0, 1.0, (60, 3)),
                            rng.uniform(0.01, 0.3, (60, 1))], axis=1)
    for margin in (0.0, 0.015):
        near = spheres_near_box(balls, points.min(axis=0), points.max(axis=0), margin)
        assert 0 < len(near) < len(balls)
        assert np.array_equal(points_in_spheres(points, np.ascontiguousarray(near), margin),
                              points_in_spheres_reference(points, balls, margin))


@pytest.mark.parametrize("shape, holes", [((1, 1), 1.0), ((2, 7), 0.5), ((37, 53), 0.1),
                                          ((480, 640), 0.02), ((20, 30), 0.0)])
def test_neighbours_agree_equals_its_reference(shape, holes):
    """scenecut's hole filling: the compiled 3x3 spread test at the holes gives scipy's
    maximum and minimum filters' answer, at the image's edges too."""
    from cluttersearch.perception.scenecut import neighbours_agree, neighbours_agree_reference

    rng = np.random.default_rng(shape[0])
    depth = 1.0 + rng.uniform(0.0, 0.004, shape)
    depth[rng.random(shape) < 0.1] += 0.05  # some neighbourhoods disagree
    depth[rng.random(shape) < holes] = 0.0
    fast = neighbours_agree(depth, 0.012, 0.012)
    assert np.array_equal(fast, neighbours_agree_reference(depth, 0.012, 0.012))
    if shape[0] * shape[1] > 1000:
        assert fast.any() and not fast[depth == 0].all()


@pytest.mark.parametrize("shape", [(1, 1), (3, 8), (48, 64)])
def test_valid_and_inside_equals_its_reference(shape):
    """scenecut's foreground masks: finite points, and those within the box (its faces
    included, NaN and infinity in any coordinate excluded)."""
    from cluttersearch.perception.geometry import valid_and_inside, valid_and_inside_reference

    rng = np.random.default_rng(shape[1])
    points = rng.uniform(-1.0, 1.0, (*shape, 3))
    points[rng.random(shape) < 0.2, rng.integers(0, 3)] = np.nan
    points[rng.random(shape) < 0.05, rng.integers(0, 3)] = np.inf
    lower, upper = np.array([-0.5, -0.6, -0.2]), np.array([0.5, 0.4, 0.7])
    points[rng.random(shape) < 0.1, 0] = 0.5  # on a face
    fast = valid_and_inside(points, lower, upper)
    slow = valid_and_inside_reference(points, lower, upper)
    assert np.array_equal(fast[0], slow[0]) and np.array_equal(fast[1], slow[1])
    if shape[0] > 1:
        assert slow[1].any() and (slow[0] & ~slow[1]).any() and (~slow[0]).any()


@pytest.mark.parametrize("shape", [(1, 1, 1), (1, 5, 2), (9, 7, 4), (40, 30, 20)])
def test_grow_by_one_equals_scipys_dilation(shape):
    """The ghost-voxel counter's one-voxel growth of the true shapes."""
    from scipy import ndimage

    from cluttersearch.experiments.mechanisms import grow_by_one

    rng = np.random.default_rng(sum(shape))
    mask = rng.random(shape) < 0.05
    mask.flat[0] = mask.flat[-1] = True  # the grid's corners
    assert np.array_equal(grow_by_one(mask), ndimage.binary_dilation(mask, iterations=1))


@pytest.mark.parametrize("labels", [np.zeros((3, 4), np.int32),
                                    np.array([[0, 5, 5], [2, 0, 9]], np.int32),
                                    np.array([[-1, 3], [0, 3]], np.int32)])
def test_segment_ids_are_the_nonzero_labels_ascending(labels):
    from cluttersearch.types import Segmentation

    expected = [int(i) for i in np.unique(labels) if i != 0]
    assert Segmentation(labels, "test").segment_ids == expected


@pytest.mark.parametrize("shape", [(3, 3), (5, 40), (60, 80)])
def test_estimate_normals_equals_its_reference(shape):
    """scenecut's normals: the compiled cross product, normalisation and flip give numpy's
    bits, NaN holes and the image's border included."""
    from cluttersearch.perception.geometry import estimate_normals, estimate_normals_reference

    rng = np.random.default_rng(shape[1])
    v, u = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float64)
    points = np.stack([u * 0.002, v * 0.002, 0.3 + 0.01 * np.sin(u / 5) * np.cos(v / 7)], -1)
    points += rng.normal(0.0, 0.0005, points.shape)
    points[rng.random(shape) < 0.1] = np.nan
    camera = np.array([0.05, -0.4, 1.2])
    for window in (3, 5):
        fast = estimate_normals(points, camera, window)
        assert np.array_equal(fast, estimate_normals_reference(points, camera, window),
                              equal_nan=True)
    if shape[0] > 3:
        assert np.isfinite(fast).any() and np.isnan(fast).any()


def test_label_boxes_equal_numpys_minimum_and_maximum_at():
    """scenecut's merge-tree leaves: each fine region's bounding box."""
    from cluttersearch.perception.scenecut import _label_boxes

    rng = np.random.default_rng(3)
    labels = rng.integers(1, 9, 500)
    labels[labels == 4] = 5  # label 4 has no points
    points = rng.normal(0.0, 1.0, (500, 3))
    lo, hi = np.full((10, 3), np.inf), np.full((10, 3), -np.inf)
    for k in range(3):
        np.minimum.at(lo[:, k], labels, points[:, k])
        np.maximum.at(hi[:, k], labels, points[:, k])
    fast = _label_boxes(labels, points, 9)
    assert np.array_equal(fast[0], lo) and np.array_equal(fast[1], hi)
    assert np.isinf(fast[0][4]).all() and np.isinf(fast[0][9]).all()


def test_organized_points_match_numpys_within_rounding():
    """scenecut's and the target check's back-projection: the compiled pass against numpy's
    (BLAS) product, NaN exactly where the depth has no return."""
    from cluttersearch.perception.geometry import organized_points, organized_points_reference
    from cluttersearch.types import Observation

    rng = np.random.default_rng(11)
    depth = rng.uniform(0.5, 2.0, (48, 64)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.1] = 0.0
    depth[rng.random(depth.shape) < 0.05] = np.nan
    K = np.array([[500.0, 0.0, 31.5], [0.0, 500.0, 23.5], [0.0, 0.0, 1.0]])
    angle = 0.7
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    T[:3, 3] = [0.1, -0.8, 1.1]
    obs = Observation(np.zeros((48, 64, 3), np.uint8), depth, K, T, {})
    fast, slow = organized_points(obs), organized_points_reference(obs)
    assert np.array_equal(np.isnan(fast), np.isnan(slow))
    assert np.isnan(fast).any() and np.allclose(fast, slow, atol=1e-12, equal_nan=True)


def test_the_table_fit_matches_its_numpy_reference():
    """RANSAC's compiled hypotheses: from the same draws, the same table (a tilted plane
    under two box tops) within rounding."""
    from cluttersearch.perception.geometry import fit_table_plane, fit_table_plane_reference

    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.4, 0.4, (20000, 2))
    z = 0.02 * xy[:, 0] + rng.normal(0.0, 0.002, len(xy))
    box = (np.abs(xy[:, 0] - 0.1) < 0.15) & (np.abs(xy[:, 1]) < 0.2)
    z[box] += 0.12  # a box top: a plane higher up
    points = np.column_stack([xy, z])
    fast = fit_table_plane(points, np.random.default_rng(0))
    slow = fit_table_plane_reference(points, np.random.default_rng(0))
    assert np.allclose(fast.normal, slow.normal, atol=1e-12)
    assert abs(fast.offset - slow.offset) < 1e-12 and abs(fast.offset) < 0.01


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_index_objects_equals_its_reference(seed):
    """index_objects (one compiled pass) against index_objects_reference (numpy): the same
    labels cleared, the same voxels per label in the same order, the same target; log-odds
    on the threshold and just either side of it, labels with gaps, completed voxels."""
    from cluttersearch.mapping.belief import (
        Belief,
        SensorModel,
        index_objects,
        index_objects_reference,
        logit,
    )
    from cluttersearch.mapping.grid import VoxelGrid

    rng = np.random.default_rng(seed)
    grid = VoxelGrid.over_box((0.0, 0.0, 0.0), (0.13, 0.21, 0.07), 0.01)
    sensor = SensorModel(occupancy_threshold=0.7)
    made = []
    for _ in range(2):
        b = Belief(grid, sensor)
        made.append(b)
    r = np.random.default_rng(seed + 10)
    thr = np.float32(logit(0.7))
    log_odds = r.choice(np.array([-1.0, thr, np.nextafter(thr, np.float32(1)),
                                  np.nextafter(thr, np.float32(-1)), 2.0], np.float32),
                        grid.shape)
    labels = r.choice(np.array([0, 0, 1, 3, 7, 12], np.int32), grid.shape)
    observed = r.random(grid.shape) < 0.8
    completed = r.random(grid.shape) < 0.1
    for b in made:
        b.log_odds[:], b.labels[:], b.observed[:], b.completed[:] = (log_odds, labels,
                                                                       observed, completed)
    target = int(rng.choice([3, 5]))
    index_objects(made[0], target)
    index_objects_reference(made[1], target)
    fast, slow = made
    assert np.array_equal(fast.labels, slow.labels)
    assert list(fast.object_voxels) == list(slow.object_voxels)
    for label, voxels in slow.object_voxels.items():
        assert np.array_equal(fast.object_voxels[label], voxels)
    assert fast.target_label == slow.target_label
    assert len(slow.object_voxels) >= 3
    empty = Belief(grid, sensor)
    index_objects(empty, 1)
    assert empty.object_voxels == {} and empty.target_label == 0
