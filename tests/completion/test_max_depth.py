"""AgentConfig.completion_max_depth: completed voxels farther than it from every seen voxel
of their object are left out of the belief (they stay hidden space)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from cluttersearch.completion.completer import BeliefCompleter, within_depth
from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.types import Segmentation
from tests.memory.test_memory import BOX, GRID, frame


def within_depth_reference(completed, partial, pitches, max_depth):
    """Voxel by voxel: the nearest seen voxel's centre, by brute force."""
    out = np.zeros_like(completed)
    for b, pitch in enumerate(pitches):
        seen = np.argwhere(partial[b])
        for index in np.argwhere(completed[b]):
            if len(seen) and np.min(np.linalg.norm(seen - index, axis=1)) * pitch <= max_depth:
                out[b][tuple(index)] = True
    return out


def test_within_depth_matches_the_brute_force_reference():
    rng = np.random.default_rng(0)
    partial = rng.random((3, 10, 10, 10)) < 0.02
    partial[2] = False  # a grid with nothing seen keeps nothing
    completed = partial | (rng.random((3, 10, 10, 10)) < 0.3)
    pitches = [0.01, 0.004, 0.02]
    for depth in (0.005, 0.02, 0.05):
        fast = within_depth(completed, partial, pitches, depth)
        assert np.array_equal(fast, within_depth_reference(completed, partial, pitches, depth))
        assert not (fast & ~completed).any() and (fast | ~partial).all()  # seen voxels stay
    assert not within_depth(completed, partial, pitches, 0.05)[2].any()


class FillNetwork:
    """A stand-in network that fills every voxel it may."""

    def __init__(self, n):
        self.side = n

    def complete(self, partial, free, threshold):
        return np.ones_like(partial) & ~free | partial


def _completed(max_depth):
    completer = BeliefCompleter(max_depth=max_depth)
    completer.network = FillNetwork(completer.n)
    observation = frame(BOX)
    seg = Segmentation(observation.ground_truth_labels, "oracle")
    belief = integrate(Belief(GRID), observation, seg)
    seen = belief.labels == 1
    completer.complete(belief, observation, seg)
    return belief, seen


def test_completion_stays_within_the_depth_of_the_seen_voxels():
    whole, seen = _completed(None)
    cut, _ = _completed(0.03)
    assert cut.completed.sum() < whole.completed.sum()
    assert not (cut.completed & ~whole.completed).any()
    # every completed voxel lies within 3 cm (plus the two grids' voxel halves) of a seen one
    depth = ndimage.distance_transform_edt(~seen) * GRID.voxel_size
    assert depth[cut.completed].max() <= 0.03 + GRID.voxel_size
    assert depth[whole.completed].max() > 0.05
    assert len(cut.object_voxels[1]) == int((cut.labels == 1).sum())  # the object's voxels


def test_a_depth_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="max depth 0"):
        BeliefCompleter(max_depth=0.0)
