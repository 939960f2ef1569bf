"""Intrinsics, extrinsics and the rendered depth."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.sensing.camera import PinholeCamera, backproject, intrinsics_from_fov, look_at
from cluttersearch.sensing.noise import KinectNoise
from cluttersearch.world.scene import parse_scene
from cluttersearch.world.sim import SimWorld
from tests.conftest import scene_dict


def test_project_and_backproject_are_inverse():
    rng = np.random.default_rng(0)
    K = intrinsics_from_fov(640, 480, 45.0)
    T = look_at((0.85, 0.0, 0.75), (0.0, 0.0, 0.0))
    cam = PinholeCamera(K, T, 640, 480)
    points = rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 0.3], size=(50, 3))
    uv, z = cam.project(points)
    depth = np.zeros((480, 480 * 4 // 3))
    u, v = np.round(uv).astype(int).T
    ok = (u >= 0) & (u < 640) & (v >= 0) & (v < 480)
    # back-project exact (sub-pixel) coordinates
    x = (uv[:, 0] - K[0, 2]) / K[0, 0] * z
    y = (uv[:, 1] - K[1, 2]) / K[1, 1] * z
    back = np.column_stack([x, y, z]) @ T[:3, :3].T + T[:3, 3]
    assert np.allclose(back, points, atol=1e-9)
    assert ok.sum() > 40 and depth.shape == (480, 640)


def test_look_at_axes_are_orthonormal_and_forward():
    T = look_at((0.85, 0.0, 0.75), (0.0, 0.0, 0.0))
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3))
    assert np.linalg.det(R) == pytest.approx(1.0)
    forward = -np.array([0.85, 0.0, 0.75]) / np.linalg.norm([0.85, 0.0, 0.75])
    assert np.allclose(R[:, 2], forward)


@pytest.mark.parametrize("renderer", ["auto", "raycast"])
def test_depth_matches_a_box_at_known_distance(renderer):
    # camera straight above a 10 cm box: depth at the centre pixel = height - 0.10
    data = scene_dict(camera={"position": [0.0, 0.0, 0.9], "look_at": [0.0, 0.0, 0.0],
                              "depth_noise": "none", "resolution": [160, 120]},
                      target={"shape": "box", "size": [0.12, 0.12, 0.10], "color": [200, 225, 76],
                              "position": [0.0, 0.0]})
    world = SimWorld(parse_scene(data), np.random.default_rng(0), renderer=renderer)
    obs = world.observe()
    centre = obs.depth[60, 80]
    assert centre == pytest.approx(0.9 - 0.10 - 0.001, abs=0.003)
    assert obs.ground_truth_labels[60, 80] == world.target_label
    points = backproject(obs.depth, obs.K, obs.world_from_camera,
                         obs.ground_truth_labels == world.target_label)
    assert np.abs(points[:, 2] - 0.101).max() < 0.01


def test_kinect_noise_grows_with_range_and_drops_edges():
    rng = np.random.default_rng(0)
    K = intrinsics_from_fov(160, 120, 45.0)
    depth = np.full((120, 160), 1.0, np.float32)
    depth[:, 80:] = 2.5
    noisy = KinectNoise().apply(depth, K, rng)
    near = noisy[:, 10:70][noisy[:, 10:70] > 0]
    far = noisy[:, 90:150][noisy[:, 90:150] > 0]
    assert np.std(far) > 2 * np.std(near)
    assert (noisy[:, 79:81] == 0).mean() > 0.2  # the depth edge drops pixels
    assert noisy.dtype == np.float32


def test_two_pass_rendering_equals_mujocos_three_passes():
    from cluttersearch.world.scene import find_scene, load_scene

    world = SimWorld(load_scene(find_scene("D1")), np.random.default_rng(0))
    if world.renderer.name != "mujoco-opengl":
        pytest.skip("no OpenGL context on this machine (the ray-cast renderer is in use)")
    rgb, depth, ids = world.renderer.render(world.data)
    ref_rgb, ref_depth, ref_ids = world.renderer.render_reference(world.data)
    assert np.array_equal(rgb, ref_rgb)
    assert np.array_equal(ids, ref_ids)
    assert np.array_equal(depth, ref_depth)
    assert len(np.unique(ids)) > 10 and (depth > 0).mean() > 0.5
