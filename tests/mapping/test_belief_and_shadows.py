"""Belief integration and shadows on hand-checkable inputs."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import compute_shadows
from cluttersearch.sensing.camera import intrinsics_from_fov, look_at
from cluttersearch.types import Observation, Segmentation


def box_scene_observation(boxes, width=160, height=120):
    """A depth image rendered by exact ray-box intersection of axis-aligned boxes on a table
    (z = 0). boxes: list of (lo, hi) corners. Labels: 1.. per box, 0 for the table."""
    K = intrinsics_from_fov(width, height, 45.0)
    T = look_at((0.6, 0.0, 0.5), (0.0, 0.0, 0.0))
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)],
                    -1) @ T[:3, :3].T
    o = T[:3, 3]
    best = np.full((height, width), np.inf)
    labels = np.zeros((height, width), np.int32)
    t_table = -o[2] / rays[..., 2]
    best = np.where(t_table > 0, t_table, np.inf)
    for label, (lo, hi) in enumerate(boxes, start=1):
        lo, hi = np.asarray(lo), np.asarray(hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo - o) / rays
            tb = (hi - o) / rays
        t0 = np.max(np.minimum(ta, tb), axis=-1)
        t1 = np.min(np.maximum(ta, tb), axis=-1)
        hit = (t0 < t1) & (t0 > 0) & (t0 < best)
        best = np.where(hit, t0, best)
        labels = np.where(hit, label, labels)
    depth = np.where(np.isfinite(best), best, 0.0)  # t along unnormalised ray = z depth
    obs = Observation(np.zeros((height, width, 3), np.uint8), depth.astype(np.float32), K, T,
                      np.zeros(7), labels)
    return obs, Segmentation(labels, "test")


def test_integration_marks_box_occupied_and_space_in_front_free():
    obs, seg = box_scene_observation([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.10))])
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    belief = integrate(Belief(grid), obs, seg)
    centres = grid.centers(belief.object_voxels[1])
    assert np.all(np.abs(centres[:, :2]) <= 0.06) and np.all(centres[:, 2] <= 0.11)
    # the air straight above the box, between it and the camera, is free
    above = grid.index_of(np.array([[0.05, 0.0, 0.2]]))[0]
    assert belief.free[tuple(above)]
    # behind the box (away from the camera) at low height stays unknown
    behind = grid.index_of(np.array([[-0.1, 0.0, 0.03]]))[0]
    assert belief.unknown[tuple(behind)]


def test_nan_and_zero_depth_are_no_return():
    obs, seg = box_scene_observation([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.10))])
    depth = obs.depth.copy()
    depth[:, : depth.shape[1] // 2] = np.nan
    depth[: depth.shape[0] // 3] = 0.0
    bad = Observation(obs.rgb, depth, obs.K, obs.world_from_camera, obs.joint_positions)
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    belief = integrate(Belief(grid), bad, seg)
    assert np.isfinite(belief.log_odds).all()
    clean = integrate(Belief(grid), Observation(obs.rgb, np.where(np.isfinite(depth), depth, 0),
                                                obs.K, obs.world_from_camera, np.zeros(7)), seg)
    assert np.array_equal(belief.observed, clean.observed)


def test_two_box_shadows_match_hand_computation():
    near = ((0.05, -0.03, 0.0), (0.09, 0.03, 0.12))  # tall, close to the camera
    far = ((-0.15, 0.08, 0.0), (-0.11, 0.12, 0.04))  # low, off to the side
    obs, seg = box_scene_observation([near, far])
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    belief = integrate(Belief(grid), obs, seg)
    shadows = compute_shadows(belief, obs)
    counts = shadows.count_by_occluder()
    assert counts[1] > counts.get(2, 0) > 0  # the tall box casts the larger shadow
    # a point straight behind the tall box, on the camera ray through its top, is its shadow
    camera = obs.camera_position
    top = np.array([0.05, 0.0, 0.11])
    behind = top + (top - camera) / np.linalg.norm(top - camera) * 0.08
    idx = grid.index_of(behind[None])[0]
    hit = np.all(shadows.voxels == idx, axis=1)
    assert hit.any() and shadows.occluders[hit][0] == 1
    # every shadow voxel lies above the table and is unknown
    assert np.all(grid.centers(shadows.voxels)[:, 2] > 0)
    assert belief.unknown[tuple(shadows.voxels.T)].all()
