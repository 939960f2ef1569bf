"""Records read back are validated: an invalid one is reported, moved aside and run again,
never counted; compare on a bad file is a one-line error; JSON never holds NaN."""

from __future__ import annotations

import json

import pytest

from cluttersearch.agent import AgentConfig, check_agent_name, describe
from cluttersearch.cli import main
from cluttersearch.experiments import campaign
from cluttersearch.experiments.compare import CompareError, load_episodes
from cluttersearch.experiments.records import (
    InvalidRecord,
    dumps,
    read_record,
    record_problems,
    set_aside,
)


def _valid(**changes):
    record = {"agent": "baseline", "scene": "C1", "seed": 0, "success": True, "actions": 2,
              "failure": None, "max_actions": 30, "wall_time_s": 3.0,
              "steps": [{"index": 1}, {"index": 2}]}
    record.update(changes)
    return record


def test_a_valid_record_has_no_problems():
    assert record_problems(_valid()) == []
    assert record_problems(_valid(success=False, failure="move limit reached")) == []


@pytest.mark.parametrize("changes, problem", [
    ({"success": "false"}, "success: expected true or false"),
    ({"actions": -1}, "actions: expected a whole number"),
    ({"actions": float("nan")}, "actions: expected a whole number"),
    ({"actions": 2.5}, "actions: expected a whole number"),
    ({"actions": 40}, "more than max_actions"),
    ({"actions": 5}, "5 but 2 steps listed"),
    ({"seed": -2}, "seed: expected a whole number >= 0"),
    ({"seed": True}, "seed: expected a whole number >= 0"),
    ({"agent": None}, "agent: expected a string"),
    ({"success": False, "failure": None}, "a failed episode says why"),
    ({"failure": "x"}, "a success has none"),
    ({"wall_time_s": -1}, "wall_time_s: expected seconds"),
    ({"steps": "none"}, "steps: expected a list"),
])
def test_each_invalid_field_is_named(changes, problem):
    assert any(problem in p for p in record_problems(_valid(**changes)))


def test_a_record_missing_a_key_or_null_is_invalid():
    record = _valid()
    del record["success"]
    assert record_problems(record) and record_problems(None)


def test_read_record_names_the_file(tmp_path):
    path = tmp_path / "episode.json"
    path.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(InvalidRecord, match="episode.json: not a readable JSON file"):
        read_record(path)
    path.write_text(json.dumps({"steps": []}))  # not finished yet: no wall_time_s
    assert read_record(path) is None
    path.write_text("null")
    with pytest.raises(InvalidRecord, match="expected a JSON object"):
        read_record(path)
    assert set_aside(path).name == "episode.json.invalid"
    path.write_text("null")
    assert set_aside(path).name == "episode.json.invalid.2"


def test_dumps_refuses_nan_and_names_the_key():
    with pytest.raises(ValueError, match="steps.0.reward"):
        dumps({"steps": [{"reward": float("nan")}]})
    assert json.loads(dumps({"a": [1.5, None]})) == {"a": [1.5, None]}


def _fake_run_job(job):
    record = {**_valid(), **job.expected, "agent": job.agent, "scene": job.scene_name,
              "seed": job.seed}
    job.out_dir.mkdir(parents=True, exist_ok=True)
    (job.out_dir / "episode.json").write_text(json.dumps(record))
    return record


@pytest.mark.parametrize("stored", ['{"success": "false"}', "null", '{"actions": NaN}',
                                    "\x00\x01 not json"])
def test_an_invalid_stored_record_is_moved_aside_run_again_and_not_counted(
        tmp_path, monkeypatch, stored):
    monkeypatch.setattr(campaign, "run_job", _fake_run_job)
    episode = tmp_path / "baseline" / "C1" / "seed0" / "episode.json"
    episode.parent.mkdir(parents=True)
    expected = describe(check_agent_name("baseline"), AgentConfig())
    if stored.startswith("{"):
        bad = {**_valid(), **expected, **json.loads(stored.replace("NaN", '"nan"'))}
        text = json.dumps(bad).replace('"nan"', "NaN")
    else:
        text = stored
    episode.write_text(text)
    said = []
    summary = campaign.run_campaign(["baseline"], ["C1"], [0], tmp_path, progress=said.append)
    assert any("invalid record, not counted" in line and "episode.json" in line
               for line in said)
    assert "0 episodes already done, 1 to run" in said
    assert (episode.parent / "episode.json.invalid").read_text() == text  # kept, moved aside
    assert summary["baseline"]["C1"]["n"] == 1 and summary["baseline"]["C1"]["successes"] == 1


def test_compare_on_a_bad_file_or_a_folder_is_a_one_line_error(tmp_path, capsys):
    folder = tmp_path / "a"
    (folder / "C1" / "seed0").mkdir(parents=True)
    (folder / "C1" / "seed0" / "episode.json").write_bytes(b"\x89PNG garbage")
    with pytest.raises(CompareError, match="not a readable JSON file"):
        load_episodes(folder)
    assert main(["compare", f"a={folder}", f"b={folder}"]) != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and len(err.splitlines()) == 1
    (folder / "C1" / "seed0" / "episode.json").unlink()
    (folder / "C1" / "seed0" / "episode.json").mkdir()  # a folder named episode.json
    with pytest.raises(CompareError, match="episode.json"):
        load_episodes(folder)
    with pytest.raises(CompareError, match="not a folder of episodes"):
        load_episodes(tmp_path / "missing")
