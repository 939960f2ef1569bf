"""Decay of occupied voxels that a frame did not confirm (paper section 4.3).

V_t = alpha V_(t-1) + (1 - alpha) target, on the occupancy probability V of every voxel that
memory held occupied and the new frame did not hit. The authors' values (their code):
alpha = 0.1 for a voxel in the camera's view that the frame did not confirm (here: a ray of
the frame passed through it), alpha = 0.8 for a hidden one (behind what the frame saw, or
outside the image), target = 0.8 x the occupancy threshold, and a voxel is removed once
|V - target| < 0.2. From the clamped maximum 0.971 a hidden voxel is removed after 5 frames
without confirmation (0.971, 0.857, 0.765, 0.692, 0.634, 0.587) and a voxel seen through after
one. A removed voxel that the frame saw through becomes free (as seen); a hidden one becomes
unknown. Free voxels the frame does not see decay the same way toward the threshold itself
(`decay_free`, MemoryConfig.free_alpha_hidden), as the paper says of all unobserved space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mapping.belief import Belief, logit


@dataclass(frozen=True)
class DecayConfig:
    """The decay rates and removal rule (the authors' values; module docstring)."""

    alpha_visible: float = 0.1  # decay rate per frame of remembered voxels the frame sees through
    alpha_hidden: float = 0.8  # decay rate per frame of remembered voxels the frame cannot see
    target_fraction: float = 0.8  # decay target = target_fraction x occupancy threshold
    removal_band: float = 0.2  # removed once |V - target| < removal_band

    def __post_init__(self) -> None:
        for name in ("alpha_visible", "alpha_hidden"):
            value = getattr(self, name)
            if not 0.0 < value < 1.0:
                raise ValueError(f"memory decay {name} = {value}: must lie in (0, 1)")
        if not 0.0 < self.target_fraction <= 1.0:
            raise ValueError(f"memory decay target_fraction = {self.target_fraction}: must "
                             "lie in (0, 1]")
        if self.removal_band < 0.0:
            raise ValueError(f"memory decay removal_band = {self.removal_band}: must be >= 0")


def decay_step(probability: np.ndarray, alpha: float, target: float) -> np.ndarray:
    """One decay step of occupancy probabilities: alpha p + (1 - alpha) target."""
    return alpha * probability + (1.0 - alpha) * target


def decay_unconfirmed(belief: Belief, seen_through: np.ndarray, hidden: np.ndarray,
                      config: DecayConfig) -> tuple[int, int]:
    """Decay (in place) the voxels in seen_through and hidden ((nx, ny, nz) bool, disjoint);
    returns (voxels removed that were seen through, hidden voxels removed)."""
    s = belief.sensor
    target = config.target_fraction * s.occupancy_threshold
    removed = []
    for seen, mask, alpha in ((True, seen_through, config.alpha_visible),
                              (False, hidden, config.alpha_hidden)):
        index = np.flatnonzero(mask)
        lo = belief.log_odds.reshape(-1)
        p = decay_step(1.0 / (1.0 + np.exp(-lo[index].astype(np.float64))), alpha, target)
        gone = np.abs(p - target) < config.removal_band
        kept = index[~gone]
        lo[kept] = np.log(p[~gone] / (1.0 - p[~gone])).astype(np.float32)
        dropped = index[gone]
        if seen:
            lo[dropped] = logit(s.clamp_min)  # free, as this frame saw it
        else:
            lo[dropped] = 0.0
            belief.observed.reshape(-1)[dropped] = False  # unknown again
        belief.labels.reshape(-1)[dropped] = 0
        removed.append(len(dropped))
    return removed[0], removed[1]


def decay_free(belief: Belief, unseen_free: np.ndarray, alpha: float, band: float) -> int:
    """Decay (in place) the free voxels in unseen_free ((nx, ny, nz) bool) toward the
    occupancy threshold; those within `band` of it become unknown. Returns how many did."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"memory free_alpha_hidden = {alpha}: must lie in (0, 1)")
    threshold = belief.sensor.occupancy_threshold
    index = np.flatnonzero(unseen_free)
    lo = belief.log_odds.reshape(-1)
    p = decay_step(1.0 / (1.0 + np.exp(-lo[index].astype(np.float64))), alpha, threshold)
    gone = np.abs(p - threshold) < band
    kept = index[~gone]
    lo[kept] = np.log(p[~gone] / (1.0 - p[~gone])).astype(np.float32)
    dropped = index[gone]
    lo[dropped] = 0.0
    belief.observed.reshape(-1)[dropped] = False
    return int(len(dropped))
