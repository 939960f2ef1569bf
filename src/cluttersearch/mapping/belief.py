"""The voxel belief: log-odds occupancy (OctoMap's sensor model) and per-segment voxels.

Each observation's valid depth pixels are cast as rays from the camera (SensorModel.rays: by
default "per-point", every pixel's ray; "per-voxel" casts one measured ray per distinct end
voxel, 21k rays instead of 283k on D1, the same hit voxels and 0.4 % fewer free ones, and
fewer successes on the paper's scenes though not on random scenes: docs/benchmarks.md):
voxels a ray passes are updated with log(miss / (1 - miss)), the voxel of its end point with
log(hit / (1 - hit)), each voxel at most once per scan with occupied winning (as OctoMap's
insertPointCloud does), and log-odds clamped to OctoMap's [0.1192, 0.971] probability bounds.
A voxel never updated is unknown; occupied when its probability exceeds the occupancy
threshold, free otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..types import Observation, Segmentation
from .grid import VoxelGrid
from .raycast import (
    backproject_valid,
    carve_projective,
    carve_voxel_rays,
    label_points,
    occupied_label_order,
    update_log_odds,
)

RAY_MODES = ("per-point", "per-voxel")
BELIEF_VOXEL_SIZE = 0.01  # metres: the belief's voxel edge, the authors' voxel size


def logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


@dataclass(frozen=True)
class SensorModel:
    """OctoMap-style sensor model; OctoMap's values (hit 0.95, miss 0.05, threshold 0.5)."""

    hit: float = 0.95  # probability that a voxel a ray ends in is occupied
    miss: float = 0.05  # probability that a voxel a ray passes through is occupied
    occupancy_threshold: float = 0.5  # occupied above this probability
    clamp_min: float = 0.1192  # probabilities are clamped to [clamp_min, clamp_max]
    clamp_max: float = 0.971  # (OctoMap's clamping: the belief stays changeable)
    rays: str = "per-point"
    """"per-point" (the default): every valid pixel's ray (raycast.carve_projective, the same
    voxels as the voxel walk raycast.carve_rays); "per-voxel": one measured ray per distinct
    end voxel (raycast.carve_voxel_rays; 0.4 % fewer free voxels; 410 against 435 successes
    in the paper's 480 episodes, 340 against 333 in random-v1's 400 with the baseline and the
    full system, measured on 0.1.0)."""

    def __post_init__(self) -> None:
        if self.rays not in RAY_MODES:
            raise ValueError(f"SensorModel.rays {self.rays!r}: expected one of {RAY_MODES}")


@dataclass
class Belief:
    """Both layers of mapping.layers.BeliefLayers in one object, as mapping and memory build
    them. log_odds: (nx, ny, nz) float32; observed: (nx, ny, nz) bool (ever updated);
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
    doubtful: np.ndarray = field(init=False)
    """(nx, ny, nz) bool: completed voxels the completer is not sure of (below
    AgentConfig.completion_obstacle_threshold): out of the shadows, but neither part of
    the object acted on nor an obstacle to the planner."""
    remembered: np.ndarray = field(init=False)
    """(nx, ny, nz) bool: occupied voxels that memory keeps although this frame did not
    confirm them (hidden, or moved with a grasped object); always False without memory."""
    object_voxels: dict[int, np.ndarray] = field(default_factory=dict)
    target_label: int = 0
    camera_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segmentation_source: str = ""

    def __post_init__(self) -> None:
        self.log_odds = np.zeros(self.grid.shape, np.float32)
        self.observed = np.zeros(self.grid.shape, bool)
        self.labels = np.zeros(self.grid.shape, np.int32)
        self.completed = np.zeros(self.grid.shape, bool)
        self.doubtful = np.zeros(self.grid.shape, bool)
        self.remembered = np.zeros(self.grid.shape, bool)

    def __repr__(self) -> str:
        """One line: the grid, voxel counts by state, objects and the target."""
        occupied = int(self.occupied.sum())
        return (f"Belief({'x'.join(map(str, self.grid.shape))} voxels of "
                f"{self.grid.voxel_size * 100:g} cm: {occupied} occupied "
                f"({int(self.completed.sum())} completed, {int(self.remembered.sum())} "
                f"remembered), {int(self.free.sum())} free, {int(self.unknown.sum())} unknown; "
                f"{len(self.object_voxels)} objects, target "
                f"{self.target_label if self.target_label else 'not seen'})")

    @property
    def occupied(self) -> np.ndarray:
        """(nx, ny, nz) bool: sensed occupied, or completed by shape completion."""
        return self.sensed_occupied | self.completed

    @property
    def sensed_occupied(self) -> np.ndarray:
        """(nx, ny, nz) bool: occupied by the sensor model alone (completion left out)."""
        return self.observed & (self.log_odds > logit(self.sensor.occupancy_threshold))

    @property
    def sensed_free(self) -> np.ndarray:
        """(nx, ny, nz) bool: observed and at or below the occupancy threshold."""
        return self.observed & (self.log_odds <= logit(self.sensor.occupancy_threshold))

    @property
    def free(self) -> np.ndarray:
        """(nx, ny, nz) bool: sensed free and not completed (completion overrides remembered
        free space where it says occupied)."""
        return self.sensed_free & ~self.completed

    @property
    def unknown(self) -> np.ndarray:
        return ~self.observed

    def object_centroid(self, label: int) -> np.ndarray:
        """(3,) metres: mean of the object's voxel centres."""
        return self.grid.centers(self.object_voxels[label]).mean(axis=0)


