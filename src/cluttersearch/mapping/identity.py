"""Object identity across frames, from what a real robot has (frames, its own actions).

Segmenters number a frame's segments afresh; the tracker gives each segment the id of the
object it continues. Each known object keeps the voxels it last occupied, moved by the motion
the last action predicted for it (the hand's motion for a held object, the planned stroke
for a pushed one), and where it was before, since an action may fail to move it (a grasp that
slips). A frame's segments are matched to known objects by voxel overlap (the
known voxels grown by one voxel, the overlap counted as a share of the smaller set),
optimally over all pairs (scipy's linear_sum_assignment); segments left over are matched to
objects left over by nearest centroid within `max_jump_m` when their sizes agree within
`max_size_ratio`; a segment still unmatched is a new object with a new id. Ids are never
reused. Simulator object poses are never read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .grid import VoxelGrid

_NEIGHBOURS = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1).reshape(-1, 3)


@dataclass(frozen=True)
class TrackerConfig:
    min_overlap: float = 0.2  # share of the smaller voxel set
    max_jump_m: float = 0.06  # centroid distance for the second pass
    max_size_ratio: float = 3.0  # largest voxel-count ratio of one object in two frames


@dataclass
class Track:
    """voxels: (M, 3) int64 indices the object last occupied (after predicted motion);
    last_seen: frame number."""

    voxels: np.ndarray
    last_seen: int
    unmoved: np.ndarray | None = None
    """(K, 3) int64: the voxels before the latest predicted motion (None when none)."""


@dataclass
class ObjectTracker:
    grid: VoxelGrid
    config: TrackerConfig = field(default_factory=TrackerConfig)
    tracks: dict[int, Track] = field(default_factory=dict)
    next_id: int = 1
    frame: int = 0

    def move(self, object_id: int, world_from_world: np.ndarray) -> None:
        """Move a known object's voxels by a predicted rigid motion ((4, 4), world frame)."""
        track = self.tracks.get(object_id)
        if track is None or len(track.voxels) == 0:
            return
        g = self.grid
        moved = g.centers(track.voxels) @ world_from_world[:3, :3].T + world_from_world[:3, 3]
        index = np.unique(g.index_of(moved), axis=0)
        track.unmoved = track.voxels
        track.voxels = index[g.inside(index)]

    def _flat(self, voxels: np.ndarray, grow: bool) -> np.ndarray:
        if grow:
            return np.unique(self._grown_flat(voxels))
        return np.unique(np.ravel_multi_index(tuple(voxels.T), self.grid.shape))

    def _overlaps(self, seg_flat: list[np.ndarray], ids: list[int]) -> np.ndarray:
        """(len(seg_flat), len(ids)) int64: how many of each segment's flat voxel indices
        (unique) lie in each known object's voxels grown by one voxel, the larger of its
        latest and its unmoved voxels (the counts of np.intersect1d with each grown set,
        `_overlaps_reference`, without sorting the grown sets)."""
        every = np.concatenate(seg_flat)
        owner = np.repeat(np.arange(len(seg_flat)), [len(f) for f in seg_flat])
        marked = np.zeros(int(np.prod(self.grid.shape)), bool)
        out = np.zeros((len(seg_flat), len(ids)), np.int64)
        for b, i in enumerate(ids):
            track = self.tracks[i]
            for voxels in [track.voxels] + ([track.unmoved] if track.unmoved is not None
                                            else []):
                grown = self._grown_flat(voxels)
                marked[grown] = True
                counts = np.bincount(owner[marked[every]], minlength=len(seg_flat))
                marked[grown] = False
                out[:, b] = np.maximum(out[:, b], counts)
        return out

    def _overlaps_reference(self, seg_flat: list[np.ndarray], ids: list[int]) -> np.ndarray:
        """`_overlaps` by np.intersect1d with each grown set (the form before 0.14.0, kept
        for the tests)."""
        out = np.zeros((len(seg_flat), len(ids)), np.int64)
        for b, i in enumerate(ids):
            track = self.tracks[i]
            grown = [self._flat(v, grow=True) for v in [track.voxels] + (
                [track.unmoved] if track.unmoved is not None else [])]
            for a, s in enumerate(seg_flat):
                out[a, b] = max(len(np.intersect1d(s, t, assume_unique=True)) for t in grown)
        return out

    def _grown_flat(self, voxels: np.ndarray) -> np.ndarray:
        """Flat indices (with repeats) of (M, 3) voxels grown by one voxel, inside the grid."""
        grown = (voxels[:, None, :] + _NEIGHBOURS[None]).reshape(-1, 3)
        grown = grown[self.grid.inside(grown)]
        return np.ravel_multi_index(tuple(grown.T), self.grid.shape)

    def assign(self, segments: dict[int, np.ndarray]) -> dict[int, int]:
        """segments: frame label -> (M, 3) int64 voxel indices of its points. Returns frame
        label -> object id, and makes the segments' voxels the objects' latest voxels."""
        self.frame += 1
        labels = [k for k in segments if len(segments[k])]
        ids = list(self.tracks)
        result: dict[int, int] = {}
        if labels and ids:
            seg_flat = [self._flat(segments[k], grow=False) for k in labels]
            overlap = self._overlaps(seg_flat, ids)
            sizes = np.array([len(self.tracks[i].voxels) for i in ids])
            lengths = np.array([len(s) for s in seg_flat])
            score = overlap / np.maximum(1, np.minimum(lengths[:, None], sizes[None, :]))
            rows, cols = linear_sum_assignment(-score)
            for a, b in zip(rows, cols, strict=True):
                if score[a, b] >= self.config.min_overlap:
                    result[labels[a]] = ids[b]
            self._nearest(segments, labels, ids, result)
        for k in labels:
            if k not in result:
                result[k] = self.next_id
                self.next_id += 1
        for k, object_id in result.items():
            self.tracks[object_id] = Track(segments[k], self.frame)
        return result

    def _nearest(self, segments, labels, ids, result) -> None:
        taken = set(result.values())
        g = self.grid
        for k in labels:
            if k in result:
                continue
            centre = g.centers(segments[k]).mean(axis=0)
            best, best_d = None, self.config.max_jump_m
            for i in ids:
                track = self.tracks[i]
                if i in taken or len(track.voxels) == 0:
                    continue
                ratio = len(segments[k]) / len(track.voxels)
                if not 1 / self.config.max_size_ratio <= ratio <= self.config.max_size_ratio:
                    continue
                d = min(float(np.linalg.norm(g.centers(v).mean(axis=0) - centre))
                        for v in (track.voxels, track.unmoved) if v is not None and len(v))
                if d < best_d:
                    best, best_d = i, d
            if best is not None:
                result[k] = best
                taken.add(best)
