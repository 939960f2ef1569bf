"""Per agent and scene, the mechanism counters of the steps whose frame shows no target
(experiments/mechanisms.py), from a campaign's records: how much of the hidden target the
selectable shadow holds, how much completion claims, how strongly the shadows point at the
object hiding it, and how often the step moved that object. How docs/results.md explains the
scenes where completion needs more actions.

    python tools/mechanism_table.py runs/mech-c2 [--scenes C1 C2] [--first]

--first: only each episode's first hidden step (the first frame, before any action).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cluttersearch.experiments.compare import load_episodes

KEYS = ("target_shadow_share", "target_completed_share", "target_occluder_share",
        "acted_on_target_occluder")


def rows(root: Path, scenes: list[str] | None, first: bool) -> list[str]:
    out = ["| agent | scene | episodes | mean actions | hidden steps | in shadow | completed | "
           "occluder's share of shadow | moved the occluder |", "|---" * 9 + "|"]
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        by_scene: dict[str, list[dict]] = {}
        for (scene, _seed), record in load_episodes(folder).items():
            by_scene.setdefault(scene, []).append(record)
        for scene in sorted(by_scene):
            if scenes and scene not in scenes:
                continue
            records = by_scene[scene]
            values: dict[str, list[float]] = {k: [] for k in KEYS}
            steps = 0
            for record in records:
                hidden = [s["mechanisms"] for s in record["steps"]
                          if (s.get("mechanisms") or {}).get("target_shadow_share") is not None]
                for m in hidden[:1] if first else hidden:
                    steps += 1
                    for key in KEYS:
                        if m.get(key) is not None:
                            values[key].append(float(m[key]))
            mean = {k: (f"{np.mean(v):.2f}" if v else "-") for k, v in values.items()}
            actions = np.mean([r["actions"] for r in records])
            out.append(f"| {folder.name} | {scene} | {len(records)} | {actions:.1f} | {steps} | "
                       + " | ".join(mean[k] for k in KEYS) + " |")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--scenes", nargs="+", default=None)
    parser.add_argument("--first", action="store_true")
    args = parser.parse_args()
    print("\n".join(rows(args.root, args.scenes, args.first)))


if __name__ == "__main__":
    main()