@dataclass(frozen=True)
class FrameRays:
    """One frame cast into a grid. points: (N, 3) float64 world metres of the valid depth
    pixels (row-major order of `valid`); valid: (H, W) bool; hit: (nx, ny, nz) bool, a ray
    ended in the voxel; carved: (nx, ny, nz) bool, a ray passed through it and ended
    elsewhere (seen free by this frame)."""

    points: np.ndarray
    valid: np.ndarray
    hit: np.ndarray
    carved: np.ndarray
    camera_position: np.ndarray


def cast_frame(grid: VoxelGrid, observation: Observation, rays: str = "per-point"
               ) -> FrameRays:
    """Cast the frame's valid depth pixels (NaN or 0 = no return: no ray) from the camera.
    rays "per-point": every pixel's ray (raycast.carve_projective, the same voxels as the
    voxel walk of raycast.carve_rays, found from the voxels' side); "per-voxel": one measured
    ray per distinct end voxel (raycast.carve_voxel_rays; the same hit voxels as every ray,
    0.4 % fewer free ones on D1)."""
    points, valid = backproject_valid(observation.depth, observation.K,
                                      np.ascontiguousarray(observation.world_from_camera,
                                                           dtype=np.float64))
    camera = observation.camera_position.astype(np.float64)
    if rays == "per-point":  # every pixel's ray, cast from the voxels' side (exact)
        hit, carved = carve_projective(observation.depth,
                                       np.ascontiguousarray(observation.K, dtype=np.float64),
                                       np.ascontiguousarray(observation.world_from_camera,
                                                            dtype=np.float64),
                                       points, grid.origin, grid.voxel_size, grid.shape)
    elif rays == "per-voxel":
        hit, carved = carve_voxel_rays(camera, points, grid.origin, grid.voxel_size, grid.shape)
    else:
        raise ValueError(f"rays {rays!r}: expected one of {RAY_MODES}")
    return FrameRays(points, valid, hit, carved, camera)


def apply_sensor(belief: Belief, rays: FrameRays) -> None:
    """OctoMap's update of the log-odds (in place): + logit(hit) where a ray ended, +
    logit(miss) where one passed, clamped; both become observed (one compiled pass:
    raycast.update_log_odds; `apply_sensor_reference` is the numpy form)."""
    s = belief.sensor
    f32 = np.float32
    update_log_odds(belief.log_odds, belief.observed, rays.hit, rays.carved, f32(logit(s.hit)),
                    f32(logit(s.miss)), f32(logit(s.clamp_min)), f32(logit(s.clamp_max)))
    belief.camera_position = rays.camera_position


