"""The `cluttersearch` command: demo, run, view, config, experiment, paper, benchmark,
reproduce, compare, scene, robot, target, segment, completion. One module per group of
commands; `parser.py` builds the parser."""

from __future__ import annotations

import logging
import os
import sys

os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")

from .campaigns import (  # noqa: E402
    cmd_benchmark,
    cmd_compare,
    cmd_config,
    cmd_experiment,
    cmd_paper,
    cmd_reproduce,
)
from .completion import (  # noqa: E402
    cmd_completion_eval,
    cmd_completion_ship,
    cmd_make_data,
    cmd_scene_data,
    cmd_train,
)
from .episode import _format_step, _run, cmd_view  # noqa: E402, F401
from .parser import BENCHMARK_NAMES, EXAMPLES, RAY_MODES, build_parser  # noqa: E402, F401
from .scenes import (  # noqa: E402
    cmd_robot_reach,
    cmd_scene_check,
    cmd_scene_generate,
    cmd_scene_render,
    cmd_target_hue,
)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.command == "demo":
        return _run(args, overview=True)
    if args.command == "run":
        return _run(args, overview=args.overview, record_path=args.record,
                    save_belief=args.save_belief)
    if args.command == "view":
        return cmd_view(args.recording, args.summary)
    if args.command == "config":
        return cmd_config(args.json)
    if args.command == "robot":
        return cmd_robot_reach(args.scene, args.out, args.json, args.step)
    if args.command == "target":
        return cmd_target_hue(args.image, args.box, args.json)
    if args.command == "experiment":
        return cmd_experiment(args)
    if args.command == "paper":
        return cmd_paper(args)
    if args.command == "reproduce":
        return cmd_reproduce(args)
    if args.command == "benchmark":
        return cmd_benchmark(args)
    if args.command == "compare":
        return cmd_compare(args.configs, args.reference, args.json)
    if args.command == "segment":
        from ..experiments.segment_eval import run_cli
        from ..world.scene import SceneError, builtin_scene_dir

        paths = args.scenes or sorted(str(p) for p in builtin_scene_dir().glob("*.toml"))
        try:
            return run_cli(paths, args.seeds, args.random, args.json, args.segmenter)
        except SceneError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    if args.command == "completion":
        if args.completion_command == "train":
            return cmd_train(args)
        if args.completion_command == "eval":
            return cmd_completion_eval(args)
        if args.completion_command == "ship":
            return cmd_completion_ship(args)
        if args.completion_command == "scene-data":
            return cmd_scene_data(args)
        return cmd_make_data(args)
    if args.command == "scene":
        if args.scene_command == "check":
            return cmd_scene_check(args.paths, simulate=not args.no_simulate)
        if args.scene_command == "generate":
            return cmd_scene_generate(args.count, args.density, args.seed, args.out,
                                      args.palette, args.distractors)
        return cmd_scene_render(args.path, args.out, args.seed, args.renderer)
    return 2
