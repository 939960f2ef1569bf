"""Command-line values are checked before any work: a one-line error naming the argument and
exit status 2 (the world is never built)."""

from __future__ import annotations

import os

import pytest

from cluttersearch.cli import main

BAD = [
    (["run", "--scene", "A", "--seed", "-1", "--out", "{tmp}/o"], "--seed: must be at least 0"),
    (["run", "--scene", "A", "--seed", "x", "--out", "{tmp}/o"], "--seed: expected an integer"),
    (["experiment", "--seeds", "0", "--out", "{tmp}/o"], "--seeds: must be at least 1"),
    (["experiment", "--workers", "0", "--out", "{tmp}/o"], "--workers: must be at least 1"),
    (["paper", "--workers", "-3", "--out", "{tmp}/o"], "--workers: must be at least 1"),
    (["scene", "generate", "--count", "0", "--out", "{tmp}/o"], "--count: must be at least 1"),
    (["run", "--scene", "A", "--completion-threshold", "nan", "--out", "{tmp}/o"],
     "--completion-threshold: expected a finite number"),
    (["run", "--scene", "A", "--completion-threshold", "2", "--out", "{tmp}/o"],
     "--completion-threshold: must lie strictly between 0 and 1"),
    (["run", "--scene", "A", "--completion-threshold", "-1", "--out", "{tmp}/o"],
     "--completion-threshold: must lie strictly between 0 and 1"),
    (["robot", "reach", "--step", "0"], "--step: must lie between 0.005 and 0.5"),
    (["robot", "reach", "--step", "-0.1"], "--step: must lie between 0.005 and 0.5"),
    (["robot", "reach", "--step", "1e-9"], "--step: must lie between 0.005 and 0.5"),
    (["run", "--scene", "A", "--out", "{tmp}/file"], "is a file, not a folder"),
    (["experiment", "--out", "{tmp}/file/below"], "is a file, not a folder"),
    (["compare", "x", "--json", "{tmp}"], "is a folder, not a file"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=lambda v: " ".join(v) if isinstance(v, list)
                         else "")
def test_a_bad_value_is_refused_before_any_work(tmp_path, capsys, argv, message):
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(SystemExit) as exit_:
        main([a.format(tmp=tmp_path) for a in argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "error: argument" in err and message in err
    assert not (tmp_path / "o").exists()


def test_an_unwritable_output_folder_is_refused(tmp_path, capsys, monkeypatch):
    import cluttersearch.arguments as arguments

    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(arguments.os, "access",  # as a user without write permission there
                        lambda p, mode: False if str(p) == str(locked) else real_access(p, mode))
    with pytest.raises(SystemExit):
        main(["experiment", "--out", str(locked / "out")])
    assert f"cannot write in {locked}" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["experiment", "--out", str(locked)])


@pytest.mark.parametrize("argv", [["paper", "--report-only"],
                                  ["benchmark", "--name", "random-v1-quick", "--report-only"]])
def test_a_report_of_a_folder_without_episodes_is_a_one_line_error(tmp_path, capsys, argv):
    assert main([*argv, "--out", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "no" in err and "episodes to report" in err and err.count("\n") == 1
    assert not (tmp_path / "nothing").exists() or not any((tmp_path / "nothing").iterdir())


def test_make_data_refuses_nothing_to_make_and_a_dataset_beyond_memory(tmp_path, capsys):
    out = str(tmp_path / "d.npz")
    assert main(["completion", "make-data", "--out", out, "--objects", "none"]) == 2
    assert "nothing to synthesize" in capsys.readouterr().err
    assert main(["completion", "make-data", "--out", out, "--objects", "none",
                 "--catalogue", "1000000", "--side", "64"]) == 2
    assert "would take 786 GB" in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()


def test_segment_eval_on_a_bad_scene_file_is_a_one_line_error(capsys):
    assert main(["segment", "eval", "--scenes", "/dev/null"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: /dev/null: not a regular file") and err.count("\n") == 1
