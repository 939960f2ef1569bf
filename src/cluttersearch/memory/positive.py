"""Positive memory: an object held in a stable grasp moves with the hand (paper section 4.3).

The authors tracked SIFT features to get the held object's change of pose; here the robot's
own forward kinematics gives it exactly: the hand's pose where the gripper closed on the object
and where it let go. A Pick of the target carries nothing in memory: when the next frame
comes, the pick did not lift it (the hand let go and went home, Action.recover), and memory
leaves it where the frame shows it (moving its voxels up with the hand put a ghost of the
target in the air). A pushed
object is not moved by memory: the next frame shows where it went, and its old voxels decay.
"""

from __future__ import annotations

import numpy as np

from ..mapping.belief import Belief
from ..types import Action


def held_interval(action: Action) -> tuple[int, int] | None:
    """(segment that closes the gripper on the object, segment that releases it) indices into
    action.segments, or None when the action sets nothing down: a Push holds nothing, and a
    Pick of the target that is followed by another frame did not retrieve it (the episode
    ends when it does), so the target was not carried."""
    labels = [segment.label for segment in action.segments]
    if "close" not in labels:
        return None
    close = labels.index("close")
    for k in range(close + 1, len(action.segments)):
        segment = action.segments[k]
        if segment.label == "release" or (segment.gripper_opening or 0.0) > 0.0:
            return close, k
    return None


def held_motion(action: Action, kinematics) -> np.ndarray | None:
    """(4, 4) world_from_world: the hand's change of pose while it held the object, from
    forward kinematics (kinematics: the acting arm's `robot.kinematics.RobotKinematics`) of
    the planned joint path; None for an action that holds nothing."""
    interval = held_interval(action)
    if interval is None:
        return None
    close, end = interval
    before = kinematics.tool_pose(action.segments[close].joint_path[-1])
    after = kinematics.tool_pose(action.segments[end].joint_path[-1])
    return after @ np.linalg.inv(before)


def move_object(belief: Belief, label: int, world_from_world: np.ndarray) -> int:
    """Move the sensed voxels of object `label` by a rigid motion (in place): the old voxels
    become unknown, the moved ones occupied with the same log-odds, label and `remembered`.
    Each voxel of the moved box takes the voxel it comes from (inverse mapping, no holes).
    Returns the number of voxels written at the new pose."""
    grid = belief.grid
    source = (belief.labels == label) & belief.sensed_occupied
    index = np.argwhere(source)
    if len(index) == 0:
        return 0
    log_odds = belief.log_odds.copy()
    belief.log_odds[source] = 0.0
    belief.observed[source] = False
    belief.labels[source] = 0
    belief.remembered[source] = False
    moved = grid.centers(index) @ world_from_world[:3, :3].T + world_from_world[:3, 3]
    lo = np.maximum(grid.index_of(moved.min(axis=0)[None])[0] - 1, 0)
    hi = np.minimum(grid.index_of(moved.max(axis=0)[None])[0] + 1, np.asarray(grid.shape) - 1)
    if np.any(hi < lo):
        return 0  # moved out of the grid
    axes = [np.arange(lo[a], hi[a] + 1) for a in range(3)]
    dest = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inverse = np.linalg.inv(world_from_world)
    back = grid.index_of(grid.centers(dest) @ inverse[:3, :3].T + inverse[:3, 3])
    ok = grid.inside(back)
    dest, back = dest[ok], back[ok]
    ok = source[tuple(back.T)]
    dest, back = dest[ok], back[ok]
    d = tuple(dest.T)
    belief.log_odds[d] = np.maximum(belief.log_odds[d], log_odds[tuple(back.T)])
    belief.observed[d] = True
    belief.labels[d] = label
    belief.remembered[d] = True
    return len(dest)
