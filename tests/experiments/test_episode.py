"""Whole baseline episodes: scene A succeeds within the move limit; a seed fixes the episode."""

from __future__ import annotations

import json

import pytest

from cluttersearch.agent import (
    AGENT_SPECS,
    AgentConfig,
    AgentNotAvailable,
    check_agent_name,
    describe,
)
from cluttersearch.cli import main
from cluttersearch.completion import WEIGHTS_DIR
from cluttersearch.experiments.episode import public, run_sim_episode
from cluttersearch.experiments.provenance import platform_info
from cluttersearch.world.scene import load_scene
from tests.conftest import SCENES


@pytest.fixture(scope="module")
def scene_a():
    return load_scene(SCENES / "A.toml")


def actions_of(record):
    return [(s["primitive"], s["object"], s["parameters"]) for s in record["steps"]]


def test_baseline_retrieves_the_target_in_scene_a(scene_a, tmp_path):
    record = run_sim_episode(scene_a, "baseline", seed=1, out_dir=tmp_path)
    assert record["success"], record["failure"]
    assert 1 <= record["actions"] <= scene_a.max_actions
    assert record["steps"][-1]["primitive"] == "pick"
    written = json.loads((tmp_path / "episode.json").read_text())
    assert written == json.loads(json.dumps(public(record)))
    for key in ("scene", "agent", "seed", "success", "actions", "failure", "steps", "robot",
                "uses_simulator_truth", "pick_place_non_targets"):
        assert key in written
    assert written["robot"] == "dual-iiwa7" and written["pick_place_non_targets"] is False
    assert written["platform"] == json.loads(json.dumps(platform_info()))  # where it ran
    assert all(s["primitive"] in ("push", "slide") for s in written["steps"][:-1])
    for step in written["steps"]:
        assert set(step["reward"]) == {"information", "dispersion", "direction", "collision",
                                       "sweep", "total"}
        assert {"observe", "segment", "map", "plan", "execute"} <= set(step["timing_s"])


def without_timings(record):
    """The public record without wall-clock figures, the only part a seed does not fix."""
    out = json.loads(json.dumps(public(record)))
    out.pop("wall_time_s")
    out.pop("loop_wall_time_s")
    for step in out["steps"]:
        step.pop("timing_s")
    return out


def test_same_seed_same_episode(scene_a):
    first = run_sim_episode(scene_a, "baseline", seed=3)
    second = run_sim_episode(scene_a, "baseline", seed=3)
    assert actions_of(first) == actions_of(second)
    assert without_timings(first) == without_timings(second)  # rewards, sim time, outcome


@pytest.mark.parametrize("agent", [a for a in AGENT_SPECS if a != "baseline"])
def test_every_agent_gives_the_same_episode_for_the_same_seed(scene_a, agent):
    first = run_sim_episode(scene_a, agent, seed=3, max_actions=2)
    second = run_sim_episode(scene_a, agent, seed=3, max_actions=2)
    assert first["steps"] and actions_of(first) == actions_of(second)
    assert without_timings(first) == without_timings(second)


def test_agents_are_composed_from_their_stages():
    stages = {name: (spec.completion, spec.memory, spec.target_oracle,
                     spec.uses_simulator_truth) for name, spec in AGENT_SPECS.items()}
    assert stages == {
        "baseline": ("none", False, False, False),
        "memory": ("none", True, False, False),
        "completion": ("network", False, False, False),
        "full": ("network", True, False, False),
        "oracle-shape": ("truth", True, False, True),
        "oracle-target": ("none", False, True, True),
    }
    config = AgentConfig()
    full = describe(AGENT_SPECS["full"], config)
    assert full["memory"]["decay"] == {"alpha_visible": 0.1, "alpha_hidden": 0.8,
                                       "target_fraction": 0.8, "removal_band": 0.2}
    assert len(full["completion_model_sha256"]) == 64
    assert describe(AGENT_SPECS["oracle-shape"], config)["completion_from_truth"] is True
    assert "memory" not in describe(AGENT_SPECS["baseline"], config)
    with pytest.raises(AgentNotAvailable, match="unknown agent 'oracle'"):
        check_agent_name("oracle")
    assert main(["run", "--scene", "A", "--agent", "oracle", "--out", "/tmp/x"]) == 2


