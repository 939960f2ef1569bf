"""The completer registry: the names agent specs take are the completers registered, and each
builds what it says."""

from __future__ import annotations

import pytest

from cluttersearch.completion.registry import COMPLETERS, CompleterSettings, make_completer


def test_the_agents_completer_names_are_the_registered_ones():
    from cluttersearch import registry

    assert set(registry.COMPLETERS) == set(COMPLETERS)
    assert {spec.completion for spec in registry.AGENT_SPECS.values()} <= set(COMPLETERS)


def test_each_registered_completer_is_built_by_name():
    from cluttersearch.completion.completer import BeliefCompleter
    from cluttersearch.completion.infer import AGENT_THRESHOLD
    from cluttersearch.completion.truth import TruthCompleter

    assert make_completer("none", CompleterSettings()) is None
    assert isinstance(make_completer("truth", CompleterSettings()), TruthCompleter)
    network = make_completer("network", CompleterSettings(threshold=0.7))
    assert isinstance(network, BeliefCompleter) and network.threshold == 0.7
    assert make_completer("network", CompleterSettings()).threshold == AGENT_THRESHOLD
    with pytest.raises(ValueError, match="unknown completer 'voxnet'.*none, network, truth"):
        make_completer("voxnet", CompleterSettings())


def test_the_truth_completers_object_choice_and_voxels_match_the_plain_forms():
    """oracle-shape's counting: each segment's most shown object (the lowest on a tie) as
    per-segment np.bincount(...).argmax(), and distinct voxels in row order as
    np.unique(axis=0) of those inside the grid."""
    import numpy as np

    from cluttersearch.completion.truth import _most_shown
    from cluttersearch.mapping.grid import VoxelGrid

    rng = np.random.default_rng(5)
    labels = rng.integers(0, 7, (40, 50))
    truth = rng.integers(0, 5, (40, 50))
    truth[labels == 6] = 0  # a segment that shows no object
    labels[0, :4], truth[0, :4] = 9, [1, 2, 2, 1]  # a tie: the lower object
    plain = {}
    for k in range(1, 10):
        shown = truth[(labels == k) & (truth > 0)]
        if len(shown):
            plain[k] = int(np.bincount(shown).argmax())
    assert _most_shown(labels, truth) == plain and plain[9] == 1 and 6 not in plain
    assert _most_shown(np.zeros((3, 3), int), truth[:3, :3]) == {}
    grid = VoxelGrid.over_box((0.0, 0.0, 0.0), (0.1, 0.1, 0.05), 0.01)
    index = grid.index_of(rng.uniform(-0.02, 0.12, (400, 3)))
    inside = index[grid.inside(index)]
    fast = np.column_stack(np.unravel_index(
        np.unique(np.ravel_multi_index(tuple(inside.T), grid.shape)), grid.shape))
    assert np.array_equal(fast, np.unique(index, axis=0)[grid.inside(np.unique(index, axis=0))])
