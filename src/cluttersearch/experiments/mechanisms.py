"""Mechanism counters: numbers that say how the belief fed a decision (evaluation only).

Each counter of `step_counters` reads the simulator's truth (the Observation's ground-truth
fields), so it exists only in simulation and never reaches the agent; episode.json labels
them `mechanisms` (docs/episode-format.md):
- `target_free_share`: the share of the true target's voxels the belief holds free (memory
  that wrongly remembers the ball's place as empty drives this up);
- `ghost_voxels`: voxels labelled with an object that lie more than one voxel from every
  object's true shape (remembered voxels of objects that moved);
- `shadow_unseen_share`: the share of the selectable shadow (above MIN_SHADOW_Z) blamed on
  objects this frame's segmentation does not show;
- `target_room_share`: the share of the true target's voxels inside the room the agent
  allows the target, on steps whose frame shows no target (mapping.target_room; None
  when the agent does not restrict its shadows so, or the target was detected): below 1,
  the agent has ruled out part of where the target is;
- `target_shadow_share`: the share of the true target's voxels inside the selectable shadow
  (unknown, above MIN_SHADOW_Z, blamed on an object), on steps whose frame shows no target
  (None otherwise): where the planner can look for it at all;
- `target_completed_share`: the share of the true target's voxels that shape completion marks
  occupied (as part of another object), on the same steps: completion's overreach into the
  ball's place, which takes it out of the shadow;
- `target_occluder_share`: on the same steps, the share of the selectable shadow blamed on
  the object that hides most of the target (the one whose shadow holds most of its shadowed
  voxels; 0 when none does), and `acted_on_target_occluder`: whether the step's action moves
  that object (None without an action or such an object): how strongly the shadows point at
  the right object, and whether the planner followed; `target_occluder_candidates`: the
  planner's scored candidates on that object by primitive ({} when it has none), which
  says whether it could have; `target_occluder_best_reward`: the highest reward (the
  planner's ranking: estimated, or exact once checked) among those candidates, and
  `chosen_reward`: the chosen action's exact reward: the occluder's best above the chosen
  one means its candidates ranked first and were infeasible, below it that the reward
  preferred another object; `target_occluder_best_terms` and `chosen_terms`: each weighted
  reward term of those two candidates (which term the ranking turned on);
- `target_moved_m` (set by the episode loop once the action has run): how far, metres, the
  action (its recovery included) moved the true target's centroid (None when it lifted
  it): a blocker's motion that carries the ball away shows here;
- `reward_spread`: for each weighted reward term, max - min over the step's scored
  candidates (which term decides the ranking).
`summarize_mechanisms` gives a campaign's totals: target Picks, those lifted, those aimed at
another object (the truth, at the time of the Pick), the pushes repeated on one object
(`repeated_pushes`, from the agent's own object ids), and the counters' means.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from ..planning.selection import MIN_SHADOW_Z

TERMS = ("information", "dispersion", "direction", "collision", "sweep")


def _truth_mask(grid, points_by_label) -> np.ndarray:
    """(nx, ny, nz) bool: voxels holding a point of any object's true shape."""
    mask = np.zeros(grid.shape, bool)
    for label in points_by_label:
        index = grid.index_of(points_by_label[label])
        index = index[grid.inside(index)]
        mask[tuple(index.T)] = True
    return mask


def grow_by_one(mask: np.ndarray) -> np.ndarray:
    """(nx, ny, nz) bool: the voxels of mask and their six face neighbours (scipy's
    binary_dilation with one iteration of its default structure, by array shifts)."""
    out = mask.copy()
    for axis in range(mask.ndim):
        n = mask.shape[axis]
        if n < 2:
            continue
        lo = [slice(None)] * mask.ndim
        hi = [slice(None)] * mask.ndim
        lo[axis], hi[axis] = slice(0, n - 1), slice(1, n)
        out[tuple(lo)] |= mask[tuple(hi)]
        out[tuple(hi)] |= mask[tuple(lo)]
    return out


def target_occluder(grid, shadows, selectable: np.ndarray, index: np.ndarray
                    ) -> tuple[int, float]:
    """(the segment label blamed for most selectable shadow voxels that hold the true target,
    0 when none; the share of the target's voxels in the selectable shadow). selectable: (S,)
    bool over shadows.voxels; index: (T, 3) int64 voxels of the true target."""
    blamed_on = np.zeros(grid.shape, np.int32)  # selectable shadow voxel -> its occluder
    if np.any(selectable):
        blamed_on[tuple(shadows.voxels[selectable].T)] = shadows.occluders[selectable]
    over_target = blamed_on[tuple(index.T)]
    if not np.any(over_target > 0):
        return 0, 0.0
    labels, counts = np.unique(over_target[over_target > 0], return_counts=True)
    return int(labels[np.argmax(counts)]), float(np.mean(over_target > 0))


def _weighted(reward, weights) -> dict[str, float]:
    """{term: weight * value} of one candidate's RewardTerms (TERMS; older weights without
    sweep give fewer)."""
    return {term: w * getattr(reward, term) for term, w in zip(TERMS, weights, strict=False)}


def weighted_terms(reward, weights) -> dict[str, float]:
    """_weighted, rounded for the record."""
    return {term: round(float(v), 4) for term, v in _weighted(reward, weights).items()}


def target_displacement(before, after) -> float | None:
    """Metres between the true target's centroids in two Observations (None without the
    simulator's truth in either)."""
    a, b = before.ground_truth_target_points, after.ground_truth_target_points
    if a is None or b is None or not len(a) or not len(b):
        return None
    return round(float(np.linalg.norm(np.mean(b, axis=0) - np.mean(a, axis=0))), 4)


