"""strip.png: an episode at a glance, one top view of the belief per decision (objects coloured
by their id across frames, each id written on its object, the target yellow-green, shadows
grey), titled with the action taken, the acted-on object's id and the reward, with the
acted-on object marked and a legend under the panels."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .overview import belief_top_view  # noqa: E402

LEGEND = ("numbers and colours: object ids (episode.json's object_id), the same in every "
          "panel; yellow-green: the target; grey: hidden space (shadows); +: the object acted "
          "on; seen from above as `scene render`'s top view (x up, +y to the left): the robot "
          "and the camera stand beyond the top edge")


@dataclass
class StripPanel:
    """One decision: top: (nx, ny, 3) float image (rows = x, columns = y); extent: the image's
    (y0, y1, x0, x1) metres; caption: the action; mark: (x, y) metres of the acted-on object,
    or None; ids: (x, y, object id) of each object, metres, written on it."""

    top: np.ndarray
    extent: tuple[float, float, float, float]
    caption: str
    mark: tuple[float, float] | None
    ids: list[tuple[float, float, int]] = field(default_factory=list)


def strip_panel(decision, index: int) -> StripPanel:
    """The panel of decision `index` (1-based) from an agent's Decision: labels shown by their
    object ids (Decision.object_ids), the caption with the primitive, the id and the reward."""
    belief, action = decision.belief, decision.action
    g = belief.grid
    object_ids = dict(getattr(decision, "object_ids", None) or {})
    mark = None
    ids = []
    for label, voxels in belief.object_voxels.items():
        if len(voxels):
            x, y = g.centers(voxels)[:, :2].mean(axis=0)
            ids.append((float(x), float(y), int(object_ids.get(label, label))))
    if action is None:
        caption = f"{index}: no action"
    else:
        target = " (target)" if action.object_label == belief.target_label else ""
        oid = object_ids.get(action.object_label, action.object_label)
        caption = f"{index}: {action.primitive} #{oid}{target}"
        caption += f"\nreward {action.reward.total:+.2f}"
        voxels = belief.object_voxels.get(action.object_label)
        if voxels is not None and len(voxels):
            x, y = g.centers(voxels)[:, :2].mean(axis=0)
            mark = (float(x), float(y))
    extent = (float(g.origin[1]), float(g.upper[1]), float(g.origin[0]), float(g.upper[0]))
    return StripPanel(belief_top_view(belief, decision.shadows, object_ids or None), extent,
                      caption, mark, ids)


def save_strip(path: str | Path, panels: list[StripPanel], title: str = "",
               columns: int = 6) -> Path:
    """Write the panels in rows of `columns`, the legend under them; returns the path."""
    if not panels:
        raise ValueError("an episode strip needs at least one decision")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = min(columns, len(panels))
    rows = int(np.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 3.1 * rows + 0.9), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, panel in zip(axes.flat, panels, strict=False):
        ax.imshow(panel.top, origin="lower", extent=panel.extent)
        ax.invert_xaxis()  # +y to the left: seen from above, as `scene render`'s top view
        for x, y, oid in panel.ids:
            ax.text(y, x, str(oid), fontsize=7, ha="center", va="center", color="black")
        if panel.mark is not None:
            ax.plot(panel.mark[1], panel.mark[0], "k+", markersize=14, markeredgewidth=2)
        ax.set_title(panel.caption, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.text(0.5, 0.01, textwrap.fill(LEGEND, 40 * cols), ha="center", va="bottom",
             fontsize=7)
    fig.tight_layout(rect=(0, 0.06 if rows == 1 else 0.03, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
