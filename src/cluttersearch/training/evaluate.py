"""Completion quality: the paper's Chamfer distance (eq. 1, on voxel centres, metres) and IoU,
per method and object, with two learning-free baselines (the visible voxels alone, and the
convex prism used for grasps) and paired t-tests between methods. Also, per true voxel, the
voxels a method adds outside the true object (overfill) and the true voxels it leaves out
(missed), whose medians say how a completion will crowd or thin the agent's belief."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..completion.grid import ObjectGrid


def voxel_centres(grid: np.ndarray, pitch: float) -> np.ndarray:
    """(n, n, n) bool -> (M, 3) centres in metres (grid frame)."""
    return (np.argwhere(grid) + 0.5) * pitch


def chamfer(a: np.ndarray, b: np.ndarray, pitch: float) -> float:
    """Paper eq. 1 between two voxel grids (squared distances, metres^2); inf if one is empty."""
    pa, pb = voxel_centres(a, pitch), voxel_centres(b, pitch)
    if len(pa) == 0 or len(pb) == 0:
        return float("inf")
    da, _ = cKDTree(pb).query(pa)
    db, _ = cKDTree(pa).query(pb)
    return float(np.mean(da**2) + np.mean(db**2))


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def prism_completion(partial: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The convex prism of the partial voxels (2-D hull of their down-projection in grid x-y,
    extruded between their lowest and highest layer), minus known free space."""
    from scipy.spatial import ConvexHull, Delaunay, QhullError

    idx = np.argwhere(partial)
    if len(idx) == 0:
        return partial.copy()
    n = partial.shape[0]
    out = np.zeros_like(partial)
    zlo, zhi = idx[:, 2].min(), idx[:, 2].max()
    xy = idx[:, :2].astype(np.float64)
    try:
        hull = Delaunay(xy[ConvexHull(xy).vertices])
        gx, gy = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        inside = hull.find_simplex(np.column_stack([gx.ravel(), gy.ravel()])) >= 0
        out[inside.reshape(n, n), zlo:zhi + 1] = True
    except QhullError:
        out[idx[:, 0], idx[:, 1], zlo:zhi + 1] = True
    return (out | partial) & ~free


def paired_t(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Paired t-test of a against b (t, two-sided p)."""
    from scipy.stats import ttest_rel

    result = ttest_rel(a, b)
    return float(result.statistic), float(result.pvalue)


__all__ = ["ObjectGrid", "chamfer", "iou", "paired_t", "prism_completion", "voxel_centres"]


METHODS_BASELINE = ("visible", "prism")


def _column(rows: list[dict], method: str, score: str) -> list[float]:
    """One score of one method over the evaluation rows."""
    return [r[f"{method}_{score}"] for r in rows]


def evaluate_sets(models: dict[str, str], sets: dict[str, str],
                  threshold: float | None = None, constraints: bool = False) -> dict:
    """models: method name -> model.onnx path; sets: set name -> dataset path (make-data);
    threshold: on the network output (default `infer.THRESHOLD`, 0.85: more likely occupied
    than not); constraints: score the networks' outputs after the agent's constraints
    (observed voxels kept, nothing in the free input), else the raw output as the paper does.
    Returns per-example rows, per-method summaries, per-object means, t-tests."""
    from ..completion.infer import THRESHOLD, OnnxCompleter, enforce_constraints
    from .data import load_dataset

    threshold = THRESHOLD if threshold is None else threshold

    completers = {name: OnnxCompleter(path) for name, path in models.items()}
    rows = []
    for set_name, path in sets.items():
        data = load_dataset(path)
        partial, free, gt = data["partial"], data["free"], data["gt"]
        outputs = {"visible": partial, "prism": np.array([prism_completion(p, f)
                                                          for p, f in zip(partial, free,
                                                                          strict=True)])}
        for name, completer in completers.items():
            chunks = [completer.probabilities(partial[k:k + 16], free[k:k + 16]) >= threshold
                      for k in range(0, len(partial), 16)]
            outputs[name] = np.concatenate(chunks)
            if constraints:
                outputs[name] = enforce_constraints(outputs[name], partial, free)
        for k, record in enumerate(data["meta"]["examples"]):
            row = {"set": set_name, "object": record["object"], "index": k}
            for name, grids in outputs.items():
                row[f"{name}_chamfer"] = chamfer(grids[k], gt[k], record["pitch"])
                row[f"{name}_iou"] = iou(grids[k], gt[k])
                true = max(int(gt[k].sum()), 1)
                row[f"{name}_overfill"] = float((grids[k] & ~gt[k]).sum()) / true
                row[f"{name}_missed"] = float((gt[k] & ~grids[k]).sum()) / true
            rows.append(row)
    methods = list(METHODS_BASELINE) + list(models)
    summary = {}
    for set_name in sets:
        sel = [r for r in rows if r["set"] == set_name]
        summary[set_name] = {m: {"chamfer_mean": float(np.mean(_column(sel, m, "chamfer"))),
                                 "chamfer_median": float(np.median(_column(sel, m, "chamfer"))),
                                 "iou_mean": float(np.mean(_column(sel, m, "iou"))),
                                 "overfill_median": float(np.median(_column(sel, m, "overfill"))),
                                 "missed_median": float(np.median(_column(sel, m, "missed")))}
                             for m in methods}
    pairs = [(a, b) for a, b in (("a", "b"), ("b", "c"), ("c", "d"), ("b", "d"), ("b", "e"),
                                 ("d", "e"), ("c", "f"), ("e", "g"), ("f", "g"))
             if a in models and b in models]
    pairs += [(m, base) for m in ("c", "d", "e", "f", "g") for base in METHODS_BASELINE
              if m in models]

    def t_tests(selected: list[dict]) -> dict:
        out = {}
        for a, b in pairs:
            x = np.array([r[f"{a}_chamfer"] for r in selected])
            y = np.array([r[f"{b}_chamfer"] for r in selected])
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() < 2:
                continue
            t, p = paired_t(x[ok], y[ok])
            out[f"{a} vs {b}"] = {"t": t, "p": p, "n": int(ok.sum()),
                                  "mean_difference": float(np.mean(x[ok] - y[ok]))}
        return out

    tests = t_tests(rows)
    tests_per_set = {name: t_tests([r for r in rows if r["set"] == name]) for name in sets}
    objects = {}
    for obj in sorted({r["object"] for r in rows}):
        sel = [r for r in rows if r["object"] == obj]
        objects[obj] = {m: float(np.mean([r[f"{m}_chamfer"] for r in sel])) for m in methods}
    return {"rows": rows, "summary": summary, "t_tests": tests,
            "t_tests_per_set": tests_per_set, "objects": objects,
            "methods": methods, "threshold": threshold, "constraints": constraints}


def box_plot(result: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = result["methods"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    data = [[r[f"{m}_chamfer"] for r in result["rows"] if np.isfinite(r[f"{m}_chamfer"])]
            for m in methods]
    ax.boxplot(data, tick_labels=methods, showfliers=False)
    ax.set_yscale("log")
    ax.set_ylabel("Chamfer distance (m^2, eq. 1)")
    ax.set_title("shape completion on the quadrant-occluded benchmark (threshold "
                 f"{result.get('threshold', 0.5):.2f})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
