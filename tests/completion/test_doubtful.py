"""AgentConfig.completion_obstacle_threshold: completed voxels the network is not sure of are
marked doubtful in the belief; the planner neither counts them as obstacles nor plans the
primitives on them."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.completion.completer import BeliefCompleter
from cluttersearch.mapping.belief import Belief, integrate
from cluttersearch.types import Segmentation
from tests.memory.test_memory import BOX, GRID, frame


class GradedNetwork:
    """Probabilities 0.99 in the first quarter of each object grid along x, 0.9 in the second
    quarter, 0 elsewhere: completion at 0.85 fills the first half, sure above 0.95 only the
    first quarter."""

    def __init__(self, n):
        self.side = n

    def probabilities(self, partial, free):
        out = np.zeros(partial.shape, np.float32)
        q = partial.shape[1] // 4
        out[:, :q] = 0.99
        out[:, q:2 * q] = 0.9
        return out

    def complete(self, partial, free, threshold):
        from cluttersearch.completion.infer import enforce_constraints

        return enforce_constraints(self.probabilities(partial, free) >= threshold, partial, free)


def _completed(obstacle_threshold):
    completer = BeliefCompleter(obstacle_threshold=obstacle_threshold)
    completer.network = GradedNetwork(completer.n)
    observation = frame(BOX)
    belief = integrate(Belief(GRID), observation,
                       Segmentation(observation.ground_truth_labels, "oracle"))
    completer.complete(belief, observation, Segmentation(observation.ground_truth_labels,
                                                         "oracle"))
    return belief


def test_doubtful_voxels_are_the_completed_ones_below_the_obstacle_threshold():
    plain, graded = _completed(None), _completed(0.95)
    assert np.array_equal(plain.completed, graded.completed)  # the same completion
    assert not plain.doubtful.any()
    assert graded.doubtful.any() and not (graded.doubtful & ~graded.completed).any()
    sure = graded.completed & ~graded.doubtful
    assert sure.any()
    # the sure voxels lie toward the grid's low x end, the doubtful ones beyond them
    x = np.nonzero(graded.completed)[0]
    assert np.nonzero(sure)[0].min() == x.min() and np.nonzero(graded.doubtful)[0].max() == x.max()


def test_an_obstacle_threshold_below_the_completion_threshold_is_refused():
    with pytest.raises(ValueError, match="obstacle threshold 0.5"):
        BeliefCompleter(obstacle_threshold=0.5)


def test_the_planner_leaves_doubtful_voxels_out_of_its_obstacles():
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    belief = _completed(0.95)
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    obstacles = planner._obstacles_except(belief, 99)  # every object's voxels
    assert not obstacles[belief.doubtful].any()
    assert obstacles[belief.completed & ~belief.doubtful].all()
    assert obstacles[(belief.labels > 0) & ~belief.completed].all()


def test_the_prisms_leave_doubtful_voxels_out():
    from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
    from cluttersearch.robot.model import dual_iiwa7
    from cluttersearch.world.scene import Workspace

    belief = _completed(0.95)
    planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
    voxels = belief.object_voxels[1]
    kept = planner._prism_voxels(belief, voxels)
    assert len(kept) == len(voxels) - int(belief.doubtful[tuple(voxels.T)].sum()) < len(voxels)
    plain = _completed(None)
    assert len(planner._prism_voxels(plain, plain.object_voxels[1])) == len(
        plain.object_voxels[1])