def apply_sensor_reference(belief: Belief, rays: FrameRays) -> None:
    """`apply_sensor` in numpy (kept for the tests)."""
    s = belief.sensor
    belief.log_odds[rays.hit] += logit(s.hit)
    belief.log_odds[rays.carved] += logit(s.miss)
    np.clip(belief.log_odds, logit(s.clamp_min), logit(s.clamp_max), out=belief.log_odds)
    belief.observed |= rays.hit | rays.carved
    belief.camera_position = rays.camera_position


def frame_labels(grid: VoxelGrid, rays: FrameRays, segmentation: Segmentation) -> np.ndarray:
    """(nx, ny, nz) int32: the segment label of each voxel that this frame's segment points
    fall in (0 elsewhere; where two segments share a voxel, the later point wins)."""
    labels = np.zeros(grid.shape, np.int32)
    pixel_labels = np.ascontiguousarray(segmentation.labels[rays.valid], dtype=np.int32)
    label_points(np.ascontiguousarray(rays.points), pixel_labels, grid.origin,
                 grid.voxel_size, labels)
    return labels


def voxels_by_label(labels: np.ndarray) -> dict[int, np.ndarray]:
    """labels: (nx, ny, nz) int32 -> label -> (M, 3) int64 indices of its voxels (0 left
    out), in ascending label order."""
    flat = np.flatnonzero(labels)
    voxel_labels = labels.ravel()[flat]
    order = np.argsort(voxel_labels, kind="stable")
    flat, voxel_labels = flat[order], voxel_labels[order]
    if len(flat) == 0:  # an empty segmentation: no object voxels
        return {}
    starts = np.flatnonzero(np.r_[True, voxel_labels[1:] != voxel_labels[:-1]])
    return _grouped(flat, np.r_[starts, len(flat)], voxel_labels[starts], labels.shape)


def _grouped(flat: np.ndarray, bounds: np.ndarray, values: np.ndarray,
             shape: tuple[int, ...]) -> dict[int, np.ndarray]:
    """Flat voxel indices (M,) grouped by label: values[n]'s voxels are flat[bounds[n]:
    bounds[n + 1]] -> label -> (K, 3) int64 indices."""
    return {int(values[n]): np.column_stack(np.unravel_index(flat[bounds[n]:bounds[n + 1]],
                                                             shape))
            for n in range(len(values))}


def index_objects(belief: Belief, target_label: int = 0) -> None:
    """Rebuild object_voxels from belief.labels (occupied voxels only; in place) and set
    target_label (0 when that label holds no voxel): `index_objects_reference` in one
    compiled pass over the grid (occupied_label_order) instead of five numpy ones."""
    threshold = np.float32(logit(belief.sensor.occupancy_threshold))  # numpy's comparison
    flat, starts, values = occupied_label_order(belief.labels, belief.log_odds, belief.observed,
                                                belief.completed, threshold)
    belief.object_voxels = _grouped(flat, starts, values, belief.labels.shape)
    belief.target_label = target_label if target_label in belief.object_voxels else 0


def index_objects_reference(belief: Belief, target_label: int = 0) -> None:
    """`index_objects` in numpy (kept for the tests)."""
    belief.labels[~belief.occupied] = 0
    belief.object_voxels = voxels_by_label(belief.labels)
    belief.target_label = target_label if target_label in belief.object_voxels else 0


def integrate(belief: Belief, observation: Observation, segmentation: Segmentation,
              rays: FrameRays | None = None, labels: np.ndarray | None = None) -> Belief:
    """Insert one frame into the belief (in place) and record each segment's voxels; the
    labels and completed voxels of earlier frames are dropped (the baseline's belief, rebuilt
    from each frame). rays: this frame already cast into belief.grid (else cast here); labels:
    frame_labels of that cast (else computed here).

    NaN or zero depth pixels are no return: they cast no ray and give no point.
    """
    rays = rays if rays is not None else cast_frame(belief.grid, observation,
                                                    belief.sensor.rays)
    apply_sensor(belief, rays)
    belief.labels[:] = frame_labels(belief.grid, rays, segmentation) if labels is None else labels
    belief.completed[:] = False
    belief.doubtful[:] = False
    belief.remembered[:] = False
    index_objects(belief, segmentation.target_label)
    belief.segmentation_source = segmentation.source
    return belief
