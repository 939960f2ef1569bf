"""strip.png: an episode at a glance, one small top view of the belief per decision (objects in
their colours, the target yellow-green, shadows grey), titled with the action taken and with
the acted-on object's prism centroid marked."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .overview import belief_top_view  # noqa: E402


@dataclass
class StripPanel:
    """One decision: top: (nx, ny, 3) float image (rows = x, columns = y); extent: the image's
    (y0, y1, x0, x1) metres; caption: the action; mark: (x, y) metres of the acted-on object,
    or None."""

    top: np.ndarray
    extent: tuple[float, float, float, float]
    caption: str
    mark: tuple[float, float] | None


def strip_panel(decision, index: int) -> StripPanel:
    """The panel of decision `index` (1-based) from an agent's Decision."""
    belief, action = decision.belief, decision.action
    g = belief.grid
    mark = None
    if action is None:
        caption = f"{index}: no action"
    else:
        target = " (target)" if action.object_label == belief.target_label else ""
        caption = f"{index}: {action.primitive} {action.object_label}{target}"
        voxels = belief.object_voxels.get(action.object_label)
        if voxels is not None and len(voxels):
            x, y = g.centers(voxels)[:, :2].mean(axis=0)
            mark = (float(x), float(y))
    extent = (float(g.origin[1]), float(g.upper[1]), float(g.origin[0]), float(g.upper[0]))
    return StripPanel(belief_top_view(belief, decision.shadows), extent, caption, mark)


def save_strip(path: str | Path, panels: list[StripPanel], title: str = "",
               columns: int = 8) -> Path:
    """Write the panels in rows of `columns`; returns the path."""
    if not panels:
        raise ValueError("an episode strip needs at least one decision")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = min(columns, len(panels))
    rows = int(np.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols, 2.1 * rows + 0.4), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, panel in zip(axes.flat, panels, strict=False):
        ax.imshow(panel.top, origin="lower", extent=panel.extent)
        if panel.mark is not None:
            ax.plot(panel.mark[1], panel.mark[0], "k+", markersize=9, markeredgewidth=1.5)
        ax.set_title(panel.caption, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