def test_a_corrupt_weights_file_is_a_clear_error(tmp_path, capsys):
    from cluttersearch.completion.infer import OnnxCompleter, WeightsUnreadable

    weights = tmp_path / "cut.onnx"
    weights.write_bytes((WEIGHTS_DIR / "c_free_occluded.onnx").read_bytes()[:5000])
    with pytest.raises(WeightsUnreadable, match="cut.onnx: not a loadable ONNX"):
        OnnxCompleter(weights)
    assert main(["run", "--scene", "A", "--agent", "full", "--completion-model", str(weights),
                 "--out", str(tmp_path / "run")]) == 2
    assert "cut.onnx: not a loadable ONNX completion model" in capsys.readouterr().err


def test_scene_check_command(tmp_path, capsys):
    assert main(["scene", "check", str(SCENES / "A.toml"), str(SCENES / "D1.toml")]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text('format = 1\nname = "x"\n[target]\nshape = "cone"\nposition = [0, 0]\n')
    assert main(["scene", "check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "bad.toml: target.shape: unknown shape 'cone'" in err


def test_scene_render_command(tmp_path):
    out = tmp_path / "A.png"
    assert main(["scene", "render", str(SCENES / "A.toml"), "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_unstable_simulation_is_a_recorded_failure(scene_a, monkeypatch, tmp_path):
    from cluttersearch.world import sim

    def explode(self, action):
        raise sim.SimulationUnstable("runaway velocity 99.0 (limit 50.0)")

    monkeypatch.setattr(sim.SimWorld, "execute", explode)
    record = run_sim_episode(scene_a, "baseline", seed=0, out_dir=tmp_path)
    assert not record["success"]
    assert record["failure"].startswith("simulation unstable: runaway velocity")
    # the action that was being executed is named (it is not a finished step)
    assert " during action 1 (" in record["failure"] and record["actions"] == 0
    assert record["failure"].endswith(" arm)") and record["steps"] == []
    assert json.loads((tmp_path / "episode.json").read_text())["failure"] == record["failure"]


def test_empty_segmentation_is_a_recorded_failure(scene_a, monkeypatch):
    import numpy as np

    from cluttersearch.perception import segmenters
    from cluttersearch.types import Segmentation

    monkeypatch.setattr(segmenters.OracleSegmenter, "segment",
                        lambda self, obs: Segmentation(np.zeros(obs.depth.shape, np.int32),
                                                       "oracle"))
    from cluttersearch.agent import AgentConfig

    record = run_sim_episode(scene_a, "baseline", seed=0, config=AgentConfig(segmenter="oracle"))
    assert not record["success"] and record["actions"] == 0
    assert "no object segments" in record["failure"]


def test_completion_agent_retrieves_the_target_and_records_its_model(scene_a, tmp_path):
    from cluttersearch.agent import AgentConfig
    from cluttersearch.completion import WEIGHTS_DIR
    from cluttersearch.digest import file_sha256

    record = run_sim_episode(scene_a, "completion", seed=1, out_dir=tmp_path)
    assert record["success"], record["failure"]
    default = WEIGHTS_DIR / "f_free_scenes.onnx"
    assert record["completion_model"] == "shipped:f_free_scenes.onnx"  # not the checkout
    assert record["completion_model_sha256"] == file_sha256(default)
    assert record["completion_threshold"] == pytest.approx(0.95)  # infer.AGENT_THRESHOLD
    assert all("complete" in step["timing_s"] for step in record["steps"])
    other = str(WEIGHTS_DIR / "b_recgan_occluded.onnx")
    record = run_sim_episode(scene_a, "completion", seed=0, max_actions=1,
                             config=AgentConfig(completion_model=other,
                                                completion_threshold=0.9))
    assert record["completion_model"] == "shipped:b_recgan_occluded.onnx"
    assert record["completion_threshold"] == 0.9
    assert main(["run", "--scene", "A", "--agent", "completion", "--completion-model",
                 str(tmp_path / "none.onnx"), "--out", str(tmp_path / "x")]) == 2


def test_a_visible_target_out_of_reach_is_an_explained_failure(tmp_path):
    # the one-arm model (scene format 1's robot before the two-arm default) cannot reach it
    scene_file = tmp_path / "far.toml"
    scene_file.write_text(
        'format = 1\nname = "far"\n[robot]\nmodel = "iiwa7"\nbase = [0.5, 0.0]\n'
        '[target]\nmesh = "ycb:054_softball"\n'
        'color = [200, 225, 76]\nposition = [-0.36, 0.0]\n'
        '[[objects]]\nshape = "box"\nsize = [0.06, 0.06, 0.1]\nposition = [0.05, -0.25]\n')
    record = run_sim_episode(load_scene(scene_file), "baseline", seed=0)
    assert not record["success"] and record["actions"] == 0 and record["robot"] == "iiwa7"
    assert "out of the robot's reach" in record["failure"]


def test_the_two_arm_robot_reaches_what_one_arm_cannot(tmp_path):
    scene_file = tmp_path / "far.toml"
    scene_file.write_text(
        'format = 1\nname = "far"\n[target]\nmesh = "ycb:054_softball"\n'
        'color = [200, 225, 76]\nposition = [-0.36, 0.0]\n'
        '[[objects]]\nshape = "box"\nsize = [0.06, 0.06, 0.1]\nposition = [0.05, -0.25]\n')
    record = run_sim_episode(load_scene(scene_file), "baseline", seed=0)
    assert record["success"] and record["actions"] == 1, record["failure"]
    assert record["steps"][0]["primitive"] == "pick"


def test_a_camera_the_robot_hides_says_so(tmp_path, capsys):
    """The issue's case: the one-arm robot in front of a camera at (0.95, 0, 0.65) hides the
    table; the run says why it found no object, and scene check warns with the hidden share."""
    scene_file = tmp_path / "blind.toml"
    scene_file.write_text(
        'format = 1\nname = "blind"\n[robot]\nmodel = "iiwa7"\n[camera]\n'
        'position = [0.95, 0.0, 0.65]\n[target]\nshape = "sphere"\nradius = 0.04\n'
        'position = [0.0, 0.0]\ncolor = [200, 225, 76]\n'
        '[[objects]]\nshape = "box"\nsize = [0.06, 0.06, 0.1]\nposition = [0.05, -0.25]\n')
    from cluttersearch.world.sim import scene_robot_hidden_share

    scene = load_scene(scene_file)
    assert scene_robot_hidden_share(scene) > 0.05
    record = run_sim_episode(scene, "baseline", seed=0)
    assert record["actions"] == 0 and "the robot hides" in record["failure"]
    assert main(["scene", "check", str(scene_file)]) == 0
    assert "warning: the parked robot hides" in capsys.readouterr().err


def test_bad_scene_files_are_clear_errors(tmp_path, capsys):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    for command in (["scene", "check", str(binary)],
                    ["run", "--scene", str(binary), "--out", str(tmp_path / "r")]):
        assert main(command) == 1
        err = capsys.readouterr().err
        assert "binary.toml" in err and "not UTF-8 text" in err
    missing = tmp_path / "missing_mesh.toml"
    missing.write_text('format = 1\nname = "m"\n[target]\nshape = "sphere"\nradius = 0.04\n'
                       'position = [0.0, 0.0]\n[[objects]]\nmesh = "ycb:999_x"\n'
                       'position = [0.1, 0.1]\n')
    for command in (["scene", "check", str(missing)],
                    ["run", "--scene", str(missing), "--out", str(tmp_path / "r")]):
        assert main(command) == 1
        err = capsys.readouterr().err
        assert "missing_mesh.toml: objects[0].mesh: ycb:999_x: no YCB model" in err
