"""`run --record`: a rerun recording that holds every entity at every step (read back with
rerun's own reader), `view --summary`, and the per-episode strip."""

from __future__ import annotations

import pytest
from PIL import Image

from cluttersearch.cli import main
from tests.conftest import SCENES


@pytest.fixture(scope="module")
def recorded_episode(tmp_path_factory):
    pytest.importorskip("rerun", reason="recordings need the [viz] extra (rerun-sdk)")
    out = tmp_path_factory.mktemp("recorded")
    assert main(["run", "--scene", str(SCENES / "C1.toml"), "--seed", "0", "--out", str(out),
                 "--overview", "--record", str(out / "episode.rrd")]) == 0
    return out


def test_the_recording_holds_every_entity_at_every_step(recorded_episode):
    import json

    from cluttersearch.viz.recording import ENTITIES, recording_steps

    record = json.loads((recorded_episode / "episode.json").read_text())
    decisions = record["actions"]  # the episode ended with a pick, so one decision per action
    assert record["success"] and decisions >= 2
    steps = recording_steps(recorded_episode / "episode.rrd")
    for entity in ENTITIES:
        assert steps.get(entity) == list(range(decisions)), entity


def test_view_summary_reads_a_recording_and_rejects_other_files(recorded_episode, capsys,
                                                                 tmp_path):
    assert main(["view", str(recorded_episode / "episode.rrd"), "--summary"]) == 0
    assert "world/belief/seen" in capsys.readouterr().out
    assert main(["view", str(tmp_path / "missing.rrd")]) == 1
    not_rrd = tmp_path / "episode.rrd"
    not_rrd.write_text("not a recording")
    assert main(["view", str(not_rrd), "--summary"]) == 1
    assert "not a readable rerun recording" in capsys.readouterr().err


def test_the_strip_has_one_panel_per_decision(recorded_episode, tmp_path):
    import numpy as np

    from cluttersearch.viz.strip import StripPanel, save_strip

    assert Image.open(recorded_episode / "strip.png").width > 0

    def panels(n):
        return [StripPanel(np.ones((80, 120, 3)) * 0.9, (-0.6, 0.6, -0.4, 0.4), f"{i}: push 1",
                           (0.0, 0.0)) for i in range(n)]

    one = Image.open(save_strip(tmp_path / "one.png", panels(1)))
    three = Image.open(save_strip(tmp_path / "three.png", panels(3)))
    twelve = Image.open(save_strip(tmp_path / "twelve.png", panels(12), columns=8))
    assert three.width > 2.5 * one.width and three.height == one.height
    assert twelve.height > 1.6 * one.height  # two rows of `columns` panels, one legend


def test_a_strip_needs_a_decision(tmp_path):
    from cluttersearch.viz.strip import save_strip

    with pytest.raises(ValueError, match="at least one decision"):
        save_strip(tmp_path / "strip.png", [])


def test_a_recording_cut_short_is_reported_as_truncated(recorded_episode, capsys, tmp_path):
    from cluttersearch.viz.recording import END_ENTITY, recording_steps, truncation

    whole = recorded_episode / "episode.rrd"
    assert truncation(recording_steps(whole)) is None
    assert END_ENTITY in recording_steps(whole)
    data = whole.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    code = main(["view", str(cut), "--summary"])
    err = capsys.readouterr().err
    assert code == 1
    assert "truncated" in err or "not a readable rerun recording" in err


def test_view_without_a_display_points_to_summary(recorded_episode, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(recorded_episode / "episode.rrd")]) == 1
    assert "--summary" in capsys.readouterr().err


def test_top_view_colours_follow_object_ids_not_labels():
    """The same object keeps its colour when its segment label changes between frames."""
    import numpy as np

    from cluttersearch.mapping.belief import Belief
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.mapping.shadows import Shadows
    from cluttersearch.viz.overview import belief_top_view

    grid = VoxelGrid.over_box([0, 0, 0], [0.1, 0.1, 0.05])
    empty = Shadows(np.zeros((0, 3), np.int64), np.zeros(0, np.int32))
    views = []
    for label, other in ((1, 2), (2, 1)):  # frame 2 swaps the two objects' labels
        belief = Belief(grid)
        belief.labels[1, 1, 0], belief.labels[8, 8, 0] = label, other
        views.append(belief_top_view(belief, empty, {label: 5, other: 9}))
    np.testing.assert_array_equal(views[0], views[1])
    assert not np.allclose(views[0][1, 1], views[0][8, 8])


def test_a_strip_panel_names_the_object_id_and_the_reward():
    """The caption and the numbers written on the objects are object ids, not labels."""
    from types import SimpleNamespace

    import numpy as np

    from cluttersearch.mapping.belief import Belief
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.mapping.shadows import Shadows
    from cluttersearch.types import RewardTerms
    from cluttersearch.viz.strip import strip_panel

    belief = Belief(VoxelGrid.over_box([0, 0, 0], [0.1, 0.1, 0.05]))
    belief.labels[2, 3, 0] = 4
    belief.object_voxels = {4: np.array([[2, 3, 0]])}
    action = SimpleNamespace(primitive="push", object_label=4,
                             reward=RewardTerms(0.0, 0.0, 0.0, 0, 1.25))
    decision = SimpleNamespace(belief=belief, action=action, object_ids={4: 17},
                               shadows=Shadows(np.zeros((0, 3), np.int64), np.zeros(0, np.int32)))
    panel = strip_panel(decision, 3)
    assert panel.caption == "3: push #17\nreward +1.25"
    assert [oid for _, _, oid in panel.ids] == [17]
    assert panel.mark == pytest.approx((0.025, 0.035))


def test_strip_top_views_have_plus_y_on_the_left_like_scene_render(tmp_path):
    """`scene render`'s top camera sees +x up and +y to the left (world/builder.py's xyaxes);
    the strip's belief top views are drawn the same way, not mirrored."""
    import numpy as np

    from cluttersearch.viz.strip import StripPanel, save_strip

    top = np.ones((40, 60, 3))  # rows = x, columns = y from y0 to y1
    top[:, 50:] = (1.0, 0.0, 0.0)  # a red band at large +y
    path = save_strip(tmp_path / "strip.png",
                      [StripPanel(top, (-0.6, 0.6, -0.4, 0.4), "1: push #1", None)])
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    red = (image[..., 0] > 200) & (image[..., 1] < 80) & (image[..., 2] < 80)
    columns = np.nonzero(red.any(axis=0))[0]
    assert len(columns) and columns.mean() < image.shape[1] / 2
