"""How the simulator renders and integrates: settings of the simulated world, not of the
method (a real robot has none of them). `AgentConfig.simulation` holds them so that one
config tree, `--set simulation.KEY=VALUE` and the records carry them; `world.sim.SimWorld`
reads them. No MuJoCo import here, so the agent's config does not pull in the simulator."""

from __future__ import annotations

from dataclasses import dataclass

FIRST_SETTLE = ("awake", "sleep")
"""SimulationConfig.first_settle's values."""


@dataclass(frozen=True)
class SimulationConfig:
    render_samples: int = 0
    """Multisample anti-aliasing of the head camera's colour image, samples per pixel
    (MuJoCo's offscreen `offsamples`); 0 (the default since 0.13.0): none, each pixel the
    colour of one surface, and a frame renders in about half the time; before, 4. The
    depth and ground-truth label images are the same either way. Recorded as
    `render_samples`."""
    noslip_iterations: int = 3
    """MuJoCo's noslip solver iterations after the main contact solve (0: none, a physics
    step about a fifth cheaper). 3 (the default): without it objects creep on development
    scenes (devd: 8 of 30 first settles ran to their time limit, objects came to rest up to
    6.4 mm from where they did; docs/benchmarks.md). Recorded as `noslip_iterations`."""
    first_settle: str = "sleep"
    """How the scene settles before the first frame: "sleep" (the default since 0.13.0:
    MuJoCo puts resting bodies to sleep as they come to rest, as after it; about 0.4 s less
    an episode) or "awake" (every body simulated at every step until the objects rest, the
    same start for physics "sleep" and "awake"; the default before). Recorded as
    `first_settle`."""

    def __post_init__(self) -> None:
        if self.render_samples < 0 or self.render_samples > 16:
            raise ValueError(f"SimulationConfig.render_samples {self.render_samples!r}: "
                             "expected 0 to 16 samples per pixel")
        if self.noslip_iterations < 0 or self.noslip_iterations > 100:
            raise ValueError(f"SimulationConfig.noslip_iterations {self.noslip_iterations!r}:"
                             " expected 0 to 100")
        if self.first_settle not in FIRST_SETTLE:
            raise ValueError(f"SimulationConfig.first_settle {self.first_settle!r}: expected "
                             f"one of {', '.join(FIRST_SETTLE)}")
