"""scenecut on synthetic frames with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.perception.metrics import score_segmentation
from cluttersearch.perception.scenecut import SceneCutSegmenter
from cluttersearch.perception.segmenters import robot_spheres_function
from cluttersearch.robot.model import dual_iiwa7
from cluttersearch.robot.poses import tool_pose_down
from cluttersearch.robot.reach import ArmReach
from cluttersearch.types import Observation
from cluttersearch.world.scene import parse_scene
from cluttersearch.world.sim import SimWorld
from tests.conftest import scene_dict
from tests.synthetic import render_boxes

LOWER, UPPER = (-0.4, -0.6, -0.02), (0.4, 0.6, 0.5)


def segmenter():
    return SceneCutSegmenter(LOWER, UPPER, robot_spheres_function(dual_iiwa7()))


def sim_frame(objects, target=None, noise="none"):
    target = target or {"shape": "sphere", "radius": 0.03, "color": [200, 225, 76],
                        "position": [0.1, 0.45]}
    scene = parse_scene(scene_dict(objects=objects, target=target,
                                   camera={"depth_noise": noise}))
    world = SimWorld(scene, np.random.default_rng(0))
    return world, world.observe()


def boxes_frame(boxes):
    return render_boxes(boxes)


def n_segments(labels) -> int:
    return len(np.unique(labels[labels > 0]))


def test_two_touching_boxes_of_one_colour_are_split():
    red = (190, 40, 40)
    obs = boxes_frame([((-0.05, -0.10, 0.0), (0.03, 0.0, 0.15), red, 1),
                       ((-0.10, 0.0, 0.0), (-0.02, 0.10, 0.12), red, 2)])
    labels = segmenter().segment(obs).labels
    assert n_segments(labels) == 2
    assert score_segmentation(labels, obs.ground_truth_labels).f_measure > 0.9


def test_two_coloured_object_stays_whole():
    obs = boxes_frame([((-0.05, -0.06, 0.0), (0.03, 0.06, 0.08), (40, 60, 190), 1),
                       ((-0.05, -0.06, 0.08), (0.03, 0.06, 0.16), (230, 200, 30), 1)])
    labels = segmenter().segment(obs).labels
    assert n_segments(labels) == 1


def test_box_in_front_of_a_cylinder_of_the_same_colour():
    world, obs = sim_frame([
        {"shape": "box", "size": [0.05, 0.08, 0.10], "color": [60, 140, 60],
         "position": [0.06, 0.0]},
        {"shape": "cylinder", "radius": 0.05, "height": 0.2, "color": [60, 140, 60],
         "position": [-0.08, 0.0]}])
    labels = segmenter().segment(obs).labels
    assert n_segments(labels) == 3  # with the small target sphere
    assert score_segmentation(labels, obs.ground_truth_labels).f_measure > 0.85


def test_empty_table_gives_no_segment():
    obs = boxes_frame([])
    assert n_segments(segmenter().segment(obs).labels) == 0


def test_missing_depth_never_becomes_an_object():
    world, obs = sim_frame([{"shape": "box", "size": [0.06, 0.12, 0.15],
                             "color": [190, 40, 40], "position": [0.0, -0.1]}], noise="kinect")
    rng = np.random.default_rng(0)
    depth = obs.depth.copy()
    depth[rng.random(depth.shape) < 0.3] = 0.0
    holey = Observation(obs.rgb, depth, obs.K, obs.world_from_camera, obs.joint_positions,
                        obs.ground_truth_labels)
    labels = segmenter().segment(holey).labels
    assert not np.any(labels[depth == 0])
    assert score_segmentation(labels, np.where(depth > 0, obs.ground_truth_labels, 0)
                              ).f_measure > 0.8


def test_all_zero_depth_gives_an_empty_segmentation():
    obs = boxes_frame([((-0.05, -0.1, 0.0), (0.03, 0.0, 0.15), (190, 40, 40), 1)])
    empty = Observation(obs.rgb, np.zeros_like(obs.depth), obs.K, obs.world_from_camera,
                        obs.joint_positions)
    seg = segmenter().segment(empty)
    assert seg.labels.shape == obs.depth.shape and not np.any(seg.labels)


def test_never_marks_table_or_robot_pixels():
    world, _ = sim_frame([{"shape": "box", "size": [0.06, 0.12, 0.15], "color": [190, 40, 40],
                           "position": [0.0, -0.1]}])
    # hold the right arm over the table, in view of the camera
    reach = ArmReach(world.robot, world.robot.arm("right"))
    q = reach.solve(tool_pose_down((0.0, -0.2, 0.1), 0.0))
    assert q is not None
    world.set_arm("right", q)
    obs = world.observe()
    _, _, geom_ids = world.renderer.render(world.data)
    robot_bodies = {b for b in range(world.model.nbody)
                    if world.model.body(b).name.startswith(("left_", "right_"))}
    robot = np.isin(world.model.geom_bodyid[np.maximum(geom_ids, 0)], list(robot_bodies)) & (
        geom_ids >= 0)
    assert robot.sum() > 1000  # the arm is in view
    labels = segmenter().segment(obs).labels
    assert not np.any(labels[robot])
    background = obs.ground_truth_labels == 0
    assert np.count_nonzero(labels[background]) <= 0.01 * np.count_nonzero(labels)


def test_deterministic():
    world, obs = sim_frame([{"shape": "box", "size": [0.06, 0.12, 0.15],
                             "color": [190, 40, 40], "position": [0.0, -0.1]},
                            {"shape": "cylinder", "radius": 0.04, "height": 0.12,
                             "color": [40, 40, 190], "position": [-0.1, 0.1]}], noise="kinect")
    a = segmenter().segment(obs).labels
    b = segmenter().segment(obs).labels
    assert np.array_equal(a, b) and n_segments(a) == 3  # with the small target sphere


@pytest.mark.parametrize("name, f_min", [("C1", 0.85), ("D1", 0.80)])
def test_builtin_scene_quality(name, f_min):
    """The goals of docs/segmentation.md, per frame: sparse clutter above 0.85 (its mean goal
    0.90), packed dense clutter above 0.80 (its goal)."""
    from cluttersearch.world.scene import load_scene
    from tests.conftest import SCENES

    scene = load_scene(SCENES / f"{name}.toml")
    world = SimWorld(scene, np.random.default_rng(0))
    obs = world.observe()
    labels = segmenter().segment(obs).labels
    assert score_segmentation(labels, obs.ground_truth_labels).f_measure > f_min


def test_table_plane_is_found_under_clutter_covering_most_of_it():
    from cluttersearch.perception.geometry import fit_table_plane

    rng = np.random.default_rng(0)
    table = np.column_stack([rng.uniform(-0.4, 0.4, 3000), rng.uniform(-0.6, 0.6, 3000),
                             rng.normal(0.0, 0.002, 3000)])
    tops = np.column_stack([rng.uniform(-0.3, 0.3, 7000), rng.uniform(-0.4, 0.4, 7000),
                            rng.normal(0.12, 0.002, 7000)])  # a big flat box top, 70 %
    plane = fit_table_plane(np.vstack([table, tops]), np.random.default_rng(1))
    assert plane.normal[2] > 0.999
    assert plane.height(np.array([0.0, 0.0, 0.0])) == pytest.approx(0.0, abs=0.003)
