"""overview.png: camera RGB, depth, the segmentation, and a top-down view of the belief
(occupied voxels coloured per object, the target highlighted, shadows in grey)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..mapping.belief import Belief  # noqa: E402
from ..mapping.shadows import Shadows  # noqa: E402
from ..types import Observation, Segmentation  # noqa: E402

TARGET_COLOUR = (0.78, 0.88, 0.3)  # the target in every top view


def label_colours(n: int) -> np.ndarray:
    """(n + 1, 3) float RGB, entry 0 black, a fixed palette for the rest."""
    rng = np.random.default_rng(7)
    colours = rng.uniform(0.25, 1.0, size=(n + 1, 3))
    colours[0] = 0.0
    return colours


def belief_top_view(belief: Belief, shadows: Shadows,
                    object_ids: dict[int, int] | None = None) -> np.ndarray:
    """(nx, ny, 3) float image (rows = x, columns = y): the top occupied voxel's object colour,
    grey where objects cast shadows, near-white elsewhere. object_ids: belief label -> the
    object's id across frames (Decision.object_ids); given, colours follow the ids, so an
    object keeps its colour from step to step (label_colours' palette does not depend on n)."""
    nx, ny, _ = belief.grid.shape
    image = np.ones((nx, ny, 3)) * 0.97
    shadow_cols = np.zeros((nx, ny), bool)
    keep = shadows.occluders > 0  # shadows cast by object segments (not table or robot)
    if np.any(keep):
        shadow_cols[shadows.voxels[keep, 0], shadows.voxels[keep, 1]] = True
    image[shadow_cols] = 0.6
    labels = belief.labels
    top = np.where(labels > 0, np.arange(labels.shape[2])[None, None, :], -1).argmax(axis=2)
    col_label = np.take_along_axis(labels, top[..., None], axis=2)[..., 0]
    has = col_label > 0
    if object_ids:
        lut = np.zeros(int(labels.max()) + 1 if labels.size else 1, np.int64)
        for label, oid in object_ids.items():
            if 0 < label < len(lut):
                lut[label] = oid
        ids = lut[col_label]
        colours = label_colours(int(ids.max()) if ids.size else 0)
        image[has] = colours[ids[has]]
    else:
        colours = label_colours(int(labels.max()) if labels.size else 0)
        image[has] = colours[col_label[has]]
    if belief.target_label:
        image[col_label == belief.target_label] = TARGET_COLOUR
    return image


def save_overview(path: str | Path, observation: Observation, segmentation: Segmentation,
                  belief: Belief, shadows: Shadows, title: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    axes[0, 0].imshow(observation.rgb)
    axes[0, 0].set_title("camera RGB")
    depth = np.where(observation.depth > 0, observation.depth, np.nan)
    im = axes[0, 1].imshow(depth, cmap="viridis")
    fig.colorbar(im, ax=axes[0, 1], label="depth (m), blank = no return")
    axes[0, 1].set_title("depth")
    colours = label_colours(int(segmentation.labels.max()))
    axes[1, 0].imshow(colours[segmentation.labels])
    target = f", target = segment {segmentation.target_label}" if segmentation.target_label \
        else ", target not seen"
    axes[1, 0].set_title(f"segmentation ({segmentation.source}{target})")
    g = belief.grid
    ext = [g.origin[1], g.upper[1], g.origin[0], g.upper[0]]
    axes[1, 1].imshow(belief_top_view(belief, shadows), origin="lower", extent=ext)
    axes[1, 1].invert_xaxis()  # +y to the left: seen from above, as `scene render`'s top view
    axes[1, 1].set_xlabel("y (m), +y to the left")
    axes[1, 1].set_ylabel("x (m, robot and camera at +x)")
    cast = int(np.count_nonzero(shadows.occluders > 0))
    axes[1, 1].set_title(f"belief top view: objects, object shadows grey ({cast} voxels)")
    for ax in axes.flat[:3]:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def save_scene_render(path: str | Path, camera_rgb: np.ndarray, top_rgb: np.ndarray,
                      title: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    axes[0].imshow(camera_rgb)
    axes[0].set_title("head camera")
    axes[1].imshow(top_rgb)
    axes[1].set_title("top view (robot at the top)")
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
