"""The settings tree (config.py): every setting documented, --set and experiment files
checked before any work, and the resolved tree recorded and compared by campaigns."""

from __future__ import annotations

import json

import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.cli import main
from cluttersearch.config import (
    ConfigError,
    describe_settings,
    parse_assignments,
    read_experiment,
    resolved,
    settings,
    with_settings,
)


def test_every_setting_has_help_and_a_unique_key():
    found = settings(AgentConfig)
    keys = [s.key for s in found]
    assert len(keys) == len(set(keys)) and len(keys) > 40
    assert not [s.key for s in found if not s.doc]
    for key in ("target_room", "planner.push_turn_deg", "memory.decay.alpha_hidden",
                "sensor.rays", "planner.motion.max_samples"):
        assert key in keys
    text = describe_settings(AgentConfig)
    assert "planner.push_turn_deg (float) = 45.0" in text


def test_with_settings_sets_nested_values_and_keeps_the_rest():
    base = AgentConfig()
    config = with_settings(base, {"planner.push_turn_deg": "30", "target_room": 0.8,
                                  "memory.free_alpha_hidden": "none",
                                  "detector.hue_range": "50, 90",
                                  "planner.near_push_start": "false"}, "--set")
    assert config.planner.push_turn_deg == 30.0 and config.target_room == 0.8
    assert config.memory.free_alpha_hidden is None
    assert config.detector.hue_range == (50.0, 90.0)
    assert config.planner.near_push_start is False
    assert config.planner.push_samples == base.planner.push_samples
    assert base.planner.push_turn_deg == 45.0  # the original is untouched


@pytest.mark.parametrize("values, message", [
    ({"planner.nope": 1}, "no setting 'planner.nope'"),
    ({"push_turn_deg": 1}, "did you mean planner.push_turn_deg"),
    ({"target_room": 2}, "target_room = 2.0 must lie in [0, 1]"),
    ({"target_room": "nan"}, "expects a finite number"),
    ({"planner.push_samples": "2.5"}, "expects an integer"),
    ({"planner.push_samples": -3}, "must lie in [0, 1000]"),
    ({"target_check.min_points": -3}, "must lie in [0, 1e+06]"),
    ({"planner.push_samples": 10 ** 30}, "out of range"),
    ({"planner.near_push_start": "maybe"}, "expects true or false"),
    ({"detector.hue_range": "1, 2, 3"}, "expects 2 values"),
    ({"sensor.rays": "every"}, "expected one of"),
    ({"completion_threshold": 1.0}, "must lie in (0, 1)"),
])
def test_bad_settings_name_the_key(values, message):
    with pytest.raises(ConfigError, match="--set") as err:
        with_settings(AgentConfig(), values, "--set")
    assert message in str(err.value)


def test_assignments_need_an_equals_sign():
    assert parse_assignments(["a.b=1", "c = x"]) == {"a.b": "1", "c": "x"}
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_assignments(["target_room"])


def _write(tmp_path, text: str):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("[campaign\n", "not valid TOML"),
    ("[runs]\n", "unknown table or key 'runs'"),
    ("[campaign]\nagent = ['baseline']\n", "[campaign] has no key 'agent'"),
    ("[campaign]\nseeds = 0\n", "seeds must be an integer from 1 to 10000"),
    ("[campaign]\nagents = []\n", "agents must be a non-empty list"),
    ("[agent.planner]\npush_turn = 3\n", "no setting 'planner.push_turn'"),
])
def test_a_bad_experiment_file_is_named(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        read_experiment(path, AgentConfig)
    assert str(path) in str(err.value) and message in str(err.value)


def test_experiment_cli_refuses_a_bad_file_before_any_work(tmp_path, capsys):
    path = _write(tmp_path, "[agent]\ntarget_room = 5\n")
    assert main(["experiment", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "exp.toml: [agent]: target_room = 5.0 must lie in [0, 1]" in err
    assert not (tmp_path / "o").exists()
    assert main(["experiment", "--scenes", "C1"]) == 2
    assert "--out DIR is required" in capsys.readouterr().err


def test_the_resolved_tree_is_json_and_names_the_shipped_model_by_file():
    tree = resolved(AgentConfig())
    assert tree["completion_model"] == "shipped:f_free_scenes.onnx"
    assert tree["planner"]["motion"]["max_samples"] == AgentConfig().planner.motion.max_samples
    json.dumps(tree, allow_nan=False)


def test_an_experiment_file_runs_and_its_settings_reach_the_record(tmp_path, capsys):
    out = tmp_path / "runs"
    path = _write(tmp_path, f"""
[campaign]
agents = ["baseline"]
scenes = ["C1"]
seeds = 1
workers = 1
out = "{out.as_posix()}"

[agent]
target_room = 0.6
""")
    assert main(["experiment", "--config", str(path)]) == 0
    record = json.loads((out / "baseline" / "C1" / "seed0" / "episode.json").read_text())
    assert record["target_room"] == 0.6 and record["config"]["target_room"] == 0.6
    assert record["config"]["planner"]["push_turn_deg"] == 45.0
    capsys.readouterr()
    # the command line overrides the file, and another setting is not reused
    assert main(["experiment", "--config", str(path), "--set",
                 "planner.push_turn_deg=30"]) == 0
    assert "0 episodes already done, 1 to run" in capsys.readouterr().out
    record = json.loads((out / "baseline" / "C1" / "seed0" / "episode.json").read_text())
    assert record["config"]["planner"]["push_turn_deg"] == 30.0


def test_each_setting_option_is_its_set_key_and_overrides_the_file():
    from cluttersearch.cli import build_parser
    from cluttersearch.cli.episode import _agent_config
    from cluttersearch.cli.parser import SHORTCUTS
    from cluttersearch.config import settings

    keys = {s.key: s for s in settings(AgentConfig)}
    assert all(cut.key in keys for cut in SHORTCUTS)
    parse = build_parser().parse_args
    for command in (["run", "--scene", "A", "--out", "o"], ["experiment"], ["paper"],
                    ["benchmark", "--out", "o"], ["demo"]):
        assert _agent_config(parse(command)) == AgentConfig()  # none given: the defaults
        args = parse([*command, "--completion-threshold", "0.6", "--rays", "per-voxel",
                      "--sensed-prisms"])
        config = _agent_config(args, {"completion_threshold": 0.9, "segmenter": "oracle"},
                               "exp.toml: [agent]")
        assert config.completion_threshold == 0.6 and config.sensor.rays == "per-voxel"
        assert config.planner.sensed_prisms and config.segmenter == "oracle"
        args = parse([*command, "--completion-threshold", "0.6", "--set",
                      "completion_threshold=0.7"])
        assert _agent_config(args).completion_threshold == 0.7  # --set last


def test_a_renamed_setting_is_refused_with_its_new_name():
    with pytest.raises(ConfigError, match="no setting 'resolution' .did you mean voxel_size"):
        with_settings(AgentConfig(), {"resolution": "0.02"}, "--set")


@pytest.mark.parametrize("key, value", [("planner.push_samples", "1000000"),
                                        ("planner.motion.max_samples", "999999999"),
                                        ("planner.selection_rounds", "0"),
                                        ("voxel_size", "0.001")])
def test_counts_and_the_voxel_size_are_bounded_so_no_setting_runs_without_end(key, value):
    with pytest.raises(ConfigError, match=f"{key} = .* must lie in"):
        with_settings(AgentConfig(), {key: value}, "--set")
