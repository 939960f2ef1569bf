"""Per-agent figures of a campaign folder: successes, mean actions, target Picks (lifted, aimed
at another object, planned on a ball fit), failure reasons, pushes repeated on one object,
the actions by primitive and the episodes whose target left the workspace at a Push, why no
Pick of the visible target was feasible (records since 0.20.0), and the mechanism counters.

    python tools/dev_stats.py runs/dev/v2 [--against runs/dev/ref]

With --against, the agents both folders hold are paired episode by episode (same scene and
seed): successes each way (McNemar's exact p) and the mean difference in actions over the
episodes both succeeded in (paired t-test).
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np
from scipy import stats

from cluttersearch.experiments.compare import load_episodes
from cluttersearch.experiments.mechanisms import repeated_pushes

SHOVED_M = 0.05  # metres: a ball moved further than this by one action was shoved, not nudged


def _last_action(record: dict) -> str:
    """The last step's primitive, and which planner pass chose it (a failed episode's)."""
    step = record["steps"][-1]
    reason = step.get("plan_reason", "")
    how = ("other side" if "on their other side" in reason else
           "turned" if "pushes turned" in reason else
           "target" if step.get("object_is_target") else "")
    return f"{step['primitive']} ({how})" if how else step["primitive"]


def load(root: Path) -> dict[str, dict[tuple[str, int], dict]]:
    """agent -> (scene, seed) -> finished record, from ROOT/AGENT/SCENE/seedN/episode.json."""
    return {folder.name: load_episodes(folder) for folder in sorted(Path(root).iterdir())
            if folder.is_dir() and any(folder.glob("*/seed*/episode.json"))}


def describe(agent: str, records: dict) -> None:
    rs = list(records.values())
    ok = [r for r in rs if r["success"]]
    picks = [s for r in rs for s in r["steps"] if s["primitive"] == "pick"
             and s.get("object_is_target")]
    lifted = sum(1 for r in rs if r["success"])  # a success ends on a lifting target Pick
    tp = [s.get("target_pick") for s in picks if s.get("target_pick")]
    other = sum(p.get("aimed_at_target") is False for p in tp)
    reasons = Counter(r["failure"].split(" (")[0].split(":")[0] for r in rs if not r["success"])
    mech = [s["mechanisms"] for r in rs for s in r["steps"] if s.get("mechanisms")]
    print(f"{agent:14s} {len(ok)}/{len(rs)} successes, mean actions "
          f"{np.mean([r['actions'] for r in ok]):.2f}; target Picks {len(picks)}, "
          f"lifted {lifted} ({lifted / max(1, len(picks)):.0%}), aimed at another object "
          f"{other} of {len(tp)} recorded")
    if reasons:
        print(f"{'':14s} failures: {dict(reasons)}")
    repeats = [repeated_pushes(r["steps"]) for r in rs]
    print(f"{'':14s} pushes repeated (3rd or later in a row of one object): {sum(repeats)} "
          f"steps in {sum(v > 0 for v in repeats)} episodes")
    stalls = Counter(label for r in rs for label in r.get("stalled_segments", []))
    homes = Counter(s["parameters"].get("home_path") for r in rs for s in r["steps"]
                    if s["parameters"].get("home_path"))
    relaxed = sum("without the open-finger" in s.get("plan_reason", "") for r in rs
                  for s in r["steps"])
    pushed = sum("out of reach: pushed" in s.get("plan_reason", "") for r in rs
                 for s in r["steps"])
    turned = sum("pushes turned" in s.get("plan_reason", "") for r in rs for s in r["steps"])
    others = sum("on their other side" in s.get("plan_reason", "") for r in rs
                 for s in r["steps"])
    if relaxed or pushed or turned or others:
        print(f"{'':14s} planned without the contact checks {relaxed} times; out-of-reach "
              f"target pushed {pushed} times; turned pushes (no sideways one feasible) "
              f"{turned}, pushes on their other side (no clearer one feasible) {others} of "
              f"{sum(len(r['steps']) for r in rs)} steps")
    kinds = Counter(s["primitive"] for r in rs for s in r["steps"])
    in_view = sum(1 for r in rs for s in r["steps"] if not s.get("target_pick")
                  and s.get("mechanisms") and s["mechanisms"].get("target_shadow_share") is None)
    print(f"{'':14s} the target detected and not picked (a detection in the frame, the action "
          f"not a target Pick): {in_view} of {sum(kinds.values())} steps")
    unpicked = [(s["target_unpicked"], s["object"]) for r in rs for s in r["steps"]
                if s.get("target_unpicked") is not None]
    if unpicked:
        all_dropped = sum(u["dropped"] == u["grasps"] for u, _ in unpicked)
        kinds_why = Counter()
        for u, _ in unpicked:
            kinds_why.update(u["infeasible"])
        # JSON keys are strings: blockers as label -> weight
        named = [({int(k): v for k, v in (u.get("blockers") or {}).items()}, moved)
                 for u, moved in unpicked]
        on_blocker = sum(moved in b for b, moved in named)
        heaviest = sum(bool(b) and moved == max(b, key=b.get) for b, moved in named)
        print(f"{'':14s} no Pick of the visible target feasible on {len(unpicked)} steps: every "
              f"grasp dropped by the fingers' clearance on {all_dropped}; the others' "
              f"reasons {dict(kinds_why.most_common(5))}; blockers named on "
              f"{sum(bool(b) for b, _ in named)}, the action moved one on {on_blocker}, the "
              f"heaviest on {heaviest}")
        shoved = [(s.get("mechanisms") or {}).get("target_moved_m") for r in rs
                  for s in r["steps"] if s.get("target_unpicked") is not None]
        shoved = [d for d in shoved if d is not None]  # recorded since 0.21.0
        if shoved:
            print(f"{'':14s} on those steps the action moved the ball more than "
                  f"{SHOVED_M * 100:.0f} cm on {sum(d > SHOVED_M for d in shoved)} of "
                  f"{len(shoved)} (more than 15 cm on {sum(d > 0.15 for d in shoved)})")
    lost = sum(r.get("failure") == "target left the workspace" and bool(r["steps"])
               and r["steps"][-1]["primitive"] == "push" for r in rs)
    print(f"{'':14s} actions: {kinds['push']} Pushes, {kinds['slide']} Slides, {kinds['pick']} "
          f"Picks; the target out of the workspace at a Push in {lost} episodes "
          f"({100 * lost / max(1, kinds['push']):.1f} per 100 Pushes)")
    last = Counter(_last_action(r) for r in rs if r.get("failure") and r["steps"])
    if last:
        print(f"{'':14s} the last action of each failed episode: {dict(last)}")
    if stalls or homes:
        print(f"{'':14s} stall guard cut short: {dict(stalls)}; ways home: {dict(homes)}")
    if mech:
        free = np.mean([m["target_free_share"] for m in mech])
        ghosts = np.mean([m["ghost_voxels"] for m in mech])
        unseen = np.mean([m["shadow_unseen_share"] for m in mech])
        room = [m["target_room_share"] for m in mech if m.get("target_room_share") is not None]
        room_text = (f", target inside the room allowed it {np.mean(room):.3f} "
                     f"(min {np.min(room):.2f}, under 0.5 on {sum(v < 0.5 for v in room)} of "
                     f"{len(room)} hidden steps)" if room else "")
        print(f"{'':14s} per step: target believed free {free:.3f}, ghost voxels "
              f"{ghosts:.1f}, shadow blamed on unseen objects {unseen:.3f}{room_text}")
        hidden = [m for m in mech if m.get("target_occluder_candidates") is not None]
        if hidden:
            slideless = np.mean(["slide" not in m["target_occluder_candidates"]
                                 for m in hidden])
            acted = np.mean([bool(m.get("acted_on_target_occluder")) for m in hidden])
            print(f"{'':14s} hidden steps {len(hidden)}: the target's occluder without a "
                  f"Slide candidate {slideless:.2f}, moved {acted:.2f}")
            ranked = [m for m in hidden if m.get("target_occluder_best_reward") is not None
                      and m.get("chosen_reward") is not None
                      and not m.get("acted_on_target_occluder")]
            if ranked:
                above = sum(m["target_occluder_best_reward"] >= m["chosen_reward"]
                            for m in ranked)
                print(f"{'':14s} hidden steps that moved another object though the occluder "
                      f"had candidates: {len(ranked)}; its best candidate ranked above the "
                      f"chosen action (so infeasible) on {above}, below it on "
                      f"{len(ranked) - above}")
                below = [m for m in ranked if m.get("target_occluder_best_terms")
                         and m.get("chosen_terms")
                         and m["target_occluder_best_reward"] < m["chosen_reward"]]
                if below:  # which weighted term the ranking turned on (recorded since 0.21.0)
                    diffs = [{t: m["target_occluder_best_terms"][t] - v
                              for t, v in m["chosen_terms"].items()} for m in below]
                    gaps = {t: np.mean([d[t] for d in diffs]) for t in diffs[0]}
                    decided = Counter(min(d, key=d.get) for d in diffs)
                    print(f"{'':14s} where it ranked below ({len(below)}), the occluder's best "
                          "minus the chosen, per weighted term: "
                          + ", ".join(f"{t} {g:+.3f}" for t, g in gaps.items())
                          + "; the term most against it: "
                          + ", ".join(f"{t} {n}" for t, n in decided.most_common()))


def paired(a: dict, b: dict, label: str) -> None:
    keys = sorted(set(a) & set(b))
    only_a = sum(a[k]["success"] and not b[k]["success"] for k in keys)
    only_b = sum(b[k]["success"] and not a[k]["success"] for k in keys)
    both = [k for k in keys if a[k]["success"] and b[k]["success"]]
    diff = np.array([a[k]["actions"] - b[k]["actions"] for k in both], float)
    mc = stats.binomtest(min(only_a, only_b), only_a + only_b).pvalue if only_a + only_b else 1.0
    t = stats.ttest_rel([a[k]["actions"] for k in both], [b[k]["actions"] for k in both]
                        ).pvalue if len(both) > 1 and np.any(diff) else 1.0
    print(f"{label}: {len(keys)} paired; successes only here {only_a}, only there {only_b} "
          f"(McNemar p = {mc:.2f}); actions here - there over {len(both)} both solved: "
          f"{diff.mean():+.2f} (paired t p = {t:.2f})")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("root", type=Path)
    parser.add_argument("--against", type=Path, default=None)
    parser.add_argument("--pair", nargs=2, action="append", default=[], metavar=("A", "B"),
                        help="also pair agent A against agent B within ROOT")
    args = parser.parse_args()
    for root in (args.root, args.against):
        if root is not None and not root.is_dir():
            parser.error(f"{root}: no such campaign folder")
    runs = load(args.root)
    for agent, records in runs.items():
        describe(agent, records)
    for a, b in args.pair:
        if a in runs and b in runs:
            paired(runs[a], runs[b], f"{a} vs {b}")
    if args.against:
        ref = load(args.against)
        for agent in runs:
            if agent in ref:
                paired(runs[agent], ref[agent], f"{agent} vs {args.against}")


if __name__ == "__main__":
    main()
