"""The memory agent's belief: one voxel map that lasts the episode (paper section 4.3).

Each frame, in order: positive memory moves the object the last action held (its voxels
follow the hand, from forward kinematics); the frame is inserted with the sensor model into
the same log-odds map (negative memory: space once seen free stays free while hidden, until the
robot disturbs it or it decays: `MemoryConfig.forget_disturbed`, `free_alpha_hidden`); every
voxel that memory held occupied and the frame did not hit
decays (memory.decay); voxels the frame hit take the frame's object ids, the others keep the
id they had (`MemoryConfig.release_seen` makes an object in view only what the view
shows). Shape completion, run after this, may mark remembered free space occupied for that
frame (`Belief.free` excludes completed voxels).

The belief handed to the planner has two layers (`MemoryConfig.objects_from_frame`, on by
default since 0.4.0, as the authors): the *space* is the memory's whole map (free, occupied
and unknown voxels; remembered occupied voxels flagged `remembered`, with no object label),
and the *objects* are this frame's segments (the voxels the frame hit, with their object ids;
completion adds to them). Selection, grasps, pushes, blockers, collisions, the motion a
candidate predicts and the target come from the objects; shadows, the information term's
occluders and the completion network's free space from the space. The memory keeps, for
itself, which object each remembered voxel belonged to, so that positive memory can move a
held object's hidden voxels with the hand.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..mapping.belief import Belief, FrameRays, SensorModel, apply_sensor, index_objects
from ..mapping.grid import VoxelGrid
from .decay import DecayConfig, decay_free, decay_unconfirmed
from .positive import move_object


@dataclass(frozen=True)
class MemoryConfig:
    """positive: move held objects with the hand; decay: the authors' decay rates; the two
    switches below are this project's, off the paper's text (defaults: as measured)."""

    positive: bool = True  # a held object's voxels move with the hand (positive memory)
    decay: DecayConfig = field(default_factory=DecayConfig)
    forget_disturbed: bool = True
    """Remembered free space in the columns the last action disturbed (memory.disturbed:
    its object's swept footprint and the hand's stroke, widened by the target's radius) that
    the new frame does not see again becomes unknown: the robot may have moved what it could
    not see into it. Off: seen-free space stays free while hidden (before 0.2.0)."""
    free_alpha_hidden: float | None = 0.9
    """Unobserved free space decays toward the occupancy threshold (paper section 4.3: all
    unobserved space decays) at this rate per frame, V = alpha V + (1 - alpha) threshold,
    and becomes unknown once within decay.removal_band of it (from the clamped 0.12, after
    7 frames unseen at 0.9). None: free space never decays (before 0.2.0)."""
    remember_target: bool = False
    """On: the object once classified as the target stays the target while it is out of view
    (its remembered voxels can be picked at). Off (the default since 0.2.0, as the authors):
    only the current frame's detection is the target; memory never holds its identity (seen
    on: a sugar box taken for the target in two frames was picked 28 times in a row)."""
    objects_from_frame: bool = True
    """On (the default since 0.4.0, as the authors): the planner's objects are this frame's
    segments, and remembered voxels are occupied space without an object (module
    docstring). Off: a remembered voxel keeps its object's id, so it moves with its object in
    the reward's prediction, blocks grasps and counts in feasibility and blockers as part of
    that object (before 0.4.0)."""
    release_seen: bool = False
    """On: a remembered voxel of an object the frame shows stays occupied but leaves the
    object (label 0), so the object's shape is what the frame shows. Off (as measured): a
    segment that merged two objects in one frame glues the other's hidden voxels to it for
    frames (seen once: the target 14 x 23 cm wide, for the 9.5 cm ball, and not graspable)."""

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class MemoryUpdate:
    """What one update did: voxels moved by positive memory, removed by decay (seen through,
    hidden), and kept although this frame did not confirm them."""

    moved: int = 0
    removed_seen_through: int = 0
    removed_hidden: int = 0
    remembered: int = 0
    forgotten_free: int = 0  # remembered free voxels made unknown (disturbed, or decayed)


class VolumetricMemory:
    """Holds the persistent belief of one episode (module docstring)."""

    def __init__(self, grid: VoxelGrid, sensor: SensorModel, config: MemoryConfig | None = None):
        self.config = config or MemoryConfig()
        self.belief = Belief(grid, sensor)
        self.last = MemoryUpdate()

    def update(self, rays: FrameRays, labels: np.ndarray, target_label: int, source: str,
               held: tuple[int, np.ndarray] | None = None,
               disturbed: np.ndarray | None = None) -> Belief:
        """Insert a frame. rays: the frame cast into the grid; labels: (nx, ny, nz) int32 the
        frame's object id per voxel its points fall in (0 none); held: (object id, (4, 4)
        world_from_world) of the object the last action held, or None; disturbed: (nx, ny)
        bool, the columns the last action disturbed (memory.disturbed), or None."""
        b = self.belief
        update = MemoryUpdate()
        b.completed[:] = False
        b.doubtful[:] = False
        if held is not None and self.config.positive:
            update.moved = move_object(b, held[0], held[1])
        before = b.sensed_occupied
        unseen = ~(rays.hit | rays.carved)
        if disturbed is not None and self.config.forget_disturbed:
            forget = b.free & disturbed[:, :, None] & unseen
            b.observed[forget] = False
            b.log_odds[forget] = 0.0
            update.forgotten_free = int(forget.sum())
        if self.config.free_alpha_hidden is not None:
            update.forgotten_free += decay_free(b, b.free & unseen, self.config.free_alpha_hidden,
                                                self.config.decay.removal_band)
        apply_sensor(b, rays)
        unconfirmed = before & ~rays.hit
        seen_through = unconfirmed & rays.carved
        update.removed_seen_through, update.removed_hidden = decay_unconfirmed(
            b, seen_through, unconfirmed & ~rays.carved, self.config.decay)
        b.labels[rays.hit] = labels[rays.hit]
        b.remembered = b.sensed_occupied & ~rays.hit & (b.labels > 0)
        if self.config.release_seen:
            shown = np.unique(labels[rays.hit])
            b.labels[b.remembered & np.isin(b.labels, shown[shown > 0])] = 0
        index_objects(b, target_label)
        b.segmentation_source = source
        update.remembered = int(b.remembered.sum())
        self.last = update
        return self._frame_objects(rays, target_label) if self.config.objects_from_frame else b

    def _frame_objects(self, rays: FrameRays, target_label: int) -> Belief:
        """The planner's belief: the memory's space, and as objects only the voxels this frame
        hit (with remember_target, the remembered target's voxels too)."""
        b = self.belief
        view = Belief(b.grid, b.sensor)
        view.log_odds, view.observed = b.log_odds.copy(), b.observed.copy()
        view.remembered = b.remembered.copy()
        keep = rays.hit.copy()
        if self.config.remember_target and target_label:
            keep |= b.labels == target_label
        view.labels = np.where(keep, b.labels, 0).astype(np.int32)
        view.camera_position = b.camera_position
        view.segmentation_source = b.segmentation_source
        index_objects(view, target_label)
        return view
