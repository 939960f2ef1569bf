"""What makes a scene "arbitrary sparse clutter" (the C scenes), measured in its first frame.

`sparse_clutter_report` builds the scene in simulation, takes the first frame with the
simulator's own segmentation (so the measure does not depend on a segmenter) and reports:
- `objects`: how many objects besides the target, and `min_gap`: the smallest distance
  between two objects' footprints (the convex hulls of their collision shapes seen from
  above), metres;
- `shadows`: each object's shadow in voxels (unknown voxels above MIN_SHADOW_Z that it
  occludes, mapping.shadows), and `can_hide`: the objects whose shadow holds a ball of the
  target's size (the shadow mask eroded by a sphere of HIDE_RADIUS is not empty);
- `target_behind`: the object that hides the target (the occluder of most of the target's
  voxels, ray-cast toward the camera) and whether it casts the largest shadow.
`meets_sparse_clutter` checks the C scenes' promise: the target out of view, OBJECTS objects
with at least MIN_GAP between footprints, at least MIN_HIDERS of them able to hide the ball,
and the target behind one that does not cast the largest shadow.

`target_neighbours` measures the D scenes' promise, the target boxed in: the objects whose
collision shapes come within BOXED_WITHIN of the target's (D1-D3 have 2-4 for jitter seeds
0-1; a `scene generate --density dense` scene has 0-1, its ball behind the cluster, not in it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

OBJECTS = (8, 10)
MIN_GAP = 0.02  # metres between footprints: space between the objects
MIN_HIDERS = 3
HIDE_RADIUS = 0.04  # metres: a ball this size fits in the shadow (the target's is 0.0475)
MIN_SHADOW_Z = 0.05  # metres, as planning.selection
BOXED_WITHIN = 0.01  # metres: a neighbour this near boxes the target in
MIN_NEIGHBOURS = 2


@dataclass
class SparseClutterReport:
    objects: int
    min_gap: float
    shadows: dict[str, int]
    can_hide: list[str]
    target_behind: str | None
    target_behind_largest: bool
    target_pixels: int = 0  # pixels of the target in the first frame (a C scene shows none)

    def problems(self) -> list[str]:
        """What the scene misses of the C scenes' promise (empty: it keeps it)."""
        out = []
        if self.target_pixels:
            out.append(f"{self.target_pixels} pixels of the target are in view")
        if not OBJECTS[0] <= self.objects <= OBJECTS[1]:
            out.append(f"{self.objects} objects (wanted {OBJECTS[0]}-{OBJECTS[1]})")
        if self.min_gap < MIN_GAP:
            out.append(f"two footprints {self.min_gap * 100:.1f} cm apart (wanted at least "
                       f"{MIN_GAP * 100:.0f} cm)")
        if len(self.can_hide) < MIN_HIDERS:
            out.append(f"{len(self.can_hide)} objects could hide the ball ({self.can_hide}; "
                       f"wanted {MIN_HIDERS})")
        if self.target_behind is None:
            out.append("no object hides the target")
        elif self.target_behind_largest:
            out.append(f"the target hides behind {self.target_behind}, the largest shadow")
        return out


def _points_to_edges(points: np.ndarray, poly: np.ndarray) -> float:
    """Smallest distance from any of the (N, 2) points to any edge of the (K, 2) polygon."""
    u = poly
    v = np.roll(poly, -1, axis=0)
    e = v - u  # (K, 2)
    d = points[:, None, :] - u[None, :, :]  # (N, K, 2)
    t = np.clip((d * e[None]).sum(-1) / np.maximum((e * e).sum(-1), 1e-12)[None], 0.0, 1.0)
    closest = u[None] + t[..., None] * e[None]
    return float(np.sqrt(((points[:, None, :] - closest) ** 2).sum(-1)).min())


