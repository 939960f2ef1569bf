"""The sweep term: hidden space a candidate drags its object (or strokes the hand) through."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.belief import Belief
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.mapping.shadows import Shadows
from cluttersearch.planning import reward
from cluttersearch.planning.primitives import Candidate

GRID = VoxelGrid.over_box((-0.3, -0.3, 0.0), (0.3, 0.3, 0.3), 0.01)


def _index(x: float, y: float) -> tuple[int, int]:
    return int(np.floor((x + 0.3) / 0.01)), int(np.floor((y + 0.3) / 0.01))


def _scene(shadow_at: tuple[float, float], occluder: int) -> reward.SceneContext:
    """A 4 x 4 cm object (label 1) at the origin and a 6 x 6 x 8 cm block of hidden space
    centred at shadow_at (metres), blamed on `occluder`, plus hidden space 20 cm up."""
    belief = Belief(GRID)
    i, j = _index(0.0, 0.0)
    box = np.array([(a, b, c) for a in range(i - 2, i + 2) for b in range(j - 2, j + 2)
                    for c in range(0, 8)])
    belief.labels[tuple(box.T)] = 1
    belief.observed[tuple(box.T)] = True
    belief.log_odds[tuple(box.T)] = 5.0
    belief.object_voxels = {1: box}
    si, sj = _index(*shadow_at)
    hidden = [(a, b, c) for a in range(si - 3, si + 3) for b in range(sj - 3, sj + 3)
              for c in range(0, 8)]
    hidden += [(a, b, 25) for a in range(si - 3, si + 3) for b in range(sj - 3, sj + 3)]
    voxels = np.array(hidden, np.int64)
    shadows = Shadows(voxels, np.full(len(voxels), occluder, np.int32))
    return reward.SceneContext(belief, shadows, np.eye(4), np.eye(3), 1, 1, np.zeros((0, 3)),
                               np.zeros(0, np.int32), GRID.centers(voxels), np.zeros(0, bool),
                               {1: np.zeros(3)})


def _slide(goal_xy: tuple[float, float]) -> Candidate:
    T = np.eye(4)
    T[:2, 3] = goal_xy
    return Candidate("slide", 1, T, [], {"grasp": [0.0, 0.0, 0.04], "goal": list(goal_xy)},
                     np.eye(4), True, np.zeros(2))


def test_a_slide_through_hidden_space_costs_its_hidden_voxels_below_the_ball_height():
    ctx = _scene((0.15, 0.0), occluder=2)
    through = reward.sweep(ctx, _slide((0.20, 0.0)))
    away = reward.sweep(ctx, _slide((-0.20, 0.0)))
    assert away == 0
    assert through == 6 * 6 * 8  # the block below SWEEP_HEIGHT; the layer 20 cm up is not
    terms = reward.combine(0, 0, 0, 0, reward.WEIGHTS, through, -1.0)
    assert terms.sweep == through and terms.total == -through


def test_the_object_s_own_shadow_beside_it_is_its_back_not_hidden_space_at_risk():
    own = _scene((0.035, 0.0), occluder=1)  # within OWN_DEPTH of it
    other = _scene((0.035, 0.0), occluder=2)
    assert reward.sweep(own, _slide((0.20, 0.0))) == 0
    assert reward.sweep(other, _slide((0.20, 0.0))) > 0


def test_a_push_s_stroke_counts_where_the_hand_runs():
    ctx = _scene((-0.15, 0.0), occluder=2)  # behind the object along +x: the hand starts there
    push = Candidate("push", 1, np.eye(4), [], {"start": [-0.2, 0.0, 0.05],
                                                "direction_deg": 0.0, "steps": 10,
                                                "step_m": 0.015}, np.eye(4), False, np.zeros(2))
    assert reward.sweep(ctx, push) > 0
    ctx_far = _scene((0.0, 0.2), occluder=2)
    assert reward.sweep(ctx_far, push) == 0


def _completed_scene(at: tuple[float, float], label: int) -> reward.SceneContext:
    """_scene's object, no shadow voxels, and a 6 x 6 x 8 cm block of completed voxels of
    object `label` centred at `at` (metres)."""
    ctx = _scene((0.0, 0.0), occluder=1)
    belief = ctx.belief
    si, sj = _index(*at)
    block = np.array([(a, b, c) for a in range(si - 3, si + 3) for b in range(sj - 3, sj + 3)
                      for c in range(0, 8)], np.int64)
    belief.labels[tuple(block.T)] = label
    belief.completed[tuple(block.T)] = True
    belief.object_voxels[label] = np.concatenate([belief.object_voxels.get(label, block[:0]),
                                                  block])
    empty = np.zeros((0, 3), np.int64)
    return reward.SceneContext(belief, Shadows(empty, np.zeros(0, np.int32)), np.eye(4),
                               np.eye(3), 1, 1, np.zeros((0, 3)), np.zeros(0, np.int32),
                               np.zeros((0, 3)), np.zeros(0, bool), {1: np.zeros(3)})


def test_with_sweep_completed_a_neighbour_s_completed_back_is_hidden_space_at_risk():
    ctx = _completed_scene((0.15, 0.0), label=2)
    assert reward.sweep(ctx, _slide((0.20, 0.0))) == 0  # shadows only: completed is not hidden
    ctx = _completed_scene((0.15, 0.0), label=2)
    ctx.sweep_completed = True
    assert reward.sweep(ctx, _slide((0.20, 0.0))) == 6 * 6 * 8
    assert reward.sweep(ctx, _slide((-0.20, 0.0))) == 0


def test_with_sweep_completed_the_object_s_own_completed_back_beside_it_is_left_out():
    own = _completed_scene((0.035, 0.0), label=1)
    own.sweep_completed = True
    other = _completed_scene((0.035, 0.0), label=2)
    other.sweep_completed = True
    assert reward.sweep(own, _slide((0.20, 0.0))) == 0
    assert reward.sweep(other, _slide((0.20, 0.0))) > 0
