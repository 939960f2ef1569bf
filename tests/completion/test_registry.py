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
