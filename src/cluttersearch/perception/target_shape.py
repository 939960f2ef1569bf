"""Is a target-coloured segment the target? Its geometry must fit what the scene says the
target is, not its colour alone.

`TargetShape` is what the robot knows of the target (from the scene file's target: a ball of
known radius, or an object of known extents). `verify` takes the segments the colour
classifier ranks as target-coloured, back-projects each one's target-coloured pixels to world
points and accepts the first whose points fit the shape:
- a ball (`TargetShape.radius`): the points' spread is at most the diameter, a sphere of the
  known radius fits them (centre by least squares, radius fixed) with an RMS residual of at
  most `SphereCheck.max_rms`, the fit's centre lies beyond the points as seen from the camera,
  and, when the points cover enough of the ball to measure it (`min_span_for_radius`), a free
  sphere fit agrees on the radius within `radius_tolerance`;
- any other shape: the points' spread is at most the shape's diagonal (plus the tolerance).
A 4 cm ball, a box face, a cylinder's side or a segment that merges the ball with its
neighbour fail these; the result says why, so a reader can count detections refused.
The fitted ball also gives the target's grasp (`planning.prism.ball_grasps`): across its
equator at full width, not on the prism of its visible part.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..types import Observation, Segmentation
from .geometry import organized_points
from .target import ColorTargetDetector

SPHERE_LIKE = 0.12  # a shape whose vertex distances from its centre spread less than this share


@dataclass(frozen=True)
class TargetShape:
    """What the scene says the target is. radius: metres, when it is a ball (else None);
    extents: (3,) float64 metres, its bounding box's sides, largest first."""

    extents: tuple[float, float, float]
    radius: float | None = None

    @classmethod
    def from_vertices(cls, vertices: np.ndarray) -> TargetShape:
        """From the target shape's (N, 3) vertices in its own frame, metres: a ball when the
        vertices' distances from the box centre spread less than SPHERE_LIKE."""
        v = np.asarray(vertices, np.float64)
        lo, hi = v.min(0), v.max(0)
        extents = tuple(float(e) for e in sorted(hi - lo, reverse=True))
        d = np.linalg.norm(v - (lo + hi) / 2, axis=1)
        radius = float(np.median(d)) if (d.max() - d.min()) < SPHERE_LIKE * d.max() else None
        return cls(extents, radius)  # type: ignore[arg-type]


@dataclass(frozen=True)
class SphereCheck:
    """Tolerances of the ball test (chosen on development scenes: docs/target.md)."""

    min_points: int = 40  # target-coloured points a detection needs for the ball test
    max_rms: float = 0.004  # metres, residual of the fixed-radius fit
    radius_tolerance: float = 0.10  # share of the radius, for the free fit
    min_span_for_radius: float = 1.2  # the free fit counts when the points span this x radius
    spread_margin: float = 0.15  # share: the points' spread may exceed the diameter by this


@dataclass(frozen=True)
class SphereFit:
    """centre: (3,) metres, world frame; radius: metres (the free fit, or the known one when
    the points span too little to measure it); rms: metres (fixed-radius fit); span: metres,
    the points' largest extent; points: how many."""

    centre: np.ndarray
    radius: float
    rms: float
    span: float
    points: int

    def as_dict(self) -> dict:
        return {"centre": np.round(self.centre, 4).tolist(), "radius_m": round(self.radius, 4),
                "rms_m": round(self.rms, 5), "span_m": round(self.span, 4),
                "points": self.points}


