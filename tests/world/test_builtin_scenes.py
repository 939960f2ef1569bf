"""Every built-in scene builds, settles on the table, hides the target in the first view, and
puts every object within reach of at least one arm, for every jitter seed 0-9."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest

from cluttersearch.robot.reach import ArmReach, reachable_from_above
from cluttersearch.world.criteria import MIN_NEIGHBOURS, target_neighbours, world_report
from cluttersearch.world.generate import touching_objects
from cluttersearch.world.scene import load_scene
from cluttersearch.world.sim import SimWorld, scene_robot_hidden_share
from tests.conftest import SCENES

JITTER_SEEDS = range(10)
SCENE_NAMES = ["A", "B", "C1", "C2", "C3", "D1", "D2", "D3"]


def by_scene(names: list[str]) -> list:
    """The names as parameters grouped by scene (`--dist loadgroup`): a scene's tests run
    in one worker, so each settled world is built once there (`settled`)."""
    return [pytest.param(name, marks=pytest.mark.xdist_group(name)) for name in names]


@functools.cache
def settled(name: str, seed: int) -> SimpleNamespace:
    """What the tests read of a built-in scene settled under jitter seed `seed` (built once
    per process): its first frame, the objects' states, which objects touch another within
    3 mm and the objects near the target (D scenes), and the sparse-clutter report (C scenes)."""
    scene = load_scene(SCENES / f"{name}.toml")
    with SimWorld(scene, np.random.default_rng(seed), depth_noise="none") as world:
        obs = world.observe()
        return SimpleNamespace(
            scene=scene, target_label=world.target_label, n_objects=len(world.objects),
            target_in_view=bool(np.any(obs.ground_truth_labels == world.target_label)),
            depth_finite=bool(np.isfinite(obs.depth).all()), rgb_dtype=obs.rgb.dtype,
            states=[(s.name, s.position.copy(), s.bottom_z) for s in world.object_states()],
            touching=touching_objects(world, within=0.003) if name.startswith("D") else None,
            neighbours=target_neighbours(world) if name.startswith("D") else None,
            report=world_report(world) if name.startswith("C") else None)


@pytest.mark.parametrize("name", by_scene(SCENE_NAMES))
def test_scene_settles_hides_the_target_and_is_reachable(name):
    scene = load_scene(SCENES / f"{name}.toml")
    robot = scene.robot.build()
    reaches = [ArmReach(robot, arm) for arm in robot.arms]
    for seed in JITTER_SEEDS:
        world = settled(name, seed)
        assert not world.target_in_view, (name, seed)
        for state_name, position, bottom_z in world.states:
            x, y = position[:2]
            assert bottom_z > -0.01 and scene.workspace.contains_xy(x, y)
            assert reachable_from_above(reaches, x, y), (name, seed, state_name)
        assert world.depth_finite and world.rgb_dtype == np.uint8


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_the_parked_robot_leaves_the_table_in_view(name):
    assert scene_robot_hidden_share(load_scene(SCENES / f"{name}.toml")) <= 0.05


@pytest.mark.parametrize("name", by_scene(["D1", "D2", "D3"]))
def test_dense_scenes_are_dense(name):
    """D scenes: after settling, most objects (more than half) touch another within 3 mm, the
    target among them, for every jitter seed 0-9."""
    for seed in JITTER_SEEDS:
        world = settled(name, seed)
        assert len(world.touching) > world.n_objects / 2, (name, seed, sorted(world.touching))
        assert world.target_label in world.touching, (name, seed)


@pytest.mark.parametrize("name", by_scene(["D1", "D2", "D3"]))
def test_dense_scenes_box_the_target_in(name):
    """D scenes: at least MIN_NEIGHBOURS objects within 1 cm of the target for every jitter
    seed 0-9 (world/criteria.py `target_neighbours`; tools/make_d_scenes.py draws others)."""
    for seed in JITTER_SEEDS:
        near = settled(name, seed).neighbours
        assert len(near) >= MIN_NEIGHBOURS, (name, seed, near)


def test_catalogue_shapes_settle(rng):
    from cluttersearch.world.scene import parse_scene
    from tests.conftest import scene_dict
    from tests.world.test_shapes_and_meshes import PARAMS

    objects = []
    for i, (shape, params) in enumerate(sorted(PARAMS.items())):
        obj = {"shape": shape, "position": [-0.25 + 0.17 * (i % 4), -0.4 + 0.25 * (i // 4)],
               **{k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}}
        objects.append(obj)
    scene = parse_scene(scene_dict(objects=objects, target={
        "shape": "sphere", "radius": 0.03, "color": [200, 225, 76], "position": [0.2, 0.4]}))
    world = SimWorld(scene, rng)
    assert len(world.object_states()) == len(PARAMS) + 1  # all on the table (else SceneError)


def test_an_object_off_the_table_is_a_scene_error(rng):
    from cluttersearch.world.scene import SceneError, parse_scene
    from tests.conftest import scene_dict

    world = SimWorld(parse_scene(scene_dict()), rng)
    adr = world.model.jnt_qposadr[world.model.body("object_1").jntadr[0]]
    world.data.qpos[adr:adr + 3] = (0.0, 0.0, -0.7)  # as if it had fallen to the floor
    import mujoco

    mujoco.mj_forward(world.model, world.data)
    with pytest.raises(SceneError, match="'target' settled off the table"):
        world._check_on_table()


@pytest.mark.parametrize("name", by_scene(["C1", "C2", "C3"]))
def test_the_c_scenes_are_arbitrary_sparse_clutter(name):
    """8-10 objects with space between them, at least three that could hide the ball, the
    target behind one that does not cast the largest shadow, for every jitter seed 0-9
    (world/criteria.py; the scenes were drawn by tools/make_c_scenes.py)."""
    for seed in JITTER_SEEDS:
        assert settled(name, seed).report.problems() == [], (name, seed)


def test_the_criteria_of_a_built_world_are_those_of_the_scene():
    """world_report on a world built as sparse_clutter_report builds it gives its report."""
    from cluttersearch.world.criteria import sparse_clutter_report

    assert sparse_clutter_report(settled("C2", 3).scene, 3) == settled("C2", 3).report


def test_the_old_c1_fails_the_criteria_it_was_rebuilt_for(tmp_path):
    """The criteria can fail: C1 as it was before 0.2.0 (six objects, the target behind the
    largest shadow) does not meet them."""
    from cluttersearch.world.criteria import sparse_clutter_report
    from cluttersearch.world.scene import parse_scene
    from tests.conftest import scene_dict

    data = scene_dict(
        target={"mesh": "ycb:054_softball", "color": [200, 225, 76], "position": [-0.09, 0.06]},
        objects=[{"mesh": "ycb:003_cracker_box", "color": [196, 40, 32], "position": [0.02, 0.05]},
                 {"mesh": "ycb:002_master_chef_can", "color": [40, 80, 160],
                  "position": [0.18, -0.22]}])
    report = sparse_clutter_report(parse_scene(data), 0)
    problems = report.problems()
    assert report.target_behind_largest and any("objects (wanted" in p for p in problems)


@pytest.mark.parametrize("seed", range(6))
def test_holds_ball_equals_the_erosion_of_the_whole_grid(seed):
    from scipy import ndimage

    from cluttersearch.world.criteria import holds_ball

    rng = np.random.default_rng(seed)
    shape = (30, 40, 25)
    r = 4
    a = np.arange(-r, r + 1)
    ball = a[:, None, None] ** 2 + a[None, :, None] ** 2 + a[None, None, :] ** 2 <= r * r
    lo = rng.integers(0, 12, 3)
    size = rng.integers(4, 14, 3)
    block = np.argwhere(np.ones(size, bool)) + lo
    block = block[np.all(block < shape, axis=1)]
    voxels = block[rng.random(len(block)) < [1.0, 0.97, 0.9, 0.8, 1.0, 0.95][seed]]
    whole = np.zeros(shape, bool)
    whole[tuple(voxels.T)] = True
    assert holds_ball(voxels, ball) == bool(ndimage.binary_erosion(whole, structure=ball).any())


def _hull_gap_reference(a, b):
    """The footprint gap as first written: every vertex against every edge, in Python."""
    from matplotlib.path import Path as PolyPath

    def point_edge(p, poly):
        best = np.inf
        for i in range(len(poly)):
            u, v = poly[i], poly[(i + 1) % len(poly)]
            t = np.clip((p - u) @ (v - u) / max((v - u) @ (v - u), 1e-12), 0.0, 1.0)
            best = min(best, float(np.linalg.norm(p - (u + t * (v - u)))))
        return best

    if PolyPath(a).contains_points(b).any() or PolyPath(b).contains_points(a).any():
        return 0.0
    return min(min(point_edge(p, b) for p in a), min(point_edge(p, a) for p in b))


@pytest.mark.parametrize("seed", range(8))
def test_the_footprint_gap_equals_the_reference(seed):
    from scipy.spatial import ConvexHull

    from cluttersearch.world.criteria import _hull_gap

    rng = np.random.default_rng(seed)
    polys = []
    for centre in (rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.1, 0.1, 2)):
        pts = centre + rng.uniform(-0.04, 0.04, (12, 2))
        polys.append(pts[ConvexHull(pts).vertices])
    assert _hull_gap(*polys) == pytest.approx(_hull_gap_reference(*polys), abs=1e-12)
