"""Scene files: every kind of mistake gets a message naming the file, key and expectation."""

from __future__ import annotations

import pytest

from cluttersearch.world.scene import SceneError, load_scene, parse_scene
from tests.conftest import SCENES, scene_dict


def problems(data) -> list[str]:
    with pytest.raises(SceneError) as info:
        parse_scene(data, "bad.toml")
    return info.value.problems


def test_minimal_scene_parses_with_documented_defaults():
    scene = parse_scene(scene_dict(), "ok.toml")
    assert scene.camera.image_size == (640, 480)
    assert scene.robot.base == (0.5, 0.0, 0.0)
    assert scene.target.is_target and scene.max_actions == 0


@pytest.mark.parametrize("data, key, words", [
    (scene_dict(format=2), "format", "unsupported"),
    ({k: v for k, v in scene_dict().items() if k != "name"}, "name", "missing"),
    ({k: v for k, v in scene_dict().items() if k != "target"}, "target", "missing"),
    (scene_dict(colour=1), "colour", "unknown key"),
    (scene_dict(camera={"fov_y": "wide"}), "camera.fov_y", "finite number"),
    (scene_dict(camera={"resolution": [640]}), "camera.resolution", "width, height"),
    (scene_dict(camera={"depth_noise": "fancy"}), "camera.depth_noise", "kinect"),
    (scene_dict(workspace={"x": [0.4, -0.4]}), "workspace.x", "min < max"),
    (scene_dict(jitter={"yaw": -1}), "jitter.yaw", "[0.0, 180.0]"),
    (scene_dict(robot={"model": "ur5"}), "robot.model", "iiwa7"),
    (scene_dict(objects=[{"shape": "cone", "position": [0, 0]}]), "objects[0].shape",
     "known shapes"),
    (scene_dict(objects=[{"shape": "box", "position": [0, 0]}]), "objects[0].size", "missing"),
    (scene_dict(objects=[{"shape": "box", "size": [0.1, -0.1, 0.1], "position": [0, 0]}]),
     "objects[0].size", "> 0"),
    (scene_dict(objects=[{"shape": "sphere", "radius": 0.03, "position": [0, 0],
                          "color": [300, 0, 0]}]), "objects[0].color", "0-255"),
    (scene_dict(objects=[{"shape": "sphere", "radius": 0.03, "position": [2.0, 0]}]),
     "objects[0].position", "outside the workspace"),
    (scene_dict(objects=[{"shape": "sphere", "radius": 0.03, "position": [0, 0],
                          "size": [1, 1, 1]}]), "objects[0].size", "unknown key"),
    (scene_dict(objects=[{"mesh": "nowhere.obj", "position": [0, 0]}]), "objects[0].mesh",
     "not found"),
    (scene_dict(objects=[{"shape": "sphere", "radius": 0.03, "mesh": "ycb:x",
                          "position": [0, 0]}]), "objects[0].mesh", "not both"),
    (scene_dict(objects=[{"name": "target", "shape": "sphere", "radius": 0.03,
                          "position": [0, 0]}]), "objects", "more than one"),
])
def test_each_mistake_is_named(data, key, words):
    found = problems(data)
    assert any(p.startswith(f"bad.toml: {key}:") and words in p for p in found), found


def test_all_problems_are_reported_at_once():
    data = scene_dict(format=3, camera={"fov_y": -5})
    assert len(problems(data)) == 2


def test_invalid_toml_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("format = = 1")
    with pytest.raises(SceneError, match="broken.toml: not valid TOML"):
        load_scene(path)


def test_builtin_scenes_are_valid():
    names = sorted(p.stem for p in SCENES.glob("*.toml"))
    assert names == ["A", "B", "C1", "C2", "C3", "D1", "D2", "D3"]
    for path in SCENES.glob("*.toml"):
        scene = load_scene(path)
        assert scene.target.mesh == "ycb:054_softball"
        n = len(scene.objects)
        if scene.name.startswith("C"):
            assert 8 <= n <= 10  # arbitrary sparse clutter (world/criteria.py)
        if scene.name.startswith("D"):
            assert 7 <= n <= 10


@pytest.mark.parametrize("name", ["../../outside", "/abs", "a/b", ".hidden", "", "x" * 65,
                                  "sp ace", "ä"])
def test_a_scene_name_that_could_leave_the_output_folder_is_refused(name):
    with pytest.raises(SceneError, match="name: expected"):
        parse_scene({**scene_dict(), "name": name})


def test_generated_and_builtin_names_are_valid_names():
    for name in ("D1", "C1", "dense-8000", "random-v2.sparse-0001", "a_b"):
        assert parse_scene({**scene_dict(), "name": name}).name == name


@pytest.mark.parametrize("make, words", [
    (lambda tmp: tmp, "cannot read file"),  # a folder
    (lambda tmp: tmp / "absent.toml", "cannot read file"),
    (lambda tmp: _fifo(tmp), "not a regular file"),  # would block or read without end
    (lambda tmp: _big(tmp), "more than a scene file's"),
])
def test_a_scene_path_that_is_no_scene_file_is_refused_before_reading(tmp_path, make, words):
    with pytest.raises(SceneError, match=words):
        load_scene(make(tmp_path))


def _fifo(tmp):
    import os

    path = tmp / "pipe.toml"
    os.mkfifo(path)
    return path


def _big(tmp):
    path = tmp / "big.toml"
    path.write_text("# " + "x" * 2_000_000 + "\n")
    return path


def test_scene_errors_cross_processes_whole():
    """A worker's SceneError reaches the campaign with its problems, not one character each;
    a single message is one problem."""
    import pickle

    error = SceneError(["a.toml: object 'x' settled off the table", "a.toml: another"])
    back = pickle.loads(pickle.dumps(error))
    assert back.problems == error.problems and str(back) == str(error)
    assert SceneError("a.toml: one problem").problems == ["a.toml: one problem"]
