"""`scenecut`: class-agnostic RGB-D segmentation of unseen objects, in the spirit of SceneCut
(Pham et al. 2017) as the paper used it, built from scipy / scikit-image building blocks.

Pipeline, for one observation (no object models, no class labels):

1. Geometry. Every valid pixel (depth > 0) becomes a world point. The table plane is fitted by
   RANSAC (`fit_table_plane`: the lowest near-horizontal plane that holds at least 30 % of the
   best plane's inliers, so a box top never wins even when clutter covers most of the table).
   Foreground = valid pixels inside the workspace box, more than `table_tolerance` above the
   plane, and not on the robot (points inside the robot's collision spheres, from its own
   kinematic model at the observed joint state, grown by `robot_margin`). Small holes in the
   depth on smooth surfaces are bridged for connectivity (`fill_holes`); pixels without a
   return are never labelled, so they never become objects on their own.
2. Boundary map. For every pair of 4-neighbouring pixels, a boundary strength in [0, 1]: the
   largest of a depth discontinuity ((jump / (depth_jump + depth_jump_per_m * z))^2, clipped), a
   surface-normal change (angle / normal_edge_deg, clipped; normals from a `normal_window`-pixel
   smoothed neighbourhood) and a colour edge (colour_weight * distance in an opponent colour
   space / colour_edge, clipped). Pairs touching background count as 1.
3. Over-segmentation. Seeds are the 4-connected components of the foreground pixels whose
   boundary strength is below `seed_threshold`, eroded by `seed_erosion` pixels so that thin
   bridges through gaps in a boundary do not join two objects; a watershed of the boundary map
   from those seeds (scikit-image) grows them into fine regions that meet on boundary ridges.
4. Merge tree (UCM-like). Adjacent regions are merged greedily in order of their edge badness
   b = mean boundary strength along their shared border + fraction of that border that is a
   depth discontinuity + concavity (the LCCP criterion of Stein et al. 2014 on the regions'
   centroids x and mean normals n: clip(-(n_a - n_b) . (x_a - x_b) / |x_a - x_b| / 0.1, 0, 1)).
   Merges with b above `max_merge_badness` are never made, so the tree may be a forest.
5. Tree cut. Each tree node R (a candidate object) has the energy
       E(R) = N_R - Σ_e∈internal(R) (b_e - cut_badness) * L_e - objectness(R)
   where N_R is its pixel count, internal(R) the merges inside it with border lengths L_e, and
   objectness(R) = min_points_weight * max(0, min_points - N_R) + huge if R's 3-D extent
   exceeds max_object_extent. The cut maximising the summed energy is found by dynamic
   programming (best(R) = max(E(R), best(left) + best(right))). So a merge across a convex,
   smooth border (b below cut_badness: one object of several colours) is kept, and a merge
   across a depth jump or a concave crease (two touching objects, even of the same colour) is
   cut. A colour edge alone scores at most colour_weight (0.5) < cut_badness (0.55): colour
   shapes the over-segmentation, geometry decides the cut.
6. Segments with fewer than `min_points` pixels are dropped; the rest are labelled 1..K in
   raster order of their first pixel. RANSAC uses a fixed seed: the output is deterministic.

Parameters (SceneCutParams, defaults tuned with `cluttersearch segment eval` on the built-in
and random scenes):

- table_tolerance = 0.012 m: points closer to the table plane are table.
- depth_jump = 0.012 m, depth_jump_per_m = 0.012: the depth discontinuity threshold at range z
  is depth_jump + depth_jump_per_m * z (Kinect noise grows with range).
- normal_window = 9 px: the smoothing window of the normal estimate.
- normal_edge_deg = 50: a normal change this large is a full boundary.
- colour_edge = 60, colour_weight = 0.5: opponent-colour distance of a full colour edge, and the
  largest boundary strength a colour edge may have.
- seed_threshold = 0.3, seed_erosion = 2 px, min_seed_pixels = 12: the over-segmentation seeds.
- max_merge_badness = 2.0: merges worse than this are never made (the tree becomes a forest).
- cut_badness = 0.55: merges with lower badness are kept by the tree cut.
- min_points = 150 px, min_points_weight = 2.0: the smallest object, and the energy penalty per
  missing pixel below it (so fragments join their neighbours).
- max_object_extent = 0.40 m: no segment is larger in any direction.
- robot_margin = 0.015 m: growth of the robot's collision spheres.
- ransac_seed = 0: the fixed seed of the table fit.
- hole_fill_passes = 1, hole_fill_min_valid = 5: depth hole bridging (see fill_holes).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace

import numba
import numpy as np
from scipy import ndimage
from skimage.segmentation import watershed

from ..types import Observation, Segmentation
from .geometry import (
    estimate_normals,
    fit_table_plane,
    organized_points,
    points_in_spheres,
    spheres_near_box,
    valid_and_inside,
)


@dataclass(frozen=True)
class SceneCutParams:
    table_tolerance: float = 0.012  # metres above the plane still counted as table
    depth_jump: float = 0.012  # metres: a depth jump this large is a full boundary at 0 m
    depth_jump_per_m: float = 0.012  # ... growing by this much per metre of range
    normal_window: int = 9  # pixels
    normal_edge_deg: float = 50.0  # normal change that is a full boundary
    colour_edge: float = 60.0  # opponent-colour distance (0-255 units) that is a full edge
    colour_weight: float = 0.5  # below cut_badness: colour alone never cuts an object
    seed_threshold: float = 0.3
    seed_erosion: int = 2  # pixels eroded from the seed mask, cutting thin bridges
    min_seed_pixels: int = 12
    max_merge_badness: float = 2.0
    cut_badness: float = 0.55
    min_points: int = 150  # pixels; smaller segments are dropped
    min_points_weight: float = 2.0
    max_object_extent: float = 0.40  # metres: no single object is larger
    robot_margin: float = 0.015  # metres
    ransac_seed: int = 0
    hole_fill_passes: int = 1
    hole_fill_min_valid: int = 5  # of the 8 neighbours


@numba.njit(cache=True)
def neighbours_agree(depth, depth_jump, depth_jump_per_m):
    """(H, W) bool, at the pixels without a return (depth <= 0) only (False elsewhere):
    whether the valid depths of the 3x3 neighbourhood (edges reflected, as scipy.ndimage's
    filters) agree, their spread below depth_jump + depth_jump_per_m * their minimum; True
    where none is valid, as the filters' -inf - inf < inf. The same as
    `neighbours_agree_reference` (scipy's maximum and minimum filters over the whole
    image), computed only where a hole may be filled."""
    h, w = depth.shape
    out = np.zeros((h, w), np.bool_)
    for i in range(h):
        for j in range(w):
            if depth[i, j] > 0:
                continue
            high, low = -np.inf, np.inf
            for di in range(-1, 2):
                r = min(max(i + di, 0), h - 1)
                for dj in range(-1, 2):
                    c = min(max(j + dj, 0), w - 1)
                    z = depth[r, c]
                    if z > 0:
                        high = max(high, z)
                        low = min(low, z)
            out[i, j] = (high - low) < depth_jump + depth_jump_per_m * low
    return out


def neighbours_agree_reference(depth: np.ndarray, depth_jump: float, depth_jump_per_m: float
                               ) -> np.ndarray:
    """`neighbours_agree` with scipy's 3x3 maximum and minimum filters (the form before
    0.13.0, kept for the tests)."""
    valid = depth > 0
    high = ndimage.maximum_filter(np.where(valid, depth, -np.inf), 3)
    low = ndimage.minimum_filter(np.where(valid, depth, np.inf), 3)
    return ~valid & ((high - low) < depth_jump + depth_jump_per_m * low)


@numba.njit(cache=True)
def _label_boxes(labels, points, n):
    """((n + 1, 3), (n + 1, 3)) float64: the least and greatest coordinate of the (N, 3)
    points of each label 0..n ((N,) ints); inf and -inf for a label without points (the
    numpy form: np.minimum.at and np.maximum.at per axis)."""
    lo = np.full((n + 1, 3), np.inf)
    hi = np.full((n + 1, 3), -np.inf)
    for i in range(labels.shape[0]):
        k = labels[i]
        for a in range(3):
            lo[k, a] = min(lo[k, a], points[i, a])
            hi[k, a] = max(hi[k, a], points[i, a])
    return lo, hi


def _opponent(rgb: np.ndarray) -> np.ndarray:
    c = rgb.astype(np.float64)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    return np.stack([(r - g) / np.sqrt(2), (r + g - 2 * b) / np.sqrt(6),
                     (r + g + b) / np.sqrt(3) * 0.5], axis=-1)


class SceneCutSegmenter:
    """See the module docstring. workspace_lower/upper: (3,) metres, table frame.
    robot_spheres: callable, joint state (arm name -> (7,) radians) -> (S, 4) spheres of the
    robot, or None."""

    name = "scenecut"

    def __init__(self, workspace_lower, workspace_upper, robot_spheres=None,
                 params: SceneCutParams | None = None):
        self.lower = np.asarray(workspace_lower, dtype=np.float64)
        self.upper = np.asarray(workspace_upper, dtype=np.float64)
        self.robot_spheres = robot_spheres
        self.params = params or SceneCutParams()

    # -------------------------------------------------------------- stages
    def foreground(self, observation: Observation, points: np.ndarray) -> np.ndarray:
        """(H, W) bool object pixels: valid, in the workspace, above the table, not robot."""
        p = self.params
        valid, inside = valid_and_inside(np.ascontiguousarray(points, dtype=np.float64),
                                         self.lower, self.upper)
        if np.count_nonzero(inside) < 3:
            return np.zeros(valid.shape, bool)
        plane = fit_table_plane(points[inside], np.random.default_rng(p.ransac_seed))
        if plane is None:
            return np.zeros(valid.shape, bool)
        height = np.where(inside, plane.height(np.where(inside[..., None], points, 0.0)), -1.0)
        fg = inside & (height > p.table_tolerance)
        if self.robot_spheres is not None and np.any(fg):
            candidates = np.ascontiguousarray(points[fg])
            spheres = spheres_near_box(np.asarray(self.robot_spheres(
                observation.joint_positions), np.float64), candidates.min(axis=0),
                candidates.max(axis=0), p.robot_margin)
            if len(spheres):  # the parked arms are usually nowhere near the clutter
                robot = points_in_spheres(candidates, np.ascontiguousarray(spheres),
                                          p.robot_margin)
                fg[fg] = ~robot
        return fg

    def boundaries(self, depth: np.ndarray, rgb: np.ndarray, normals: np.ndarray,
                   fg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pair strengths of horizontal (H, W-1) and vertical (H-1, W) neighbours, and the
        depth-discontinuity flags of each. depth (H, W) metres, rgb (H, W, 3) uint8,
        normals (H, W, 3) of the foreground fg (H, W) bool."""
        p = self.params
        z = np.where(fg, depth.astype(np.float64), np.nan)
        colour = _opponent(rgb)

        def pair(za, zb, na, nb, ca, cb, fa, fb):
            jump = np.abs(za - zb)
            thr = p.depth_jump + p.depth_jump_per_m * np.fmin(za, zb)
            disc = jump >= thr
            d = np.clip(jump / thr, 0, 1) ** 2
            cos = np.clip(np.sum(na * nb, axis=-1), -1, 1)
            n = np.clip(np.rad2deg(np.arccos(cos)) / p.normal_edge_deg, 0, 1)
            c = p.colour_weight * np.clip(np.linalg.norm(ca - cb, axis=-1) / p.colour_edge, 0, 1)
            s = np.fmax(np.fmax(np.nan_to_num(d, nan=1.0), np.nan_to_num(n, nan=0.0)), c)
            both = fa & fb
            return np.where(both, s, 1.0), np.where(both, np.nan_to_num(disc, nan=True), True)

        h, hd = pair(z[:, :-1], z[:, 1:], normals[:, :-1], normals[:, 1:],
                     colour[:, :-1], colour[:, 1:], fg[:, :-1], fg[:, 1:])
        v, vd = pair(z[:-1], z[1:], normals[:-1], normals[1:], colour[:-1],
                     colour[1:], fg[:-1], fg[1:])
        return h, v, hd, vd

    def fine_regions(self, fg: np.ndarray, h: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(H, W) int32 over-segmentation of the foreground (0 elsewhere)."""
        p = self.params
        strength = np.zeros(fg.shape)
        strength[:, :-1] = np.fmax(strength[:, :-1], h)
        strength[:, 1:] = np.fmax(strength[:, 1:], h)
        strength[:-1] = np.fmax(strength[:-1], v)
        strength[1:] = np.fmax(strength[1:], v)
        seed_mask = fg & (strength < p.seed_threshold)
        if p.seed_erosion:
            seed_mask = ndimage.binary_erosion(seed_mask, iterations=p.seed_erosion)
        seeds, n = ndimage.label(seed_mask)
        if n == 0:
            return np.zeros(fg.shape, np.int32)
        sizes = np.bincount(seeds.ravel(), minlength=n + 1)
        small = sizes < p.min_seed_pixels
        small[0] = True
        seeds[small[seeds]] = 0
        if not np.any(seeds):
            return np.zeros(fg.shape, np.int32)
        regions = watershed(strength, seeds, mask=fg)
        _, regions = np.unique(regions, return_inverse=True)
        return regions.reshape(fg.shape).astype(np.int32)

    def fill_holes(self, observation: Observation) -> tuple[Observation, np.ndarray]:
        """The observation with small holes in the depth bridged (for connectivity only: such
        pixels are never labelled), and the (H, W) bool mask of the originally valid pixels.

        A missing pixel is filled, hole_fill_passes times, with the mean of its valid 3x3
        neighbours when at least hole_fill_min_valid are valid and agree within the depth-jump
        threshold, so dropouts on smooth surfaces close while those along depth edges stay
        open."""
        p = self.params
        depth = np.where(np.isfinite(observation.depth), observation.depth, 0.0).astype(
            np.float64)
        measured = depth > 0
        if measured.all() or not measured.any():
            return observation, measured
        for _ in range(p.hole_fill_passes):
            valid = depth > 0
            count = ndimage.uniform_filter(valid.astype(np.float64), 3) * 9
            total = ndimage.uniform_filter(depth, 3) * 9
            agree = neighbours_agree(depth, p.depth_jump, p.depth_jump_per_m)
            mean = total / np.maximum(count, 1e-9)
            fill = ~valid & (count > p.hole_fill_min_valid - 0.5) & agree
            if not fill.any():
                break
            depth = np.where(fill, mean, depth)
        return replace(observation, depth=depth.astype(np.float32)), measured

    def segment(self, observation: Observation) -> Segmentation:
        p = self.params
        observation, measured = self.fill_holes(observation)
        points = full_points = organized_points(observation)
        fg_full = self.foreground(observation, points)
        labels = np.zeros(fg_full.shape, np.int32)
        if np.count_nonzero(fg_full) < p.min_points:
            return Segmentation(labels, self.name)
        # work on the foreground's bounding box (plus the normal window) only
        rows, cols = np.flatnonzero(fg_full.any(axis=1)), np.flatnonzero(fg_full.any(axis=0))
        pad = p.normal_window
        crop = (slice(max(rows[0] - pad, 0), rows[-1] + pad + 1),
                slice(max(cols[0] - pad, 0), cols[-1] + pad + 1))
        fg, points = fg_full[crop], points[crop]
        normals = estimate_normals(np.where(fg[..., None], points, np.nan),
                                   observation.camera_position, p.normal_window)
        h, v, hd, vd = self.boundaries(observation.depth[crop], observation.rgb[crop], normals,
                                       fg)
        regions = self.fine_regions(fg, h, v)
        n = int(regions.max())
        if n == 0:
            return Segmentation(labels, self.name)
        assignment = self._cut(regions, n, points, normals, h, v, hd, vd)
        segments = assignment[regions]
        segments[regions == 0] = 0
        sizes = np.bincount(segments.ravel())
        keep = sizes >= p.min_points
        keep[0] = False
        segments[~keep[segments]] = 0
        flat = segments.ravel()
        ids, first = np.unique(flat, return_index=True)
        keep_ids = ids[ids > 0][np.argsort(first[ids > 0], kind="stable")]  # raster order
        lut = np.zeros(sizes.size, np.int32)
        lut[keep_ids] = np.arange(1, len(keep_ids) + 1, dtype=np.int32)
        labels[crop] = lut[segments]
        labels[~measured] = 0  # pixels without a return are never labelled
        full_points[~measured] = np.nan  # the bridged holes' points were for connectivity
        return Segmentation(labels, self.name, points=full_points)

    # ---------------------------------------------------------- merge tree
    def _cut(self, regions, n, points, normals, h, v, hd, vd) -> np.ndarray:
        """Fine region id (1..n) -> segment id, from the merge tree and its optimal cut."""
        tree = _MergeTree.of_regions(regions, n, points, normals)
        tree.merge(_adjacency(regions, n, h, v, hd, vd), self.params.max_merge_badness)
        return tree.optimal_cut(self.params)


def _adjacency(regions: np.ndarray, n: int, h: np.ndarray, v: np.ndarray, hd: np.ndarray,
               vd: np.ndarray) -> dict[int, dict[int, np.ndarray]]:
    """region -> neighbour -> [shared boundary length (pixels), edge strength sum,
    depth discontinuity sum] between the fine regions (1..n) of the (H, W) label image."""
    pairs_a = np.concatenate([regions[:, :-1].ravel(), regions[:-1].ravel()])
    pairs_b = np.concatenate([regions[:, 1:].ravel(), regions[1:].ravel()])
    strength = np.concatenate([h.ravel(), v.ravel()])
    disc = np.concatenate([hd.ravel(), vd.ravel()]).astype(np.float64)
    ok = (pairs_a > 0) & (pairs_b > 0) & (pairs_a != pairs_b)
    a = np.minimum(pairs_a[ok], pairs_b[ok]).astype(np.int64)
    b = np.maximum(pairs_a[ok], pairs_b[ok]).astype(np.int64)
    key = a * (n + 1) + b
    uniq, inverse = np.unique(key, return_inverse=True)
    length = np.bincount(inverse).astype(np.float64)
    s_sum = np.bincount(inverse, weights=strength[ok])
    d_sum = np.bincount(inverse, weights=disc[ok])
    neighbours: dict[int, dict[int, np.ndarray]] = {i: {} for i in range(1, n + 1)}
    for k, kk in enumerate(uniq):
        i, j = int(kk // (n + 1)), int(kk % (n + 1))
        stats = np.array([length[k], s_sum[k], d_sum[k]])
        neighbours[i][j] = stats
        neighbours[j][i] = stats
    return neighbours


class _MergeTree:
    """The greedy merge forest over fine regions: each node's pixel count, sums of points
    (metres, world frame) and normals, bounding box, and the two children it merged (with the
    merge's badness and boundary length); nodes 1..n are the fine regions."""

    def __init__(self, n: int, count, psum, nsum, lo, hi) -> None:
        self.n = n
        self.size = {i: count[i] for i in range(1, n + 1)}
        self.centroid_sum = {i: psum[i] for i in range(1, n + 1)}
        self.normal_sum = {i: nsum[i] for i in range(1, n + 1)}
        self.box_lo = {i: lo[i] for i in range(1, n + 1)}
        self.box_hi = {i: hi[i] for i in range(1, n + 1)}
        self.children: dict[int, tuple[int, int, float, float]] = {}
        self.alive = set(range(1, n + 1))
        self.next_id = n + 1

    @classmethod
    def of_regions(cls, regions: np.ndarray, n: int, points: np.ndarray, normals: np.ndarray
                   ) -> _MergeTree:
        """The leaves' statistics from the (H, W) labels and (H, W, 3) points and normals."""
        flat = regions.ravel()
        pts = points.reshape(-1, 3)
        nrm = np.nan_to_num(normals.reshape(-1, 3))
        mask = flat > 0
        count = np.bincount(flat[mask], minlength=n + 1).astype(np.float64)
        psum = np.stack([np.bincount(flat[mask], weights=pts[mask, k], minlength=n + 1)
                         for k in range(3)], 1)
        nsum = np.stack([np.bincount(flat[mask], weights=nrm[mask, k], minlength=n + 1)
                         for k in range(3)], 1)
        lo, hi = _label_boxes(flat[mask], np.ascontiguousarray(pts[mask]), n)
        return cls(n, count, psum, nsum, lo, hi)

    def badness(self, i: int, j: int, stats: np.ndarray) -> float:
        """Mean edge strength and depth discontinuity along the boundary, plus concavity."""
        L, s, d = stats
        xa, xb = self.centroid_sum[i] / self.size[i], self.centroid_sum[j] / self.size[j]
        na, nb = self.normal_sum[i], self.normal_sum[j]
        na = na / max(np.linalg.norm(na), 1e-9)
        nb = nb / max(np.linalg.norm(nb), 1e-9)
        dx = xa - xb
        dist = np.linalg.norm(dx)
        concave = 0.0
        if dist > 1e-6:
            concave = float(np.clip(-np.dot(na - nb, dx / dist) / 0.1, 0.0, 1.0))
        return s / L + d / L + concave

    def merge(self, neighbours: dict[int, dict[int, np.ndarray]], max_badness: float) -> None:
        """Merge the least bad adjacent pair until none is below max_badness."""
        heap = []
        for i in neighbours:
            for j, stats in neighbours[i].items():
                if i < j:
                    heap.append((self.badness(i, j, stats), i, j))
        heapq.heapify(heap)
        while heap:
            bad, i, j = heapq.heappop(heap)
            if i not in self.alive or j not in self.alive or j not in neighbours[i]:
                continue
            if bad > max_badness:
                break
            c = self._join(i, j, bad, neighbours[i][j][0])
            merged: dict[int, np.ndarray] = {}
            for old in (i, j):
                for x, stats in neighbours.pop(old).items():
                    if x in (i, j):
                        continue
                    merged[x] = merged.get(x, 0) + stats
                    del neighbours[x][old]
            neighbours[c] = merged
            for x, stats in merged.items():
                neighbours[x][c] = stats
                heapq.heappush(heap, (self.badness(min(x, c), max(x, c), stats), min(x, c),
                                      max(x, c)))

    def _join(self, i: int, j: int, bad: float, length: float) -> int:
        c = self.next_id
        self.next_id += 1
        self.alive -= {i, j}
        self.alive.add(c)
        self.children[c] = (i, j, bad, length)
        self.size[c] = self.size[i] + self.size[j]
        self.centroid_sum[c] = self.centroid_sum[i] + self.centroid_sum[j]
        self.normal_sum[c] = self.normal_sum[i] + self.normal_sum[j]
        self.box_lo[c] = np.minimum(self.box_lo[i], self.box_lo[j])
        self.box_hi[c] = np.maximum(self.box_hi[i], self.box_hi[j])
        return c

    def optimal_cut(self, p: SceneCutParams) -> np.ndarray:
        """(n + 1,) int64 fine region -> segment: the cut of the forest with the best energy
        (dynamic programming from the leaves up)."""
        children = self.children

        def energy_gain(node) -> float:
            n_pix = self.size[node]
            penalty = p.min_points_weight * max(0.0, p.min_points - n_pix)
            if np.max(self.box_hi[node] - self.box_lo[node]) > p.max_object_extent:
                penalty += 1e12
            return n_pix - penalty

        internal: dict[int, float] = {i: 0.0 for i in range(1, self.n + 1)}
        for node in sorted(children):  # children ids are smaller than their parent's
            i, j, bad, L = children[node]
            internal[node] = internal[i] + internal[j] + (bad - p.cut_badness) * L
        best: dict[int, tuple[float, list[int]]] = {}
        for node in range(1, self.next_id):
            e = energy_gain(node) - internal[node]
            if node in children:
                i, j, _, _ = children[node]
                split = best[i][0] + best[j][0]
                best[node] = (e, [node]) if e >= split else (split, best[i][1] + best[j][1])
            else:
                best[node] = (e, [node])
        assignment = np.zeros(self.n + 1, np.int64)
        for root in self.alive:
            for segment in best[root][1]:
                assignment[self._leaves(segment)] = segment
        return assignment

    def _leaves(self, node: int) -> list[int]:
        stack, out = [node], []
        while stack:
            x = stack.pop()
            if x in self.children:
                stack += [self.children[x][0], self.children[x][1]]
            else:
                out.append(x)
        return out
