"""`scene check` says whether a scene can be played (world.playable), in simulation."""

from __future__ import annotations

import tomli_w

from cluttersearch.cli import main
from cluttersearch.world.playable import playability, target_colour_detected
from cluttersearch.world.scene import load_scene, parse_scene
from tests.conftest import scene_dict

BOX = {"shape": "box", "size": [0.06, 0.06, 0.12], "color": [90, 90, 200]}


def _write(tmp_path, **overrides):
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps(scene_dict(**overrides)))
    return path


def test_a_hopeless_scene_is_refused_with_each_reason(tmp_path, capsys):
    path = _write(tmp_path, target={"shape": "sphere", "radius": 0.04, "color": [40, 40, 220],
                                    "position": [0.2, 0.0]})  # in plain view, blue, no objects
    assert main(["scene", "check", str(path)]) == 1
    err = capsys.readouterr().err
    assert "cannot be played: no objects besides the target" in err
    assert "outside the target detector's hue band" in err
    assert "the target is visible in the first frame" in err
    capsys.readouterr()
    # without simulation, what needs none is still checked (no objects, the colour) ...
    assert main(["scene", "check", "--no-simulate", str(path)]) == 1
    err = capsys.readouterr().err
    assert "no objects besides the target" in err and "hue band" in err
    assert "visible in the first frame" not in err  # ... and what needs a simulation is not


def test_a_target_out_of_reach_is_found(tmp_path):
    scene = parse_scene(scene_dict(
        workspace={"x": [-2.0, 2.0], "y": [-2.0, 2.0], "z": [-0.02, 0.5]},
        target={"shape": "sphere", "radius": 0.04, "color": [200, 225, 76],
                "position": [-1.5, 1.5]},
        objects=[{**BOX, "position": [0.0, 0.0]}]))
    assert any("target" in p and "out of the robot's reach" in p for p in playability(scene))


def test_the_built_in_scenes_can_be_played():
    from tests.conftest import SCENES

    scene = load_scene(SCENES / "C1.toml")
    assert target_colour_detected(scene) and playability(scene) == []


def test_a_scene_may_give_its_target_s_hue_range(tmp_path):
    """A blue target is found when the scene says its hue; the agent's detector follows."""
    import json

    from cluttersearch.experiments.episode import run_sim_episode
    from cluttersearch.world.playable import scene_detector

    blue = {"shape": "sphere", "radius": 0.04, "color": [40, 40, 220], "position": [-0.05, 0.1]}
    scene = parse_scene(scene_dict(target={**blue, "hue_range": [220, 260]},
                                   objects=[{**BOX, "position": [0.05, 0.1]}]))
    assert scene.target.hue_range == (220.0, 260.0)
    assert target_colour_detected(scene)
    assert scene_detector(scene).hue_range == (220.0, 260.0)
    plain = parse_scene(scene_dict(target=blue, objects=[{**BOX, "position": [0.05, 0.1]}]))
    assert not target_colour_detected(plain)
    record = run_sim_episode(scene, "baseline", seed=0, max_actions=1)
    assert json.loads(json.dumps(record, default=str))["target_hue_range"] == [220.0, 260.0]


def test_hue_range_is_for_the_target_only_and_bounded():
    import pytest

    from cluttersearch.world.scene import SceneError

    with pytest.raises(SceneError, match="objects\\[0\\].hue_range: unknown key"):
        parse_scene(scene_dict(objects=[{**BOX, "position": [0.05, 0.1], "hue_range": [1, 2]}]))
    with pytest.raises(SceneError, match="target.hue_range"):
        parse_scene(scene_dict(target={"shape": "sphere", "radius": 0.04, "position": [0, 0],
                                       "hue_range": [300, 400]}))
