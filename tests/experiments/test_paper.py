"""The paper's experiment report: table 1, hypotheses 3-6 with the paper's sign, figure 7."""

from __future__ import annotations

import json

from cluttersearch.cli import main
from cluttersearch.experiments.paper import HYPOTHESES, write_paper_report


def store(root, agent, scene, seed, actions, success=True):
    path = root / agent / scene / f"seed{seed}" / "episode.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"agent": agent, "scene": scene, "seed": seed,
                                "success": success, "actions": actions,
                                "failure": None if success else "target left the workspace",
                                "wall_time_s": 1.0}))


def campaign(root):
    """Memory needs fewer actions than the baseline in A; full needs more in D1."""
    for seed in range(4):
        store(root, "baseline", "A", seed, 5 + seed % 2)
        store(root, "memory", "A", seed, 2 + seed % 2)
        store(root, "baseline", "D1", seed, 4 + seed % 2)
        store(root, "full", "D1", seed, 8 + seed % 2, success=seed != 3)


def test_the_report_tests_each_hypothesis_with_the_papers_sign(tmp_path):
    campaign(tmp_path)
    report = write_paper_report(tmp_path, agents=("baseline", "memory", "full"),
                                scenes=("A", "D1"), seeds=range(4))
    by_name = {h["name"]: h for h in report["hypotheses"]}
    assert [h.name for h in HYPOTHESES] == ["H3", "H4", "H5", "H6"]
    h3 = by_name["H3"]
    assert h3["t"] > 0 and h3["p"] < 0.05 and h3["holds"]  # fewer actions: t > 0
    assert h3["agent_mean"] == 2.5 and h3["baseline_mean"] == 5.5
    h6 = by_name["H6"]  # only D1 present: full 8, 9, 8 against 4, 5, 4, 5
    assert h6["t"] < 0 and not h6["holds"] and h6["agent_successes"] == (3, 4)
    assert by_name["H4"]["t"] is None  # no completion episodes
    text = (tmp_path / "hypotheses.md").read_text()
    assert "H3 holds here in A" in text and "H6 does not hold here in D1+D2+D3" in text
    assert "H4 cannot be tested" in text
    table = (tmp_path / "table1.md").read_text()
    assert "| A | 4/4, 5.50 ± 0.29 | 4/4, 2.50 ± 0.29 | not run | 3.30 ± 0.21 (1.00) |" in table
    assert (tmp_path / "figure7.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "table1.json").read_text())["table"]["full"]["D1"][
        "successes"] == 3


def test_the_command_rewrites_the_report_from_finished_episodes(tmp_path, capsys):
    campaign(tmp_path)
    assert main(["paper", "--report-only", "--out", str(tmp_path), "--seeds", "4",
                 "--agents", "baseline", "memory", "full", "--scenes", "A", "D1"]) == 0
    out = capsys.readouterr().out
    assert "H3 holds here in A" in out and "wrote" in out
    assert main(["paper", "--report-only", "--out", str(tmp_path), "--agents", "oracle"]) == 2


def test_the_verdict_says_when_an_agent_is_significantly_worse():
    from cluttersearch.experiments.paper import verdict

    result = {"name": "H6", "scenes": ["D1", "D2"], "agent": "full", "agent_mean": 8.4,
              "baseline_mean": 6.2, "agent_successes": (27, 30),
              "baseline_successes": (29, 30), "paper_t": 2.6, "paper_p": 0.012,
              "holds": False}
    worse = verdict({**result, "t": -2.04, "p": 0.048})
    assert "significantly more actions" in worse and "p = 0.048" in worse
    assert "as many or more" in verdict({**result, "t": -1.0, "p": 0.32})
    assert "not supported" in verdict({**result, "t": 1.0, "p": 0.32, "agent_mean": 5.0})
    assert "holds here" in verdict({**result, "t": 3.0, "p": 0.004, "holds": True})