def step_counters(decision, observation, weights) -> dict[str, Any] | None:
    """The counters of one decision (module docstring); None without the simulator's truth."""
    truth_target = observation.ground_truth_target_points
    truth_objects = observation.ground_truth_object_points
    if truth_target is None or truth_objects is None:
        return None
    belief, shadows = decision.belief, decision.shadows
    grid = belief.grid
    index = grid.index_of(truth_target)
    index = np.unique(index[grid.inside(index)], axis=0)
    free = belief.free
    target_free = float(np.mean(free[tuple(index.T)])) if len(index) else 0.0
    near = grow_by_one(_truth_mask(grid, truth_objects))
    ghosts = int(np.count_nonzero((belief.labels > 0) & ~near))
    hidden = not getattr(getattr(decision, "target", None), "label", 0)
    unseen = 0.0
    selectable = np.zeros(0, bool)
    if len(shadows.voxels):
        z = grid.centers(shadows.voxels)[:, 2]
        selectable = (z >= MIN_SHADOW_Z) & (shadows.occluders > 0)
        if np.any(selectable):
            shown = set(decision.segmentation.segment_ids)
            blamed = shadows.occluders[selectable]
            unseen = float(np.mean(~np.isin(blamed, list(shown))))
    spread = {}
    scored = decision.plan.candidates
    if scored:
        per_candidate = [_weighted(s.reward, weights) for s in scored]
        for term in per_candidate[0]:
            values = [terms[term] for terms in per_candidate]
            spread[term] = round(float(max(values) - min(values)), 4)
    in_shadow = completed = occluder_share = acted = on_occluder = None
    occluder_best = chosen = best_terms = chosen_terms = None
    if hidden and len(index):
        occluder, in_shadow = target_occluder(grid, shadows, selectable, index)
        in_shadow = round(in_shadow, 4)
        completed = round(float(np.mean(belief.completed[tuple(index.T)])), 4)
        occluder_share = 0.0
        if occluder:
            occluder_share = round(float(np.mean(shadows.occluders[selectable] == occluder)), 4)
            action = getattr(decision, "action", None)
            acted = None if action is None else bool(action.object_label == occluder)
            on_it = [c for c in scored if c.candidate.label == occluder]
            on_occluder = dict(Counter(c.candidate.primitive for c in on_it))
            if on_it:
                best = max(on_it, key=lambda c: c.reward.total)
                occluder_best = round(float(best.reward.total), 4)
                best_terms = weighted_terms(best.reward, weights)
            if action is not None:
                chosen = round(float(action.reward.total), 4)
                chosen_terms = weighted_terms(action.reward, weights)
    room = getattr(decision, "room", None)
    in_room = (round(float(np.mean(room[tuple(index.T)])), 4)
               if room is not None and len(index) and hidden else None)
    return {"target_free_share": round(target_free, 4), "ghost_voxels": ghosts,
            "shadow_unseen_share": round(unseen, 4), "target_room_share": in_room,
            "target_shadow_share": in_shadow, "target_completed_share": completed,
            "target_occluder_share": occluder_share, "acted_on_target_occluder": acted,
            "target_occluder_candidates": on_occluder,
            "target_occluder_best_reward": occluder_best, "chosen_reward": chosen,
            "target_occluder_best_terms": best_terms, "chosen_terms": chosen_terms,
            "reward_spread": spread}


def repeated_pushes(steps: list[dict[str, Any]]) -> int:
    """How many of an episode's steps are the third (or later) Push in a row of one object
    (by the agent's object id): pushes repeated without what the first two were for."""
    count = run = 0
    previous = None
    for step in steps:
        key = step.get("object_id") if step.get("primitive") == "push" else None
        run = run + 1 if key is not None and key == previous else 1
        previous = key
        count += key is not None and run >= 3
    return count


def summarize_mechanisms(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Totals over a campaign's records (module docstring)."""
    picks = lifted = at_other = 0
    sums: dict[str, list[float]] = {"target_free_share": [], "ghost_voxels": [],
                                    "shadow_unseen_share": [], "target_room_share": [],
                                    "target_shadow_share": [], "target_completed_share": [],
                                    "target_occluder_share": [],
                                    "acted_on_target_occluder": []}
    spreads: dict[str, list[float]] = {t: [] for t in TERMS}
    repeated = with_repeats = 0
    for record in records:
        steps = record.get("steps", []) or []
        runs = repeated_pushes(steps)
        repeated += runs
        with_repeats += runs > 0
        for step in steps:
            pick = step.get("target_pick")
            if pick:
                picks += 1
                lifted += bool(pick.get("lifted"))
                at_other += pick.get("aimed_at_target") is False
            m = step.get("mechanisms")
            if m:
                for key in sums:
                    if m.get(key) is not None:
                        sums[key].append(float(m[key]))
                for term, value in (m.get("reward_spread") or {}).items():
                    spreads[term].append(float(value))
    mean = {k: (round(float(np.mean(v)), 4) if v else None) for k, v in sums.items()}
    return {"target_picks": picks, "target_picks_lifted": lifted,
            "target_picks_aimed_at_another_object": at_other,
            "repeated_pushes": repeated, "episodes_with_repeated_pushes": with_repeats,
            "mean_per_step": mean,
            "median_reward_spread": {t: (round(float(np.median(v)), 4) if v else None)
                                     for t, v in spreads.items()}}