def fit_sphere_free(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic least-squares sphere through (N, 3) points: (centre (3,), radius)."""
    A = np.column_stack([2 * points, np.ones(len(points))])
    b = np.sum(points ** 2, axis=1)
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = x[:3]
    return centre, float(np.sqrt(max(x[3] + centre @ centre, 0.0)))


def fit_sphere_fixed(points: np.ndarray, radius: float, camera: np.ndarray,
                     iterations: int = 20) -> tuple[np.ndarray, float]:
    """Centre (3,) of the sphere of known radius nearest (N, 3) points (Gauss-Newton on the
    distance residuals, started one radius beyond their mean as seen from `camera` (3,)), and
    the residuals' RMS, metres."""
    mean = points.mean(0)
    view = mean - camera
    centre = mean + radius * view / np.linalg.norm(view)
    for _ in range(iterations):
        diff = centre - points
        dist = np.linalg.norm(diff, axis=1)
        dist = np.where(dist > 1e-9, dist, 1e-9)
        residual = dist - radius
        J = diff / dist[:, None]
        step, *_ = np.linalg.lstsq(J, -residual, rcond=None)
        centre = centre + step
        if np.linalg.norm(step) < 1e-6:
            break
    rms = float(np.sqrt(np.mean((np.linalg.norm(centre - points, axis=1) - radius) ** 2)))
    return centre, rms


def _span(points: np.ndarray) -> float:
    """Largest extent of (N, 3) points along their principal axes, metres."""
    centred = points - points.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ vt.T
    return float(np.max(proj.max(0) - proj.min(0)))


def check_ball(points: np.ndarray, radius: float, camera: np.ndarray,
               check: SphereCheck = SphereCheck()) -> tuple[SphereFit | None, str]:
    """(the fit, "") when (N, 3) world points fit a ball of `radius` metres, else (the fit or
    None, why not)."""
    if len(points) < check.min_points:
        return None, f"{len(points)} points (fewer than {check.min_points})"
    span = _span(points)
    if span > 2 * radius * (1 + check.spread_margin):
        return None, f"spread {span:.3f} m (a ball of radius {radius:.3f} m spans at most " \
                     f"{2 * radius:.3f} m)"
    centre, rms = fit_sphere_fixed(points, radius, camera)
    measured = radius
    if span >= check.min_span_for_radius * radius:
        free_centre, measured = fit_sphere_free(points)
        if abs(measured - radius) > check.radius_tolerance * radius:
            return SphereFit(centre, measured, rms, span, len(points)), \
                f"radius {measured:.3f} m (the target's is {radius:.3f} m)"
    fit = SphereFit(centre, measured, rms, span, len(points))
    if rms > check.max_rms:
        return fit, f"not a ball: residual {rms * 1000:.1f} mm"
    if (centre - points.mean(0)) @ (points.mean(0) - camera) <= 0:
        return fit, "the fitted ball lies in front of its surface (a concave patch)"
    return fit, ""


@dataclass
class TargetDetection:
    """The outcome of target detection on one frame. label: the segment taken for the target
    (0: none); fit: its ball fit (a ball target only); refused: label -> why a
    target-coloured segment is not the target."""

    label: int = 0
    fit: SphereFit | None = None
    refused: dict[int, str] | None = None


def verify(observation: Observation, segmentation: Segmentation, shape: TargetShape | None,
           detector: ColorTargetDetector, check: SphereCheck = SphereCheck(),
           refuse: dict[int, str] | None = None,
           reject: Callable[[int, SphereFit | None], str] | None = None) -> TargetDetection:
    """The target among the target-coloured segments (module docstring). shape None: colour
    alone (the paper's classifier). refuse: label -> reason, segments known not to be the
    target; reject(label, fit): why a segment that passes the geometry test is still not the
    target ("" if it is), such as a place where every Pick already failed."""
    mask = detector.pixel_mask(observation.rgb)
    labels = segmentation.labels
    refused: dict[int, str] = {}
    points = None
    if shape is not None:
        points = (segmentation.points if segmentation.points is not None
                  else organized_points(observation))
    for k in detector.ranked(mask, labels):
        fit, why = None, (refuse or {}).get(k, "")
        if not why and shape is not None:
            pts = points[(labels == k) & mask]
            fit, why = _check_shape(pts[np.all(np.isfinite(pts), axis=1)], shape,
                                    observation.camera_position, check)
        if not why and reject is not None:
            why = reject(k, fit)
        if not why:
            return TargetDetection(k, fit, refused)
        refused[k] = why
    return TargetDetection(0, None, refused)


def _check_shape(pts: np.ndarray, shape: TargetShape, camera: np.ndarray, check: SphereCheck
                 ) -> tuple[SphereFit | None, str]:
    """(the ball fit or None, why the (N, 3) points do not fit `shape`, or "")."""
    if shape.radius is not None:
        fit, why = check_ball(pts, shape.radius, camera, check)
        return (fit if not why else None), why
    if len(pts) < check.min_points:
        return None, f"{len(pts)} points"
    span, diagonal = _span(pts), float(np.linalg.norm(shape.extents))
    if span > diagonal * (1 + check.spread_margin):
        return None, f"spread {span:.3f} m (the target's diagonal is {diagonal:.3f} m)"
    return None, ""
