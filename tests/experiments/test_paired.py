"""The pre-registered paired tests (experiments/paired.py) on hand-made records."""

from __future__ import annotations

import math

from cluttersearch.experiments.paired import paired, paired_markdown


def _records(actions: dict[tuple[str, int], int | None]) -> dict:
    """(scene, seed) -> actions, None for a failure."""
    return {k: {"success": a is not None, "actions": a if a is not None else 27, "steps": []}
            for k, a in actions.items()}


def test_pairs_count_discordant_successes_and_paired_differences():
    full = _records({("D1", 0): 5, ("D1", 1): 7, ("D1", 2): None, ("D1", 3): 4, ("A", 0): 3})
    base = _records({("D1", 0): 6, ("D1", 1): 9, ("D1", 2): 5, ("D1", 3): None})
    result = paired(full, base, ("D1",))
    assert (result.pairs, result.only_first, result.only_second, result.both) == (4, 1, 1, 2)
    assert math.isclose(result.mean_difference, -1.5) and 0 < result.t_p < 1
    assert result.mcnemar_p == 1.0
    same = paired(full, full, ("D1",))
    assert same.t_p == 1.0 and same.mean_difference == 0.0


def test_the_table_calls_a_scene_with_significantly_more_actions_a_miss():
    seeds = range(12)
    base = _records({("C1", s): 3 for s in seeds} | {("D1", s): 8 for s in seeds})
    full = _records({("C1", s): 5 + s % 2 for s in seeds}
                    | {("D1", s): 6 - s % 2 for s in seeds})
    text = paired_markdown({"baseline": base, "full": full}, ("C1", "D1"))
    rows = {line.split(" | ")[0].lstrip("| "): line for line in text.splitlines()
            if line.startswith("| 1.") or line.startswith("| 2.")}
    assert "**missed**: more actions" in rows["2. full vs baseline, C1"]
    assert "not worse" in rows["2. full vs baseline, D1"]
    assert "| met: fewer actions |" in rows["1. full vs baseline, D1-D1"]
    assert "Target Picks that lifted the target: baseline 0 of 0, full 0 of 0." in text
