"""The voxel belief: log-odds occupancy (OctoMap's sensor model) and per-segment voxels.

Each observation's valid depth pixels are cast as rays from the camera: voxels a ray passes are
updated with log(miss / (1 - miss)), the voxel of its end point with log(hit / (1 - hit)), each
voxel at most once per scan with occupied winning (as OctoMap's insertPointCloud does), and
log-odds clamped to OctoMap's [0.1192, 0.971] probability bounds. A voxel never updated is
unknown; occupied when its probability exceeds the occupancy threshold, free otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..sensing.camera import backproject
from ..types import Observation, Segmentation
from .grid import VoxelGrid
from .raycast import carve_rays, label_points


def logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


@dataclass(frozen=True)
class SensorModel:
    """OctoMap-style sensor model; the issue's values (hit 0.95, miss 0.05, threshold 0.5)."""

    hit: float = 0.95
    miss: float = 0.05
    occupancy_threshold: float = 0.5
    clamp_min: float = 0.1192
    clamp_max: float = 0.971


@dataclass
class Belief:
    """log_odds: (nx, ny, nz) float32; observed: (nx, ny, nz) bool (ever updated);
    labels: (nx, ny, nz) int32 segment of each occupied voxel from the latest frame (0 none);
    object_voxels: segment label -> (M, 3) int64 voxel indices; target_label: 0 when unseen;
    camera_position: (3,) metres, world frame, of the latest frame."""

    grid: VoxelGrid
    sensor: SensorModel = field(default_factory=SensorModel)
    log_odds: np.ndarray = field(init=False)
    observed: np.ndarray = field(init=False)
    labels: np.ndarray = field(init=False)
    completed: np.ndarray = field(init=False)
    """(nx, ny, nz) bool: voxels that shape completion (not the sensor) marks occupied."""
    object_voxels: dict[int, np.ndarray] = field(default_factory=dict)
    target_label: int = 0
    camera_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segmentation_source: str = ""

    def __post_init__(self) -> None:
        self.log_odds = np.zeros(self.grid.shape, np.float32)
        self.observed = np.zeros(self.grid.shape, bool)
        self.labels = np.zeros(self.grid.shape, np.int32)
        self.completed = np.zeros(self.grid.shape, bool)

    @property
    def occupied(self) -> np.ndarray:
        """(nx, ny, nz) bool: sensed occupied, or completed by shape completion."""
        sensed = self.observed & (self.log_odds > logit(self.sensor.occupancy_threshold))
        return sensed | self.completed

    @property
    def free(self) -> np.ndarray:
        return self.observed & (self.log_odds <= logit(self.sensor.occupancy_threshold))

    @property
    def unknown(self) -> np.ndarray:
        return ~self.observed

    def object_centroid(self, label: int) -> np.ndarray:
        """(3,) metres: mean of the object's voxel centres."""
        return self.grid.centers(self.object_voxels[label]).mean(axis=0)


def integrate(belief: Belief, observation: Observation, segmentation: Segmentation) -> Belief:
    """Insert one frame into the belief (in place) and record each segment's voxels.

    NaN or zero depth pixels are no return: they cast no ray and give no point.
    """
    grid = belief.grid
    depth = np.where(np.isfinite(observation.depth), observation.depth, 0.0)
    points = backproject(depth, observation.K, observation.world_from_camera)
    camera = observation.camera_position.astype(np.float64)
    free, hit = carve_rays(camera, np.ascontiguousarray(points), grid.origin, grid.resolution,
                           grid.shape)
    s = belief.sensor
    hit_b = hit.astype(bool)
    miss_b = free.astype(bool) & ~hit_b
    belief.log_odds[hit_b] += logit(s.hit)
    belief.log_odds[miss_b] += logit(s.miss)
    np.clip(belief.log_odds, logit(s.clamp_min), logit(s.clamp_max), out=belief.log_odds)
    belief.observed |= hit_b | miss_b
    belief.camera_position = camera

    # segments: each segment's points give its occupied voxels
    valid = depth > 0
    pixel_labels = np.ascontiguousarray(segmentation.labels[valid], dtype=np.int32)
    belief.labels[:] = 0
    belief.completed[:] = False
    label_points(np.ascontiguousarray(points), pixel_labels, grid.origin, grid.resolution,
                 belief.labels)
    belief.labels[~belief.occupied] = 0
    flat = np.flatnonzero(belief.labels)
    voxel_labels = belief.labels.ravel()[flat]
    order = np.argsort(voxel_labels, kind="stable")
    flat, voxel_labels = flat[order], voxel_labels[order]
    starts = np.flatnonzero(np.r_[True, voxel_labels[1:] != voxel_labels[:-1]])
    ends = np.r_[starts[1:], len(flat)].astype(np.int64)
    if len(flat) == 0:  # an empty segmentation: no object voxels
        starts = ends = np.zeros(0, np.int64)
    belief.object_voxels = {
        int(voxel_labels[a]): np.column_stack(np.unravel_index(flat[a:b], grid.shape))
        for a, b in zip(starts, ends, strict=True)}
    belief.target_label = (segmentation.target_label
                           if segmentation.target_label in belief.object_voxels else 0)
    belief.segmentation_source = segmentation.source
    return belief
