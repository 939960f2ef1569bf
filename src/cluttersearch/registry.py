"""The registry of agents: which stages each named agent uses (`AgentSpec`), importable
without the pipeline (the command line reads its choices from here). The stages themselves
are composed in `cluttersearch.agent`.
"""

from __future__ import annotations

from dataclasses import dataclass

COMPLETERS = ("none", "network", "truth")


@dataclass(frozen=True)
class AgentSpec:
    """Which stages an agent uses. completion: "none", "network" (the completion network
    fills in each object's hidden geometry) or "truth" (the simulator's true shapes).
    memory: the belief lasts the episode (memory/). target_oracle: the information term
    counts only hidden voxels that hold the true target (simulator truth)."""

    name: str
    description: str
    completion: str = "none"
    memory: bool = False
    target_oracle: bool = False

    def __post_init__(self) -> None:
        if self.completion not in COMPLETERS:
            raise ValueError(f"agent {self.name!r}: completion {self.completion!r} is not one "
                             f"of {COMPLETERS}")

    @property
    def uses_simulator_truth(self) -> bool:
        return self.target_oracle or self.completion == "truth"


AGENT_SPECS: dict[str, AgentSpec] = {spec.name: spec for spec in (
    AgentSpec("baseline", "no shape completion, no memory (the paper's baseline)"),
    AgentSpec("memory", "the baseline with volumetric memory", memory=True),
    AgentSpec("completion", "the baseline with shape completion (free-space network)",
              completion="network"),
    AgentSpec("full", "shape completion and volumetric memory (the paper's system)",
              completion="network", memory=True),
    AgentSpec("oracle-shape", "reference (simulator truth): the full system with each "
              "segment's true geometry in place of the network's completion",
              completion="truth", memory=True),
    AgentSpec("oracle-target", "reference (simulator truth): the baseline told where the "
              "target is; information counts only hidden space holding the target",
              target_oracle=True),
)}
AGENTS = tuple(AGENT_SPECS)


class AgentNotAvailable(ValueError):
    pass


def check_agent_name(name: str) -> AgentSpec:
    if name in AGENT_SPECS:
        return AGENT_SPECS[name]
    raise AgentNotAvailable(f"unknown agent {name!r} (available: {', '.join(AGENTS)})")
