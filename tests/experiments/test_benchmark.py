"""Named random-scene benchmarks: the statistics (against textbook values and scipy), and a
tiny benchmark run end to end through the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cluttersearch.experiments import benchmark
from cluttersearch.experiments.benchmark import (
    BenchmarkSpec,
    mean_interval,
    paired_comparison,
    wilson_interval,
)


def test_wilson_interval_matches_the_textbook():
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0


def test_mean_interval_matches_scipy():
    from scipy import stats

    values = [2.0, 3.0, 5.0, 4.0, 7.0]
    mean, low, high = mean_interval(values)
    ref = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    assert mean == pytest.approx(4.2) and (low, high) == pytest.approx(ref)
    assert mean_interval([3.0]) == (3.0, None, None) and mean_interval([]) == (None,) * 3


def _records(actions_and_success):
    return {f"s{i}": {"actions": a, "success": ok} for i, (a, ok) in
            enumerate(actions_and_success)}


def test_paired_comparison_uses_only_the_scenes_both_succeeded_in():
    a = _records([(3, True), (5, True), (4, True), (9, False), (2, True)])
    b = _records([(2, True), (3, True), (2, True), (4, True), (2, False)])
    c = paired_comparison(a, b)
    assert c["both_succeeded"] == 3 and c["mean_difference"] == pytest.approx(5 / 3)
    assert c["only_first_succeeded"] == 1 and c["only_second_succeeded"] == 1
    assert c["p_success"] == pytest.approx(1.0)
    from scipy.stats import ttest_rel

    assert c["p_actions"] == pytest.approx(ttest_rel([3, 5, 4], [2, 3, 2]).pvalue)


def test_a_tiny_benchmark_runs_end_to_end(tmp_path, monkeypatch, capsys):
    from cluttersearch.cli import main

    monkeypatch.setitem(benchmark.BENCHMARKS, "tiny", BenchmarkSpec("tiny", (1000,), ()))
    out = tmp_path / "bench"
    assert main(["benchmark", "--name", "tiny", "--agents", "baseline", "--out", str(out)]) == 0
    assert (out / "scenes" / "sparse-1000.toml").exists()
    report = json.loads((out / "benchmark.json").read_text())
    assert report["complete"] and report["summary"]["baseline"]["all"]["n"] == 1
    assert "| baseline | 1 |" in (out / "benchmark.md").read_text()
    # read back, not rerun; an unknown benchmark is named
    assert main(["benchmark", "--name", "tiny", "--agents", "baseline", "--out", str(out),
                 "--report-only"]) == 0
    assert main(["benchmark", "--name", "nope", "--out", str(out)]) == 2
    assert "unknown benchmark 'nope'" in capsys.readouterr().err
