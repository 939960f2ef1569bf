"""The reward nu = w . [information, dispersion, direction, collision] (paper eq. 2).

- information: shadow voxels the motion should reveal. A shadow voxel counts when, with the
  object moved by the candidate's motion, it would be in view (in front of every occupied voxel
  on its pixel), or, for voxels the moved object itself occludes, when its moved copy would be
  (the hidden voxels may belong to the object and move with it, paper section 4.5). Voxels
  already in front in the current z-buffer are not counted. Visibility is tested in a
  low-resolution z-buffer of the occupied voxels (ZBUFFER_SCALE of the camera image size).
  The buffer of the voxels that stay, and which shadow voxels it shows, are made once per
  object and step; a candidate draws only its moved object, and only the shadow voxels on the
  pixels it covers can change (a z-buffer of a union is the minimum of theirs:
  `_revealed_count`). `information_reference` is the direct form, kept for the tests.
- dispersion: sum of squared distances of the object centroids from their mean, metres^2,
  after the motion.
- direction: the object's displacement (metres) along the unit vector from the scene centroid
  to the push start (Push) or to the object's centroid (Slide, Pick).
- collision: Cartesian waypoints at which the hand (the gripper only, as the authors; the
  arm's clearance is a feasibility check) overlaps voxels of objects other than the
  manipulated one that the current frame confirms (remembered voxels are left out).
- sweep (this project's, not the paper's; weighted by PlannerConfig.sweep_weight): hidden
  voxels lower than SWEEP_HEIGHT in the table columns the candidate drags its object through
  or strokes the hand along (`mapping.sweep`), where a hidden target would be knocked
  (before 0.3.0 nothing kept a Slide from dragging through the shadow that hid the ball).
  The moved object's own shadow within OWN_DEPTH of where it stands is left out: that is
  mostly the object's own unseen back, which any motion of it sweeps. With
  SceneContext.sweep_completed the completed voxels count as hidden too (completion's guess
  of an object's back is still space no camera saw, where the ball may lie), the moved
  object's own within OWN_DEPTH left out as its shadow is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..mapping.layers import BeliefLayers, ObjectLayer
from ..mapping.raycast import splat_into, splat_zbuffer
from ..mapping.shadows import Shadows
from ..mapping.sweep import Footprint, dilate, footprint, swept_columns
from ..robot.collision import sets_hitting_voxels, spheres_hit_voxels
from ..types import Observation, RewardTerms
from .primitives import Candidate

WEIGHTS = (1.0 / 2000.0, 1.0, 3.0, -5.0)  # the paper's w
ZBUFFER_SCALE = 0.25
SWEEP_HEIGHT = 0.10  # metres above the table: a hidden ball (9.5 cm) lies below this
SWEEP_HAND_WIDTH = 0.02  # metres each side of the swept footprint and the hand's stroke
OWN_DEPTH = 0.05  # metres: the moved object's own shadow this close to it is its back


@dataclass
class SceneContext:
    """Precomputed arrays shared by every candidate of one planning step."""

    belief: BeliefLayers
    shadows: Shadows
    camera_from_world: np.ndarray
    K: np.ndarray  # scaled to the z-buffer
    width: int
    height: int
    occupied_centres: np.ndarray  # (N, 3)
    occupied_labels: np.ndarray  # (N,)
    shadow_centres: np.ndarray  # (S, 3)
    visible_now: np.ndarray  # (S,) bool
    centroids: dict[int, np.ndarray]
    hidden_low: np.ndarray | None = None  # (nx, ny) int64 shadow voxels below SWEEP_HEIGHT
    own_near: dict[int, np.ndarray] = field(default_factory=dict)  # label -> (nx, ny) int64
    footprints: dict[int, Footprint | None] = field(default_factory=dict)  # label -> columns
    occupied_camera: np.ndarray | None = None  # (N, 3) occupied_centres, camera frame
    shadow_pixels: tuple | None = None  # (inside (S,) bool, v, u (S_in,) int64, front (S_in,))
    static_zbuffers: dict[int, np.ndarray] = field(default_factory=dict)  # label -> (H, W)
    hidden_now: np.ndarray | None = None  # (S,) bool, ~visible_now
    shadow_fronts: np.ndarray | None = None  # (S,) shadow_pixels' front, 0 outside the image
    by_pixel: tuple | None = None  # (order (S_in,), start (H*W+1,)): shadow voxels per pixel
    per_label: dict[int, tuple] = field(default_factory=dict)  # see _label_terms
    sweep_completed: bool = False  # sweep counts completed voxels as hidden (PlannerConfig)
    completed_low: np.ndarray | None = None  # (C, 3) _low_completed, with sweep_completed
    occupied_completed: np.ndarray | None = None  # (N,) bool: which occupied_centres the
    # completer added (build_context; information_of_seen_part reads it)


def build_context(belief: BeliefLayers, shadows: Shadows, observation: Observation,
                  sweep_completed: bool = False) -> SceneContext:
    """The step's shared arrays; sweep_completed: `sweep` counts completed voxels as hidden
    (PlannerConfig.sweep_completed)."""
    grid = belief.grid
    occ = np.argwhere(belief.occupied)
    h, w = observation.depth.shape
    K = observation.K.copy()
    K[:2] *= ZBUFFER_SCALE
    width, height = max(1, int(w * ZBUFFER_SCALE)), max(1, int(h * ZBUFFER_SCALE))
    ctx = SceneContext(
        belief=belief, shadows=shadows,
        camera_from_world=np.linalg.inv(observation.world_from_camera), K=K, width=width,
        height=height, occupied_centres=grid.centers(occ),
        occupied_labels=belief.labels[occ[:, 0], occ[:, 1], occ[:, 2]],
        occupied_completed=belief.completed[occ[:, 0], occ[:, 1], occ[:, 2]],
        shadow_centres=grid.centers(shadows.voxels), visible_now=np.zeros(0, bool),
        centroids={k: belief.object_centroid(k) for k in belief.object_voxels},
        sweep_completed=sweep_completed)
    ctx.occupied_camera = _to_camera(ctx, ctx.occupied_centres)
    ctx.shadow_pixels = _pixels(ctx, ctx.shadow_centres)
    zbuf = _zbuffer(ctx, ctx.occupied_centres)
    ctx.visible_now = _visible(ctx, zbuf, ctx.shadow_centres)
    ctx.hidden_now = ~ctx.visible_now
    inside, _, _, front = ctx.shadow_pixels
    ctx.shadow_fronts = np.zeros(len(inside))
    ctx.shadow_fronts[inside] = front
    return ctx


def _to_camera(ctx: SceneContext, points: np.ndarray) -> np.ndarray:
    T = ctx.camera_from_world
    return np.ascontiguousarray(points @ T[:3, :3].T + T[:3, 3])


def _zbuffer(ctx: SceneContext, points: np.ndarray) -> np.ndarray:
    K = ctx.K
    return splat_zbuffer(_to_camera(ctx, points), K[0, 0], K[1, 1], K[0, 2], K[1, 2],
                         ctx.width, ctx.height, ctx.belief.grid.voxel_size / 2)


def _pixels(ctx: SceneContext, points: np.ndarray) -> tuple:
    """World points (N, 3) -> (inside (N,) bool: in front of the camera and in the z-buffer's
    image; v, u (N_in,) int64 pixel; front (N_in,) float64 metres: depth of the voxel's front)."""
    p = _to_camera(ctx, points)
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor(ctx.K[0, 0] * p[:, 0] / z + ctx.K[0, 2] + 0.5)
        v = np.floor(ctx.K[1, 1] * p[:, 1] / z + ctx.K[1, 2] + 0.5)
    inside = (z > 0) & (u >= 0) & (u < ctx.width) & (v >= 0) & (v < ctx.height)
    half = ctx.belief.grid.voxel_size / 2
    return (inside, v[inside].astype(np.int64), u[inside].astype(np.int64),
            z[inside] - half)


def _visible_at(zbuf: np.ndarray, pixels: tuple) -> np.ndarray:
    """(N,) bool: the points of `_pixels` in front of (or on) the z-buffer's surface."""
    inside, v, u, front = pixels
    out = np.zeros(len(inside), bool)
    out[inside] = front <= zbuf[v, u] + 1e-6
    return out


def _visible(ctx: SceneContext, zbuf: np.ndarray, points: np.ndarray) -> np.ndarray:
    return _visible_at(zbuf, _pixels(ctx, points))


def _apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


def _static_zbuffer(ctx: SceneContext, label: int) -> np.ndarray:
    """(H, W) z-buffer of the occupied voxels of every object but `label` (once per step)."""
    if label not in ctx.static_zbuffers:
        K = ctx.K
        z = np.full((ctx.height, ctx.width), np.inf)
        splat_into(z, np.ascontiguousarray(ctx.occupied_camera[ctx.occupied_labels != label]),
                   K[0, 0], K[1, 1], K[0, 2], K[1, 2], ctx.belief.grid.voxel_size / 2)
        ctx.static_zbuffers[label] = z
    return ctx.static_zbuffers[label]


def _shadows_by_pixel(ctx: SceneContext) -> tuple[np.ndarray, np.ndarray]:
    """(order, start): the shadow voxels (indices into shadow_centres) inside the image,
    grouped by pixel: those on pixel p are order[start[p]:start[p + 1]]."""
    if ctx.by_pixel is None:
        inside, v, u, _ = ctx.shadow_pixels
        index = np.flatnonzero(inside)
        pixel = v * ctx.width + u
        sort = np.argsort(pixel, kind="stable")
        start = np.searchsorted(pixel[sort], np.arange(ctx.width * ctx.height + 1))
        ctx.by_pixel = (index[sort], start.astype(np.int64))
    return ctx.by_pixel


def _label_terms(ctx: SceneContext, label: int) -> tuple:
    """Per object, once a step: (its occupied voxel centres (M, 3), the shadow voxels it
    occludes (K,) int64 and their centres (K, 3), the shadow voxels hidden now and shown once
    the object is gone (S,) bool, and their count)."""
    if label not in ctx.per_label:
        static = _static_zbuffer(ctx, label)
        shown = _visible_at(static, ctx.shadow_pixels) & ctx.hidden_now
        own = np.flatnonzero(ctx.shadows.occluders == label)
        ctx.per_label[label] = (ctx.occupied_centres[ctx.occupied_labels == label], own,
                                ctx.shadow_centres[own], shown, int(np.count_nonzero(shown)))
    return ctx.per_label[label]


@numba.njit(cache=True)
def _revealed_count(static, moved, order, start, shown, shown_count, fronts, hidden_now,
                    own, own_inside, own_v, own_u, own_front):
    """Shadow voxels revealed with the object moved: those `shown` without it, less those the
    moved object's z-buffer `moved` ((H, W), inf where it draws nothing) now covers, plus the
    object's own shadow voxels not counted so, whose moved copy (own_v, own_u pixel, own_front
    depth; own_inside: in the image) is in front of both buffers. The same count as
    information_reference (visibility: front <= buffer + 1e-6)."""
    height, width = moved.shape
    count = shown_count
    lost = np.zeros(shown.shape[0], np.bool_)
    for p in range(height * width):
        zm = moved[p // width, p % width]
        if zm == np.inf:
            continue
        for n in range(start[p], start[p + 1]):
            s = order[n]
            if shown[s] and fronts[s] > zm + 1e-6:
                lost[s] = True
                count -= 1
    m = 0
    for k in range(own.shape[0]):
        s = own[k]
        if not own_inside[k]:
            continue
        v, u = own_v[m], own_u[m]
        front = own_front[m]
        m += 1
        if not hidden_now[s] or (shown[s] and not lost[s]):
            continue
        if front <= min(static[v, u], moved[v, u]) + 1e-6:
            count += 1
    return count


def information(ctx: SceneContext, candidate: Candidate) -> int:
    """Shadow voxels the candidate's motion would reveal (module docstring)."""
    K = ctx.K
    moving, own, own_centres, shown, shown_count = _label_terms(ctx, candidate.label)
    order, start = _shadows_by_pixel(ctx)
    moved = np.full((ctx.height, ctx.width), np.inf)
    splat_into(moved, _to_camera(ctx, _apply(candidate.motion, moving)), K[0, 0], K[1, 1],
               K[0, 2], K[1, 2], ctx.belief.grid.voxel_size / 2)
    inside, v, u, front = _pixels(ctx, _apply(candidate.motion, own_centres))
    return int(_revealed_count(_static_zbuffer(ctx, candidate.label), moved, order, start,
                               shown, shown_count, ctx.shadow_fronts, ctx.hidden_now, own,
                               inside, v, u, front))


def information_reference(ctx: SceneContext, candidate: Candidate) -> int:
    """`information` drawn directly: every voxel into a fresh z-buffer for each candidate."""
    return _revealed_directly(ctx, candidate, ctx.occupied_labels == candidate.label)


def _revealed_directly(ctx: SceneContext, candidate: Candidate, moving: np.ndarray) -> int:
    """Shadow voxels revealed when the occupied voxels `moving` ((N,) bool over
    occupied_centres) follow the candidate's motion, drawn into a fresh z-buffer."""
    moved = np.vstack([ctx.occupied_centres[~moving],
                       _apply(candidate.motion, ctx.occupied_centres[moving])])
    zbuf = _zbuffer(ctx, moved)
    revealed = _visible(ctx, zbuf, ctx.shadow_centres) & ~ctx.visible_now
    own = ctx.shadows.occluders == candidate.label
    if np.any(own):
        moved_shadow = _visible(ctx, zbuf, _apply(candidate.motion, ctx.shadow_centres[own]))
        revealed[own] |= moved_shadow & ~ctx.visible_now[own]
    return int(np.count_nonzero(revealed))


def information_of_seen_part(ctx: SceneContext, candidate: Candidate) -> int:
    """`information` with only the object's sensed voxels moving and its completed ones left
    standing (still occluding): for a grasp of the sensed part of an object completion made
    too wide to grasp (PlannerConfig.seen_grasps), which doubts that completion. Drawn
    directly, as information_reference (such candidates are few)."""
    return _revealed_directly(ctx, candidate, (ctx.occupied_labels == candidate.label)
                              & ~ctx.occupied_completed)


def dispersion(ctx: SceneContext, candidate: Candidate) -> float:
    centres = []
    for label, c in ctx.centroids.items():
        centres.append(_apply(candidate.motion, c[None])[0] if label == candidate.label else c)
    if len(centres) < 2:
        return 0.0
    xy = np.array(centres)[:, :2]
    return float(np.sum((xy - xy.mean(0)) ** 2))


def direction(ctx: SceneContext, candidate: Candidate) -> float:
    if not ctx.centroids:
        return 0.0
    scene_centroid = np.mean([c[:2] for c in ctx.centroids.values()], axis=0)
    offset = candidate.direction_reference - scene_centroid
    norm = np.linalg.norm(offset)
    if norm < 1e-9:
        return 0.0
    c = ctx.centroids.get(candidate.label)
    if c is None:
        return 0.0
    displacement = _apply(candidate.motion, c[None])[0][:2] - c[:2]
    return float(displacement @ (offset / norm))


def obstacles_except(belief: ObjectLayer, label: int) -> np.ndarray:
    """(nx, ny, nz) uint8 voxels of every segment other than `label`."""
    return ((belief.labels > 0) & (belief.labels != label)).astype(np.uint8)


def count_colliding(sphere_sets: np.ndarray | list[np.ndarray], obstacles: np.ndarray,
                    belief: BeliefLayers) -> int:
    """Number of sphere sets ((W, S, 4), or W arrays (S, 4): one per waypoint) overlapping an
    obstacle voxel."""
    if len(sphere_sets) == 0:
        return 0
    g = belief.grid
    sets = np.ascontiguousarray(np.asarray(sphere_sets, dtype=np.float64))
    return int(sets_hitting_voxels(sets, obstacles, g.origin, g.voxel_size))


def count_colliding_reference(sphere_sets: list[np.ndarray], obstacles: np.ndarray,
                              belief: BeliefLayers) -> int:
    """`count_colliding` one waypoint at a time (the direct form, kept for the tests)."""
    g = belief.grid
    return sum(bool(np.any(spheres_hit_voxels(s, obstacles, g.origin, g.voxel_size)))
               for s in sphere_sets)


def _low_shadow(ctx: SceneContext) -> np.ndarray:
    """(S,) bool: the shadow voxels whose centre lies below SWEEP_HEIGHT."""
    return ctx.shadow_centres[:, 2] < SWEEP_HEIGHT


def _low_completed(ctx: SceneContext) -> np.ndarray:
    """(C, 3) int64: the completed voxels whose centre lies below SWEEP_HEIGHT (sensed ones
    excluded: a voxel both sensed and completed is seen)."""
    belief = ctx.belief
    voxels = np.argwhere(belief.completed & ~belief.sensed_occupied)
    return voxels[belief.grid.centers(voxels)[:, 2] < SWEEP_HEIGHT]  # as _low_shadow


def _column_counts(shape: tuple[int, ...], voxels: np.ndarray) -> np.ndarray:
    """(nx, ny) int64: how many of the (N, 3) voxels lie in each column."""
    return np.bincount(voxels[:, 0] * shape[1] + voxels[:, 1],
                       minlength=shape[0] * shape[1]).reshape(shape[:2])


def sweep(ctx: SceneContext, candidate: Candidate) -> int:
    """Hidden voxels the candidate drags its object or the hand through (module docstring)."""
    grid = ctx.belief.grid
    if ctx.hidden_low is None:
        ctx.hidden_low = _column_counts(grid.shape, ctx.shadows.voxels[_low_shadow(ctx)])
        if ctx.sweep_completed:
            ctx.completed_low = _low_completed(ctx)
            ctx.hidden_low += _column_counts(grid.shape, ctx.completed_low)
    if not ctx.hidden_low.any():
        return 0
    label = candidate.label
    if label not in ctx.own_near:  # per object, once a step: where it stands, its own shadow
        belief = ctx.belief
        voxels = belief.object_voxels.get(label, np.zeros((0, 3), np.int64))
        voxels = voxels[~belief.remembered[tuple(voxels.T)]] if len(voxels) else voxels
        own = ctx.shadows.voxels[_low_shadow(ctx) & (ctx.shadows.occluders == label)]
        if ctx.completed_low is not None:
            mine = ctx.completed_low[belief.labels[tuple(ctx.completed_low.T)] == label]
            own = np.concatenate([own, mine])
        near = dilate(footprint(grid, voxels), grid, OWN_DEPTH)
        ctx.own_near[label] = _column_counts(grid.shape, own) * near
        ctx.footprints[label] = Footprint.of(grid, voxels)
    swept = swept_columns(grid, candidate.primitive, candidate.parameters, candidate.motion,
                          ctx.footprints[label], SWEEP_HAND_WIDTH, from_step=1,
                          lifted_clear=True)
    return int(ctx.hidden_low[swept].sum() - ctx.own_near[label][swept].sum())


def combine(information_value: float, dispersion_value: float, direction_value: float,
            collision_value: float, weights=WEIGHTS, sweep_value: float = 0.0,
            sweep_weight: float = 0.0) -> RewardTerms:
    terms = np.array([information_value, dispersion_value, direction_value, collision_value])
    total = float(terms @ np.asarray(weights)) + sweep_weight * float(sweep_value)
    return RewardTerms(float(information_value), float(dispersion_value),
                       float(direction_value), float(collision_value), total,
                       float(sweep_value))
