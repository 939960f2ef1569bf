"""The convex prism of an object's voxels and the grasps planned on it (paper section 4.5).

The prism is the 2-D convex hull of the object's down-projected voxel footprints, extruded
between the lowest and highest voxel. One grasp per hull edge: the fingers close along the
edge's normal, across the object, centred on the chord from the edge midpoint to the far side
of the hull; grasps are ranked by edge length (longest first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

GRASP_MARGIN = 0.02  # metres of opening beyond the object's width
FINGERTIP_BELOW_TOP = 0.05  # metres: fingertips this far below the prism's top
TIP_TO_TCP = 0.015  # metres from the fingertips up to the tool centre point


@dataclass(frozen=True)
class Prism:
    """hull_xy: (K, 2) counter-clockwise hull vertices, metres; zmin, zmax: metres."""

    hull_xy: np.ndarray
    zmin: float
    zmax: float

    @property
    def centroid_xy(self) -> np.ndarray:
        return self.hull_xy.mean(axis=0)

    def extent_along(self, direction: np.ndarray) -> tuple[float, float]:
        """(min, max) of hull_xy . direction for a (2,) unit direction."""
        s = self.hull_xy @ direction
        return float(s.min()), float(s.max())


@dataclass(frozen=True)
class Grasp:
    """position: (3,) TCP, metres, table frame; yaw: closing direction angle, radians;
    width: object width along the closing direction, metres; edge_length: metres."""

    position: np.ndarray
    yaw: float
    width: float
    edge_length: float


def object_prism(voxel_centres: np.ndarray, voxel_size: float) -> Prism:
    """voxel_centres: (M, 3) metres -> the prism around their voxel footprints."""
    half = voxel_size / 2
    xy = voxel_centres[:, :2]
    corners = np.vstack([xy + [sx * half, sy * half] for sx in (-1, 1) for sy in (-1, 1)])
    try:
        hull = ConvexHull(corners)
        hull_xy = corners[hull.vertices]
    except QhullError:
        lo, hi = corners.min(0), corners.max(0)
        hull_xy = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    z = voxel_centres[:, 2]
    return Prism(hull_xy, float(z.min() - half), float(z.max() + half))


def prism_grasps(prism: Prism, max_opening: float) -> list[Grasp]:
    """Top-down grasps, one per hull edge narrow enough for the gripper, longest edge first."""
    grasps = []
    k = len(prism.hull_xy)
    tip_z = max(prism.zmin + 0.01, prism.zmax - FINGERTIP_BELOW_TOP, 0.012)
    for i in range(k):
        a, b = prism.hull_xy[i], prism.hull_xy[(i + 1) % k]
        edge = b - a
        length = float(np.linalg.norm(edge))
        if length < 1e-4:
            continue
        normal = np.array([edge[1], -edge[0]]) / length  # outward for a CCW hull
        lo, hi = prism.extent_along(normal)
        width = hi - lo
        if width + GRASP_MARGIN > max_opening:
            continue
        midpoint = (a + b) / 2
        centre = midpoint - normal * (float(midpoint @ normal) - (lo + hi) / 2)
        yaw = float(np.arctan2(normal[1], normal[0]))
        grasps.append(Grasp(np.array([centre[0], centre[1], tip_z + TIP_TO_TCP]), yaw, width,
                            length))
    grasps.sort(key=lambda g: -g.edge_length)
    return grasps


BALL_GRASP_YAWS = 12  # hand yaws tried on a ball, evenly over 360 degrees (a yaw and its
# opposite close along the same line but turn the wrist differently, so IK may reach only one)
BALL_TIP_BELOW_CENTRE = 0.005  # metres: fingertips just below the ball's equator


def ball_grasps(centre: np.ndarray, radius: float, max_opening: float,
                yaws: int = BALL_GRASP_YAWS) -> list[Grasp]:
    """Top-down grasps of a ball of `radius` metres at `centre` (3,) metres, table frame:
    across its equator at its full width, one per hand yaw (evenly over [0, 2 pi)), none
    when the ball is wider than the gripper opens."""
    width = 2.0 * radius
    if width + GRASP_MARGIN > max_opening:
        return []
    tip_z = max(float(centre[2]) - BALL_TIP_BELOW_CENTRE, 0.012)
    position = np.array([centre[0], centre[1], tip_z + TIP_TO_TCP], dtype=np.float64)
    return [Grasp(position.copy(), float(2 * np.pi * k / yaws), width, width)
            for k in range(yaws)]
