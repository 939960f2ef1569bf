"""`cluttersearch reproduce`: every part runs, the page holds every table, and a second run
reads everything back instead of running it again."""

from __future__ import annotations

import json

from cluttersearch.experiments import benchmark, reproduce
from cluttersearch.experiments.benchmark import BenchmarkSpec
from cluttersearch.experiments.reproduce import ReproducePlan, stage_timing

TINY = ReproducePlan(1, ("baseline",), ("C1",), "tiny", ("baseline",), 1, 0, ("A",), 1,
                     segmentation_scenes=("C1",))


def test_reproduce_writes_every_table_and_reads_back(tmp_path, monkeypatch, capsys):
    from cluttersearch.cli import main

    monkeypatch.setattr(reproduce, "plans", lambda: {"quick": TINY, "full": TINY})
    monkeypatch.setitem(benchmark.BENCHMARKS, "tiny", BenchmarkSpec("tiny", (1000,), ()))
    out, page = tmp_path / "rep", tmp_path / "docs" / "results.md"
    assert main(["reproduce", "--quick", "--out", str(out), "--results", str(page)]) == 0
    text = page.read_text()
    for heading in ("## The paper's experiment", "## Hypotheses 3-6", "## Random-scene benchmark",
                    "## Time per action, by stage", "## Segmentation",
                    "## Shape completion in the agent's own inputs", "This is the quick version"):
        assert heading in text, heading
    assert "| C1 |" in text and "| baseline | 1 |" in text and "convex prism" in text
    assert (page.parent / "results-quick-figure7.png").exists()
    assert (page.parent / "results-quick-benchmark.png").exists()
    first = {p: p.stat().st_mtime_ns for p in out.rglob("*.json")}
    capsys.readouterr()
    assert main(["reproduce", "--quick", "--out", str(out), "--results", str(page)]) == 0
    assert "0 to run" in capsys.readouterr().out
    assert all(p.stat().st_mtime_ns == t for p, t in first.items()
               if p.name in ("episode.json", "segmentation.json", "completion.json"))
    # a benchmark with fewer agents than the plan names: the page says which were left out
    wider = ReproducePlan(*(getattr(TINY, f) for f in ("paper_seeds", "paper_agents",
                                                       "paper_scenes", "benchmark")),
                          ("baseline", "memory"), 1, 0, ("A",), 1, segmentation_scenes=("C1",))
    monkeypatch.setattr(reproduce, "plans", lambda: {"quick": wider, "full": wider})
    assert main(["reproduce", "--quick", "--out", str(out), "--results", str(page),
                 "--benchmark-agents", "baseline"]) == 0
    text = page.read_text()
    assert "Not run here: memory" in text and "--benchmark-agents baseline" in text
    bench_section = text.split("## Random-scene benchmark")[1].split("## Time per action")[0]
    assert "| baseline |" in bench_section and "| memory |" not in bench_section


def test_stage_timing_adds_the_records_stages_into_the_papers(tmp_path):
    folder = tmp_path / "baseline" / "A" / "seed0"
    folder.mkdir(parents=True)
    steps = [{"timing_s": {"observe": 0.1, "segment": 0.5, "map": 0.2, "track": 0.0,
                           "shadows": 0.1, "plan": 0.9, "execute": 2.0}},
             {"timing_s": {"observe": 0.3, "segment": 0.7, "map": 0.2, "track": 0.2,
                           "shadows": 0.1, "plan": 0.3, "execute": 1.0}}]
    (folder / "episode.json").write_text(json.dumps({"steps": steps}))
    timing = stage_timing(tmp_path, ["baseline", "full"])
    assert list(timing) == ["baseline"]  # no episodes, no row
    row = timing["baseline"]
    assert row["steps"] == 2 and abs(row["preprocessing"] - 0.5) < 1e-9
    assert abs(row["action selection"] - 0.7) < 1e-9 and row["shape completion"] == 0.0


def test_an_evaluation_made_with_another_ray_mode_is_made_again(tmp_path):
    path = tmp_path / "completion.json"
    made = []

    def make():
        made.append(1)
        return {"score": len(made), "rays": "per-point"}

    path.write_text(json.dumps({"score": 0, "rays": "per-voxel"}))  # an older default's
    assert reproduce._cached(path, make, {"rays": "per-point"})["score"] == 1
    assert reproduce._cached(path, make, {"rays": "per-point"})["score"] == 1  # read back
    assert json.loads(path.read_text())["rays"] == "per-point" and made == [1]
