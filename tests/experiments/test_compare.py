"""Comparing configurations: the paper's table statistics over the seeds they share."""

from __future__ import annotations

import json

import pytest
from scipy.stats import ttest_ind

from cluttersearch.cli import main
from cluttersearch.experiments.compare import CompareError, compare, markdown


def write_episodes(folder, scene, results):
    """results: per seed, actions (success) or None (failure)."""
    for seed, actions in enumerate(results):
        path = folder / scene / f"seed{seed}" / "episode.json"
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({
            "agent": "baseline", "scene": scene, "seed": seed, "success": actions is not None,
            "actions": actions or 9, "failure": None if actions else "target left the workspace",
            "wall_time_s": 1.0}))


def test_means_standard_errors_and_welch_t_against_the_reference(tmp_path):
    base, other = tmp_path / "base", tmp_path / "other"
    write_episodes(base, "A", [5, 6, 7, None])
    write_episodes(other, "A", [2, 3, 2, 3])
    write_episodes(other, "B", [2, 2])  # no baseline episodes for B: left out
    result = compare({"base": base, "other": other}, "base")
    assert result["scenes"] == ["A"] and result["seeds"] == [0, 1, 2, 3]
    b, o = result["table"]["base"]["A"], result["table"]["other"]["A"]
    assert (b["n"], b["successes"], b["mean_actions"]) == (4, 3, 6.0)
    assert b["stderr"] == pytest.approx(1.0 / 3 ** 0.5)  # sample sd 1 over sqrt(3)
    assert b["seeds"]["3"] == "F (target left the workspace)"
    expected = ttest_ind([2, 3, 2, 3], [5, 6, 7], equal_var=False)
    assert o["t"] == pytest.approx(expected.statistic) and o["p"] == pytest.approx(expected.pvalue)
    assert "t" not in b
    assert result["table"]["other"]["all"]["n"] == 4
    assert "| A | 3/4, 6.00 ± 0.58 | 4/4, 2.50 ± 0.29 (t = " in markdown(result)


def test_unfinished_and_missing_episodes_are_reported(tmp_path):
    with pytest.raises(CompareError, match="no finished episodes"):
        compare({"x": tmp_path / "nothing"}, "x")
    write_episodes(tmp_path / "a", "A", [2])
    with pytest.raises(CompareError, match="reference 'z'"):
        compare({"a": tmp_path / "a"}, "z")


def test_compare_command(tmp_path, capsys):
    write_episodes(tmp_path / "a", "A", [4, 5, 6])
    write_episodes(tmp_path / "b", "A", [2, 2, 3])
    out = tmp_path / "cmp.json"
    assert main(["compare", f"a={tmp_path / 'a'}", f"b={tmp_path / 'b'}", "--json",
                 str(out)]) == 0
    assert "Welch's t against a" in capsys.readouterr().out
    assert json.loads(out.read_text())["table"]["b"]["A"]["t"] < 0
    assert main(["compare", "no-equals-sign"]) == 2
