"""Completers fill in each object's hidden geometry in the belief. Every completer implements
:class:`Completer` and is registered by name in COMPLETERS (the names `registry.AgentSpec`
takes), so a new one (another network, a primitive fit) is one entry here and an agent spec.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..mapping.belief import Belief
from ..types import Observation, Segmentation


class Completer(Protocol):
    def complete(self, belief: Belief, observation: Observation, segmentation: Segmentation,
                 free: np.ndarray | None = None) -> dict[int, int]:
        """Mark the voxels it infers occupied in belief (belief.completed, belief.labels,
        belief.object_voxels), in place; returns segment label -> voxels added. free: (nx,
        ny, nz) bool, space it may not fill (this frame's free space, with memory), or None
        for the belief's own."""
        ...


@dataclass(frozen=True)
class CompleterSettings:
    """What a completer may be built from (agent.AgentConfig's completion fields): model: an
    ONNX file or None for the shipped one; threshold: on the network output or None for
    infer.AGENT_THRESHOLD; obstacle_threshold: below it a completed voxel is doubtful
    (Belief.doubtful), None for never; max_depth: metres, completed voxels farther from their
    object's seen voxels are left out, None for none."""

    model: str | None = None
    threshold: float | None = None
    obstacle_threshold: float | None = None
    max_depth: float | None = None


def _network(settings: CompleterSettings) -> Completer:
    from .completer import BeliefCompleter

    kwargs = {} if settings.threshold is None else {"threshold": settings.threshold}
    kwargs["obstacle_threshold"] = settings.obstacle_threshold
    kwargs["max_depth"] = settings.max_depth
    if settings.model is None:
        return BeliefCompleter(**kwargs)
    return BeliefCompleter(settings.model, **kwargs)


def _truth(settings: CompleterSettings) -> Completer:
    from .truth import TruthCompleter

    return TruthCompleter()


COMPLETERS: dict[str, Callable[[CompleterSettings], Completer | None]] = {
    "none": lambda settings: None,
    "network": _network,  # the completion network (completer.BeliefCompleter)
    "truth": _truth,  # the simulator's true shapes (a reference: truth.TruthCompleter)
}


def make_completer(name: str, settings: CompleterSettings) -> Completer | None:
    """The completer registered as name (None for "none")."""
    if name not in COMPLETERS:
        raise ValueError(f"unknown completer {name!r} (available: {', '.join(COMPLETERS)})")
    return COMPLETERS[name](settings)
