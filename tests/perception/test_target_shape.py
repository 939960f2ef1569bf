"""The target is a detection whose geometry fits what the scene says the target is."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.perception.target import ColorTargetDetector
from cluttersearch.perception.target_shape import (
    TargetShape,
    check_ball,
    fit_sphere_fixed,
    fit_sphere_free,
    verify,
)
from cluttersearch.types import Observation, Segmentation

CAMERA = np.array([0.9, 0.0, 0.8])
BALL = 0.0475


def _visible_cap(centre, radius, rng, n=600, noise=0.0):
    """Points on the half of a sphere that faces CAMERA, with Gaussian noise (metres)."""
    v = rng.normal(size=(n * 3, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    facing = v @ (CAMERA - centre) > 0
    pts = centre + radius * v[facing][:n]
    return pts + rng.normal(scale=noise, size=pts.shape) if noise else pts


def test_the_sphere_fits_recover_centre_and_radius():
    rng = np.random.default_rng(0)
    centre = np.array([-0.05, 0.1, BALL])
    pts = _visible_cap(centre, BALL, rng, noise=0.001)
    c, r = fit_sphere_free(pts)
    assert np.linalg.norm(c - centre) < 0.004 and r == pytest.approx(BALL, abs=0.003)
    c, rms = fit_sphere_fixed(pts, BALL, CAMERA)
    assert np.linalg.norm(c - centre) < 0.002 and rms < 0.0015


def test_the_ball_passes_and_look_alikes_do_not():
    rng = np.random.default_rng(1)
    centre = np.array([0.0, 0.0, BALL])
    fit, why = check_ball(_visible_cap(centre, BALL, rng, noise=0.001), BALL, CAMERA)
    assert why == "" and fit is not None and fit.points == 600
    # a 4 cm ball (radius 2 cm)
    _, why = check_ball(_visible_cap(np.array([0, 0, 0.02]), 0.02, rng), BALL, CAMERA)
    assert why.startswith("radius") or why.startswith("not a ball")
    # a box face 8 x 8 cm
    u, v = rng.uniform(-0.04, 0.04, size=(2, 500))
    face = np.column_stack([np.full(500, 0.05), u, 0.05 + v])
    _, why = check_ball(face, BALL, CAMERA)
    assert why
    # a merged segment 15 x 23 cm
    u, v = rng.uniform(0, 1, size=(2, 800))
    wide = np.column_stack([0.15 * u, 0.23 * v, np.full(800, 0.1)])
    _, why = check_ball(wide, BALL, CAMERA)
    assert why.startswith("spread")
    # a cylinder's side, radius 4 cm, 15 cm tall
    a = rng.uniform(-np.pi / 2, np.pi / 2, 600)
    side = np.column_stack([0.04 * np.cos(a) + 0.0, 0.04 * np.sin(a), rng.uniform(0, 0.15, 600)])
    _, why = check_ball(side, BALL, CAMERA)
    assert why
    _, why = check_ball(np.zeros((5, 3)), BALL, CAMERA)
    assert "fewer than" in why


def test_target_shape_from_vertices_knows_a_ball_from_a_box():
    rng = np.random.default_rng(2)
    v = rng.normal(size=(400, 3))
    ball = TargetShape.from_vertices(BALL * v / np.linalg.norm(v, axis=1, keepdims=True))
    assert ball.radius == pytest.approx(BALL, rel=0.02)
    box = TargetShape.from_vertices(rng.uniform([-0.05, -0.02, 0], [0.05, 0.02, 0.2],
                                                (400, 3)))
    assert box.radius is None and box.extents[0] == pytest.approx(0.2, abs=0.01)


def _frame(rgb_of_label: dict[int, tuple[int, int, int]], depth_of_label, labels):
    """A synthetic frame: camera at CAMERA looking along -x (OpenCV axes)."""
    h, w = labels.shape
    rgb = np.zeros((h, w, 3), np.uint8)
    for k, colour in rgb_of_label.items():
        rgb[labels == k] = colour
    K = np.array([[300.0, 0, w / 2], [0, 300.0, h / 2], [0, 0, 1]])
    world_from_camera = np.eye(4)
    world_from_camera[:3, :3] = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    world_from_camera[:3, 3] = CAMERA
    return Observation(rgb=rgb, depth=depth_of_label.astype(np.float32), K=K,
                       world_from_camera=world_from_camera, joint_positions={})


def test_verify_takes_the_ball_and_refuses_a_flat_look_alike():
    h, w = 120, 160
    labels = np.zeros((h, w), np.int32)
    depth = np.zeros((h, w))
    # segment 1: a flat target-coloured patch at 0.9 m; segment 2: a ball of radius BALL
    labels[40:80, 10:60] = 1
    depth[40:80, 10:60] = 0.9
    v, u = np.mgrid[0:h, 0:w]
    x, y = (u - w / 2) / 300.0, (v - h / 2) / 300.0  # rays through pixels, camera frame
    ray = np.stack([x, y, np.ones_like(x)], -1)
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    c = np.array([0.06, 0.0, 0.8])  # ball centre in the camera frame
    b = ray @ c
    disc = b ** 2 - (c @ c - BALL ** 2)
    hit = (disc > 0) & (u > 80)
    t = b - np.sqrt(np.where(disc > 0, disc, 0))
    labels[hit] = 2
    depth[hit] = (t * ray[..., 2])[hit]
    colours = {1: (200, 225, 76), 2: (200, 225, 76)}
    obs = _frame(colours, depth, labels)
    detector = ColorTargetDetector()
    shape = TargetShape((0.095, 0.095, 0.095), BALL)
    seg = Segmentation(labels, "test")
    found = verify(obs, seg, shape, detector)
    assert found.label == 2 and found.fit is not None
    assert found.refused and 1 in found.refused
    assert verify(obs, seg, None, detector).label in (1, 2)  # colour alone takes either
    refused = verify(obs, seg, shape, detector, refuse={2: "a Pick here failed"})
    assert refused.label == 0 and refused.refused[2] == "a Pick here failed"