def _hull_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex polygons (K, 2), 0 when they overlap (vertex-to-edge,
    vectorised; tests/world keeps the loop it replaced as reference)."""
    from matplotlib.path import Path as PolyPath

    if PolyPath(a).contains_points(b).any() or PolyPath(b).contains_points(a).any():
        return 0.0
    return min(_points_to_edges(a, b), _points_to_edges(b, a))


def holds_ball(voxels: np.ndarray, ball: np.ndarray) -> bool:
    """Whether the (N, 3) int voxels hold the (2r+1)^3 bool `ball` somewhere (their mask,
    eroded by it, is not empty). Eroded in the voxels' bounding box padded by r + 1 (outside
    is empty either way), not in the whole grid: the same answer, about 40 times sooner."""
    if len(voxels) == 0:
        return False
    pad = ball.shape[0] // 2 + 1
    lo = voxels.min(axis=0) - pad
    mask = np.zeros(voxels.max(axis=0) - lo + pad + 1, bool)
    mask[tuple((voxels - lo).T)] = True
    return bool(ndimage.binary_erosion(mask, structure=ball).any())


def sparse_clutter_report(scene, seed: int = 0) -> SparseClutterReport:
    """The first-frame measures of `scene` under jitter seed `seed` (module docstring)."""
    from .sim import SimWorld

    with SimWorld(scene, np.random.default_rng(seed), depth_noise="none") as world:
        return world_report(world)


def world_report(world) -> SparseClutterReport:
    """`sparse_clutter_report` of a SimWorld as it stands (built with depth_noise="none"),
    from its next frame."""
    from ..mapping.belief import Belief, integrate
    from ..mapping.grid import VoxelGrid
    from ..mapping.raycast import first_occupied_toward
    from ..mapping.shadows import compute_shadows
    from ..perception.segmenters import OracleSegmenter

    scene = world.scene
    obs = world.observe()
    grid = VoxelGrid.over_box(scene.workspace.lower, scene.workspace.upper, 0.01)
    belief = integrate(Belief(grid), obs, OracleSegmenter().segment(obs))
    shadows = compute_shadows(belief, obs)
    names = {o.label: o.spec.name or f"object {o.label}" for o in world.objects}
    target = world.target_label
    target_pixels = int(np.count_nonzero(obs.ground_truth_labels == target))
    z = grid.centers(shadows.voxels)[:, 2] if len(shadows.voxels) else np.zeros(0)
    keep = z >= MIN_SHADOW_Z
    counts: dict[str, int] = {}
    can_hide = []
    radius = int(round(HIDE_RADIUS / grid.voxel_size))
    r = np.arange(-radius, radius + 1)
    ball = (r[:, None, None] ** 2 + r[None, :, None] ** 2 + r[None, None, :] ** 2
            <= radius ** 2)
    for label, name in names.items():
        if label == target:
            continue
        mine = shadows.voxels[keep & (shadows.occluders == label)]
        counts[name] = int(len(mine))
        if len(mine) == 0:
            continue
        if holds_ball(mine, ball):
            can_hide.append(name)
    points = world.target_points()
    occupied = ((belief.labels > 0) & (belief.labels != target)).astype(np.uint8)
    flat = first_occupied_toward(np.ascontiguousarray(points), obs.camera_position,
                                 occupied, grid.origin, grid.voxel_size, grid.shape)
    hiders = belief.labels.ravel()[flat[flat >= 0]]
    hiders = hiders[hiders > 0]
    behind = names[int(np.bincount(hiders).argmax())] if len(hiders) else None
    largest = max(counts, key=counts.get) if counts else None
    prints = [hull for obj, hull in world.footprints() if not obj.spec.is_target]
    gaps = [_hull_gap(a, b) for i, a in enumerate(prints) for b in prints[i + 1:]]
    return SparseClutterReport(len(prints), float(min(gaps)) if gaps else np.inf, counts,
                               can_hide, behind, behind is not None and behind == largest,
                               target_pixels)


def meets_sparse_clutter(scene, seed: int = 0) -> list[str]:
    """The problems of `sparse_clutter_report(scene, seed)` (empty: the scene qualifies)."""
    return sparse_clutter_report(scene, seed).problems()


def target_neighbours(world, within: float = BOXED_WITHIN) -> dict[str, float]:
    """{name: distance (metres)} of the objects of a SimWorld whose collision shapes come
    within `within` of the target's, as the world stands."""
    import mujoco

    m, d = world.model, world.data
    geoms = world.collision_geoms()
    names = {o.label: o.spec.name or f"object {o.label}" for o in world.objects}
    near: dict[str, float] = {}
    fromto = np.zeros(6)
    for label, ids in geoms.items():
        if label == world.target_label:
            continue
        for g in ids:
            for a in geoms[world.target_label]:
                dist = float(mujoco.mj_geomDistance(m, d, a, g, within, fromto))
                if dist < within and dist < near.get(names[label], np.inf):
                    near[names[label]] = dist
    return near
