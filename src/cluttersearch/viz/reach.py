"""reach.png: where each arm of a robot reaches the table, hand pointing down, per height."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..robot.reach import ReachMap  # noqa: E402


def save_reach_png(result: ReachMap, path: Path, title: str) -> Path:
    """One panel per height: a cell's colour says which arms reach it (none: black). Rows are
    x (robot at the top, +x), columns y, as the overview's top view."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n_arms = len(result.arms)
    palette = np.array([[0.05, 0.05, 0.05], [0.95, 0.55, 0.15], [0.2, 0.5, 0.9],
                        [0.3, 0.8, 0.3]])
    fig, axes = plt.subplots(1, len(result.heights), figsize=(4 * len(result.heights), 4.2))
    axes = np.atleast_1d(axes)
    dx = (result.xs[1] - result.xs[0]) / 2 if len(result.xs) > 1 else 0.025
    dy = (result.ys[1] - result.ys[0]) / 2 if len(result.ys) > 1 else 0.025
    extent = (result.ys[0] - dy, result.ys[-1] + dy, result.xs[0] - dx, result.xs[-1] + dx)
    for h, ax in enumerate(axes):
        code = np.zeros(result.reached.shape[2:], dtype=int)
        for a in range(n_arms):
            code |= result.reached[a, h].astype(int) << a
        colours = palette[np.minimum(code, len(palette) - 1)] if n_arms <= 2 else np.where(
            code[..., None] > 0, palette[3], palette[0])
        ax.imshow(colours[::-1], extent=extent, interpolation="nearest")
        share = float(np.mean(result.any_arm[h]))
        ax.set_title(f"{result.heights[h] * 100:.0f} cm above the table: {share:.0%}")
        ax.set_xlabel("y (m)")
        ax.set_ylabel("x (m), robot at +x")
    labels = ["none"] + ([f"{result.arms[0]} only", f"{result.arms[1]} only", "both"]
                         if n_arms == 2 else ["reached"])
    handles = [plt.Rectangle((0, 0), 1, 1, color=palette[i if n_arms == 2 else 3 * (i > 0)])
               for i in range(len(labels))]
    fig.legend(handles, labels, loc="lower center", ncol=len(labels))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
