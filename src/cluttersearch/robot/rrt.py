"""Seeded RRT-Connect (Kuffner and LaValle 2000) with random shortcutting, over callbacks.

The planner knows nothing of robots or voxels: it takes `valid(q) -> bool` and joint bounds,
in the style of pybullet-planning's `collision_fn`. Every random number comes from the
`numpy.random.Generator` it is given and it stops after a fixed number of samples, so the same
generator state gives the same path on any machine, however loaded.

Why not OMPL's RRTConnect, which this project used before: its Python bindings cannot seed a
planner (`ompl.util.RNG.setSeed` takes effect only before a process's first random number, and
ignores 0), and its planners and path simplifier stop on wall-clock time, so one trial seed
gave different approach paths from run to run, and a plan could fail on a slow or busy
machine (a CI run did: scene A, seed 0, "no feasible action").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Validity = Callable[[np.ndarray], bool]


@dataclass(frozen=True)
class RRTConfig:
    """Joint-space distances are Euclidean norms of joint differences, in radians."""

    range_rad: float = 0.6  # longest tree edge (OMPL's default for the iiwa: 2.8)
    check_step_rad: float = 0.05  # spacing of validity checks along an edge (OMPL's: 0.14)
    max_samples: int = 2000  # random samples before giving up
    shortcut_attempts: int = 60  # random shortcuts tried on a found path


def edge_states(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    """(n, D) states from a (excluded) to b (included), at most `step` apart."""
    n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
    t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
    return a + t * (b - a)


def motion_valid(a: np.ndarray, b: np.ndarray, valid: Validity, step: float) -> bool:
    """True when every state from a to b (a excluded), `step` apart, is valid."""
    return all(valid(q) for q in edge_states(a, b, step))


class _Tree:
    """Nodes (N, D) with parent indices; brute-force nearest neighbour."""

    def __init__(self, root: np.ndarray, capacity: int):
        self.nodes = np.empty((capacity, root.size))
        self.parent = np.full(capacity, -1, dtype=np.int64)
        self.nodes[0] = root
        self.size = 1

    def nearest(self, q: np.ndarray) -> int:
        d = self.nodes[: self.size] - q
        return int(np.argmin(np.einsum("nd,nd->n", d, d)))

    def add(self, q: np.ndarray, parent: int) -> int:
        if self.size == len(self.nodes):
            self.nodes = np.vstack([self.nodes, np.empty_like(self.nodes)])
            self.parent = np.concatenate([self.parent, np.full(len(self.parent), -1)])
        self.nodes[self.size] = q
        self.parent[self.size] = parent
        self.size += 1
        return self.size - 1

    def path_to_root(self, index: int) -> np.ndarray:
        out = []
        while index >= 0:
            out.append(self.nodes[index])
            index = int(self.parent[index])
        return np.array(out)


_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


def _extend(tree: _Tree, q: np.ndarray, valid: Validity, cfg: RRTConfig) -> tuple[int, int]:
    """One step of at most range_rad from the nearest node toward q -> (status, node)."""
    near = tree.nearest(q)
    delta = q - tree.nodes[near]
    dist = float(np.linalg.norm(delta))
    reached = dist <= cfg.range_rad
    q_new = q if reached else tree.nodes[near] + delta * (cfg.range_rad / dist)
    if not motion_valid(tree.nodes[near], q_new, valid, cfg.check_step_rad):
        return _TRAPPED, near
    node = tree.add(q_new.copy(), near)
    return (_REACHED if reached else _ADVANCED), node


def rrt_connect(start: np.ndarray, goal: np.ndarray, valid: Validity, lower: np.ndarray,
                upper: np.ndarray, rng: np.random.Generator,
                config: RRTConfig | None = None) -> np.ndarray | None:
    """(N, D) path with path[0] = start and path[-1] = goal, every edge valid at
    config.check_step_rad, or None when max_samples samples did not connect the trees.
    The straight line is tried first; start and goal themselves are not checked."""
    config = config or RRTConfig()
    start = np.asarray(start, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    if motion_valid(start, goal, valid, config.check_step_rad):
        return np.array([start, goal])
    capacity = 2 * config.max_samples + 2
    tree_a, tree_b = _Tree(start, capacity), _Tree(goal, capacity)
    a_is_start = True
    for _ in range(config.max_samples):
        sample = rng.uniform(lower, upper)
        status, new = _extend(tree_a, sample, valid, config)
        if status != _TRAPPED:
            target = tree_a.nodes[new]
            status_b, node_b = _ADVANCED, -1
            while status_b == _ADVANCED:
                status_b, node_b = _extend(tree_b, target, valid, config)
            if status_b == _REACHED:
                half_a = tree_a.path_to_root(new)[::-1]  # root of a ... new
                half_b = tree_b.path_to_root(node_b)[1:]  # after the meeting node ... root of b
                path = np.vstack([half_a, half_b])
                return path if a_is_start else path[::-1].copy()
        tree_a, tree_b = tree_b, tree_a
        a_is_start = not a_is_start
    return None


def shortcut(path: np.ndarray, valid: Validity, rng: np.random.Generator,
             attempts: int, step: float) -> np.ndarray:
    """The path with random pairs of vertices joined directly where that edge is valid."""
    path = np.asarray(path, dtype=np.float64)
    for _ in range(attempts):
        if len(path) < 3:
            break
        i, j = np.sort(rng.choice(len(path), size=2, replace=False))
        if j - i < 2:
            continue
        if motion_valid(path[i], path[j], valid, step):
            path = np.vstack([path[: i + 1], path[j:]])
    return path
