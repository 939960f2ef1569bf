"""Belief integration and shadows on hand-checkable inputs."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import compute_shadows
from cluttersearch.types import Observation, Segmentation
from tests.synthetic import render_boxes


def box_scene_observation(boxes, width=160, height=120):
    """Boxes ((lo, hi) corners) seen from (0.6, 0, 0.5); labels 1.. per box, 0 for the table."""
    obs = render_boxes([(lo, hi, (150, 150, 150), k) for k, (lo, hi) in enumerate(boxes, 1)],
                       camera=(0.6, 0.0, 0.5), width=width, height=height)
    return obs, Segmentation(obs.ground_truth_labels, "test")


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


def test_the_kept_view_mask_gives_the_shadow_voxels_of_each_steps_projection():
    """compute_shadows filters the unknown voxels by a view mask computed once per grid and
    camera; the reference projects each step's unknown centres, as before 0.12.0."""
    from cluttersearch.mapping.raycast import first_occupied_toward
    from cluttersearch.mapping.shadows import in_view, view_mask

    near = ((0.05, -0.03, 0.0), (0.09, 0.03, 0.12))
    far = ((-0.15, 0.08, 0.0), (-0.11, 0.12, 0.04))
    obs, seg = box_scene_observation([near, far], width=64, height=48)  # a narrow view
    grid = VoxelGrid.over_box((-0.4, -0.4, -0.02), (0.4, 0.4, 0.3), 0.01)
    belief = integrate(Belief(grid), obs, seg)
    unknown = np.argwhere(belief.unknown)
    centres = grid.centers(unknown)
    keep = centres[:, 2] > 0.0
    unknown, centres = unknown[keep], centres[keep]
    keep = in_view(centres, obs.K, obs.world_from_camera, 64, 48)
    unknown, centres = unknown[keep], centres[keep]
    occupied = (belief.occupied & ~belief.remembered).astype(np.uint8)
    flat = first_occupied_toward(np.ascontiguousarray(centres), belief.camera_position,
                                 occupied, grid.origin, grid.voxel_size, grid.shape)
    occluders = np.where(flat >= 0, belief.labels.ravel()[np.maximum(flat, 0)], 0)
    mask = view_mask(grid, obs.K, obs.world_from_camera, 64, 48)
    assert 0 < np.count_nonzero(mask) < mask.size  # some voxels are out of view
    for _ in range(2):  # computed, then kept
        shadows = compute_shadows(belief, obs)
        assert np.array_equal(shadows.voxels, unknown)
        assert np.array_equal(shadows.occluders, occluders)
    assert view_mask(grid, obs.K, obs.world_from_camera, 64, 48) is mask


def test_ray_modes_per_point_is_every_pixel_and_per_voxel_never_adds_free_space():
    import pytest

    from cluttersearch.cli import RAY_MODES as CLI_RAY_MODES
    from cluttersearch.mapping.belief import RAY_MODES, SensorModel, cast_frame
    from cluttersearch.mapping.raycast import carve_rays
    from cluttersearch.sensing.camera import backproject

    obs, seg = box_scene_observation([((-0.05, -0.05, 0.0), (0.05, 0.05, 0.10))], 320, 240)
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.02), (0.2, 0.2, 0.3), 0.01)
    exact = integrate(Belief(grid, SensorModel(rays="per-point")), obs, seg)
    fast = integrate(Belief(grid, SensorModel(rays="per-voxel")), obs, seg)
    points = backproject(obs.depth, obs.K, obs.world_from_camera)
    free, hit = carve_rays(obs.camera_position.astype(np.float64), points, grid.origin,
                           grid.voxel_size, grid.shape)
    assert np.array_equal(exact.observed, free.astype(bool) | hit.astype(bool))
    assert np.array_equal(exact.sensed_occupied, fast.sensed_occupied)  # the same hits
    assert not (fast.free & ~exact.free).any()
    assert fast.free.sum() > 0.9 * exact.free.sum()
    # the default belief is the exact one, in the library and on the command line
    assert SensorModel().rays == "per-point" == RAY_MODES[0]
    assert np.array_equal(integrate(Belief(grid), obs, seg).free, exact.free)
    from cluttersearch.cli import build_parser
    from cluttersearch.cli.episode import _agent_config
    assert _agent_config(build_parser().parse_args(["paper"])).sensor.rays == "per-point"
    with pytest.raises(ValueError, match="SensorModel.rays"):
        SensorModel(rays="every")
    with pytest.raises(ValueError, match="rays"):
        cast_frame(grid, obs, "every")
    assert CLI_RAY_MODES == RAY_MODES


def test_the_compiled_sensor_update_equals_numpys():
    from cluttersearch.mapping.belief import FrameRays, apply_sensor, apply_sensor_reference

    rng = np.random.default_rng(9)
    grid = VoxelGrid(np.zeros(3), 0.01, (30, 20, 10))
    fast, slow = Belief(grid), Belief(grid)
    for _ in range(12):  # enough scans to reach both clamps
        hit = rng.random(grid.shape) < 0.3
        carved = (rng.random(grid.shape) < 0.5) & ~hit
        rays = FrameRays(np.zeros((0, 3)), np.zeros((1, 1), bool), hit, carved, np.ones(3))
        apply_sensor(fast, rays)
        apply_sensor_reference(slow, rays)
        assert np.array_equal(fast.log_odds, slow.log_odds)
        assert np.array_equal(fast.observed, slow.observed)
    assert fast.log_odds.max() == np.float32(np.log(0.971 / 0.029))
    assert fast.log_odds.min() == np.float32(np.log(0.1192 / 0.8808))


def test_completed_voxels_are_shadows_again_once_the_target_stays_unseen():
    """completed_shadow_patience: while the target has been seen within that many frames
    completed voxels leave the shadows; after, the shadows are the uncompleted ones."""
    from dataclasses import replace

    from cluttersearch.agent import AgentConfig, make_agent
    from cluttersearch.world.scene import find_scene, load_scene
    from cluttersearch.world.sim import SimWorld

    scene = load_scene(find_scene("A"))
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast") as world:
        observation = world.observe()
        counts = {}
        for patience in (None, 0, 1):
            agent = make_agent("completion", scene.workspace, world.robot,
                               replace(AgentConfig(), completed_shadow_patience=patience),
                               world.target_shape())
            first = agent.perceive(observation)
            assert not first.target.label  # A hides the ball
            second = agent.perceive(observation)
            counts[patience] = (len(first.shadows.voxels), len(second.shadows.voxels))
            completed = int(np.count_nonzero(first.belief.completed))
    held_back, _ = counts[None]
    assert completed > 0
    assert counts[None][1] == held_back
    assert counts[0][0] == counts[0][1] > held_back  # from the first frame
    assert counts[1][0] == held_back < counts[1][1]  # from the second
