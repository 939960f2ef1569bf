"""The command line's parser: every command, its options, help and examples."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..arguments import (
    at_least,
    between,
    count,
    finite,
    nonnegative,
    open_unit,
    out_dir,
    out_file,
)
from ..registry import AGENTS

AGENT_HELP = (f"agents: {', '.join(AGENTS)} (oracle-shape and oracle-target are references "
              "that use the simulator's truth)")
BENCHMARK_NAMES = ("random-v1", "random-v1-quick", "random-v2", "random-v2-quick",
                   "lookalike-v1")  # experiments.benchmark.BENCHMARKS (a test checks)
DEFAULT_WORKERS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
    os.cpu_count() or 1)
WORKERS_HELP = (f"episodes run in parallel, each in its own process (default: this machine's "
                f"{DEFAULT_WORKERS} cores)")
SET_HELP = ("set any agent setting, dotted as `cluttersearch config` lists them (repeat for "
            "more): --set target_room=0.8 --set planner.push_turn_deg=30")
RAY_MODES = ("per-point", "per-voxel")  # mapping.belief.RAY_MODES, without importing numba


@dataclass(frozen=True)
class Shortcut:
    """An option that sets one agent setting (the same as `--set KEY=VALUE`; absent, the
    setting keeps its default or the experiment file's value)."""

    flag: str
    key: str
    help: str
    kwargs: dict[str, Any] = field(default_factory=dict)


SHORTCUTS = (
    Shortcut("--segmenter", "segmenter", "scenecut (class-agnostic) or oracle (the simulator's "
             "segments)", {"choices": ("scenecut", "oracle")}),
    Shortcut("--completion-model", "completion_model", "ONNX weights for the completion and "
             "full agents (none: the shipped free-space model)", {"metavar": "FILE.onnx"}),
    Shortcut("--completion-threshold", "completion_threshold", "on the network output: a "
             "voxel is completed occupied above it (higher completes less)",
             {"type": open_unit, "metavar": "P"}),
    Shortcut("--pick-place", "planner.pick_place_non_targets", "the variant that also moves "
             "clutter by pick-and-place (otherwise only by Push and Slide, as in the paper)"),
    Shortcut("--sensed-prisms", "planner.sensed_prisms", "plan grasps and push contacts on each "
             "object's sensed voxels only (completed voxels still count as obstacles and known "
             "space)"),
    Shortcut("--rays", "sensor.rays", "per-point: the belief casts every depth pixel's ray "
             "(exact); per-voxel: one measured ray per distinct end voxel (5x faster "
             "integration, 0.4 %% fewer free voxels: docs/benchmarks.md)",
             {"choices": RAY_MODES}),
    Shortcut("--sweep-weight", "planner.sweep_weight", "the reward's weight per hidden voxel a "
             "candidate drags its object or the hand through (0 leaves the term out)",
             {"type": finite, "metavar": "W"}),
    Shortcut("--spare-target", "planner.spare_target", "when the target is visible but not "
             "graspable, never push or slide another object through its place"),
)
"""The options that set agent settings directly, on every command that takes --set."""
SHORTCUT_DEST = "setting:"


def _add_settings(p: argparse.ArgumentParser) -> None:
    """--set and every shortcut (their values reach `cli.episode._agent_config`)."""
    for cut in SHORTCUTS:
        kwargs = cut.kwargs or {"action": "store_const", "const": True}
        p.add_argument(cut.flag, dest=SHORTCUT_DEST + cut.key, default=None,
                       help=f"{cut.help}; sets {cut.key}", **kwargs)
    p.add_argument("--set", dest="settings", action="append", default=[],
                   metavar="KEY=VALUE", help=SET_HELP)


def shortcut_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The dotted settings the shortcut options given on the command line set."""
    return {key[len(SHORTCUT_DEST):]: value for key, value in vars(args).items()
            if key.startswith(SHORTCUT_DEST) and value is not None}



EXAMPLES: dict[tuple[str, ...], tuple[str, ...]] = {
    ("demo",): ("cluttersearch demo", "cluttersearch demo --scene A --agent full"),
    ("run",): ("cluttersearch run --scene D1 --agent full --seed 3 --out runs/d1-full",
               "cluttersearch run --scene my_scene.toml --record runs/mine.rrd --out runs/mine",
               "cluttersearch run --scene D1 --set target_room=0.6 --out runs/d1-room"),
    ("view",): ("cluttersearch view runs/mine.rrd", "cluttersearch view --summary runs/mine.rrd"),
    ("experiment",): (
        "cluttersearch experiment --scenes A D1 --agents baseline full --seeds 10 --out runs/e",
        "cluttersearch experiment --scenes runs/dev/scenes/*.toml --agents completion "
        "--seeds 2 --out runs/dev/c",
        "cluttersearch experiment --config exp.toml --set planner.push_turn_deg=30 --out runs/t"),
    ("config",): ("cluttersearch config", "cluttersearch config --json"),
    ("paper",): ("cluttersearch paper --out runs/paper",
                 "cluttersearch paper --report-only --out runs/paper"),
    ("benchmark",): ("cluttersearch benchmark --name random-v2-quick --out runs/quick",
                     "cluttersearch benchmark --name random-v2 --agents baseline full "
                     "--out runs/random-v2"),
    ("reproduce",): ("cluttersearch reproduce --quick --out runs/reproduce-quick",),
    ("compare",): ("cluttersearch compare base=runs/e/baseline full=runs/e/full",),
    ("scene", "check"): ("cluttersearch scene check my_scene.toml",
                         "cluttersearch scene check --no-simulate scenes/*.toml"),
    ("scene", "generate"): ("cluttersearch scene generate --count 10 --density dense --seed 8000 "
                            "--out runs/dev/scenes",
                            "cluttersearch scene generate --count 5 --density sparse "
                            "--distractors 2 --out runs/lookalikes"),
    ("scene", "render"): ("cluttersearch scene render D1 --out d1.png",),
    ("robot", "reach"): ("cluttersearch robot reach --out reach.png",),
    ("segment", "eval"): ("cluttersearch segment eval --scenes D1 D2 --seeds 3",),
    ("target", "hue"): ("cluttersearch target hue runs/mine/camera.png --box 300 200 340 240",),
    ("completion", "make-data"): ("cluttersearch completion make-data --out data/train.npz "
                                  "--examples 20",),
    ("completion", "train"): ("cluttersearch completion train --data data/train.npz "
                              "--out runs/net --steps 2000",),
    ("completion", "eval"): ("cluttersearch completion eval --model c runs/net/model.onnx "
                             "--set seen data/test.npz",),
    ("completion", "scene-data"): ("cluttersearch completion scene-data --out data/scenes.npz "
                                   "--scenes D1 D2 --seeds 4",),
    ("completion", "ship"): ("cluttersearch completion ship --run c=runs/c --run d=runs/d "
                             "--reference data/test.npz",),
}
"""Each command's examples, printed at the end of its help (tests parse every one)."""


def _add_examples(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> None:
    """End the help of each command in EXAMPLES with its examples."""
    if path in EXAMPLES:
        parser.formatter_class = argparse.RawDescriptionHelpFormatter
        parser.epilog = "examples:\n" + "\n".join(f"  {e}" for e in EXAMPLES[path])
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                _add_examples(child, (*path, name))


DESCRIPTION = ("Find and retrieve a target object hidden in tabletop clutter (Price, Jin, "
               "Berenson, ISRR 2019): demo, run, view, config, experiment, paper, benchmark, "
               "reproduce, compare, scene, robot, target, segment, completion.")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cluttersearch", description=DESCRIPTION)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_episode_commands(sub)
    _add_experiment(sub)
    _add_paper_and_benchmark(sub)
    _add_reproduce_and_compare(sub)
    _add_scene_commands(sub)
    _add_tool_commands(sub)
    _add_completion_commands(sub)
    _add_examples(parser)
    return parser


def _episode_args(p: argparse.ArgumentParser, scene_default: str | None = None) -> None:
    p.add_argument("--scene", default=scene_default, required=scene_default is None,
                   help="scene file or built-in scene name (A, B, C1-C3, D1-D3)")
    p.add_argument("--agent", default="baseline", help=AGENT_HELP)
    p.add_argument("--seed", type=nonnegative, default=0,
                   help="trial seed (jitter, noise, planner)")
    p.add_argument("--renderer", default="auto", choices=("auto", "opengl", "raycast"))
    p.add_argument("--depth-noise", default=None, choices=("kinect", "none"),
                   help="override the scene's depth noise model")
    _add_settings(p)


def _add_episode_commands(sub) -> None:
    """demo, run, config, view."""
    demo = sub.add_parser("demo", help="run the baseline agent on scene D1 with seed 0")
    _episode_args(demo, "D1")
    demo.add_argument("--out", type=out_dir, default=Path("runs/demo"))
    run = sub.add_parser("run", help="run one episode and write DIR/episode.json")
    _episode_args(run)
    run.add_argument("--out", type=out_dir, required=True, metavar="DIR",
                     help="writes DIR/episode.json")
    run.add_argument("--overview", action="store_true",
                     help="also write DIR/overview.png and DIR/strip.png (a top view per step)")
    run.add_argument("--save-belief", type=out_dir, default=None, metavar="DIR",
                     help="write each step's belief to DIR: stepNNN-belief.ply (occupied "
                     "voxels: object id, kind 0 seen / 1 completed / 2 remembered), "
                     "stepNNN-shadows.ply and, with pyoctomap ([bench]), stepNNN-belief.bt")
    run.add_argument("--record", type=out_file, default=None, metavar="FILE.rrd",
                     help="write a 3D recording of every step for the rerun viewer (needs "
                     "[viz])")
    cfg = sub.add_parser("config", help="every agent setting: its type, default and help "
                         "(what --set and an experiment file's [agent] table take)")
    cfg.add_argument("--json", action="store_true", help="the defaults and help as JSON")
    view = sub.add_parser("view", help="open a recording (run --record) in the rerun viewer")
    view.add_argument("recording", type=Path)
    view.add_argument("--summary", action="store_true",
                      help="print its steps and entities instead of opening the viewer")


def _add_experiment(sub) -> None:
    """experiment (an experiment file, or the options)."""
    exp = sub.add_parser("experiment", help="agents x scenes x seeds, resumable, with a "
                         "summary table")
    exp.add_argument("--config", type=Path, default=None, metavar="FILE.toml",
                     help="an experiment file: [campaign] agents, scenes, seeds, workers, out "
                     "and [agent] settings (docs/configuration.md); the options below "
                     "override it")
    exp.add_argument("--agents", nargs="+", default=None,
                     help=f"{AGENT_HELP}; default: baseline")
    exp.add_argument("--scenes", nargs="+", default=None,
                     help="scene files or built-in names; default: A B D1 D2 D3")
    exp.add_argument("--seeds", type=count, default=None, help="trial seeds 0..N-1; default 5")
    exp.add_argument("--workers", type=count, default=None, help=WORKERS_HELP)
    exp.add_argument("--backend", choices=("local", "ray"), default="local",
                     help="local: a process pool of --workers (default); ray: every episode a "
                     "Ray task (pip install 'cluttersearch[distributed]')")
    exp.add_argument("--address", default=None,
                     help="with --backend ray: join this Ray cluster (default: start Ray here "
                     "with --workers CPUs)")
    _add_settings(exp)
    exp.add_argument("--out", type=out_dir, default=None,
                     help="OUT/AGENT/SCENE/seedN/episode.json and OUT/summary.{json,md} "
                     "(required unless the experiment file names it)")


def _add_paper_and_benchmark(sub) -> None:
    """paper (table 1) and benchmark (random scenes)."""
    paper = sub.add_parser("paper", help="the paper's experiment: every agent (references "
                           "included) on the eight scenes; table 1, figure 7, H3-H6")
    paper.add_argument("--seeds", type=count, default=10, help="trial seeds 0..N-1 (paper: 10)")
    paper.add_argument("--agents", nargs="+", default=None,
                       help=f"{AGENT_HELP}; default: every one")
    paper.add_argument("--scenes", nargs="+", default=None, help="default: the eight scenes")
    paper.add_argument("--workers", type=count, default=DEFAULT_WORKERS, help=WORKERS_HELP)
    _add_settings(paper)
    paper.add_argument("--report-only", action="store_true",
                       help="run nothing: write the report from the episodes already there")
    paper.add_argument("--out", type=out_dir, default=Path("runs/paper"),
                       help="OUT/AGENT/SCENE/seedN/episode.json; OUT/table1.md, "
                       "OUT/hypotheses.md, OUT/figure7.png")
    bench = sub.add_parser("benchmark", help="a named random-scene benchmark: every agent on "
                           "its generated scenes; success and actions with 95 %% intervals, "
                           "paired tests")
    bench.add_argument("--name", default="random-v1",
                       help="random-v2 (100 sparse + 100 dense scenes, clutter kept out of the "
                       "target's colours), lookalike-v1 (50 + 50, two look-alikes each), "
                       "random-v1 (the first version); *-quick: 5 + 5")
    bench.add_argument("--agents", nargs="+", default=["baseline", "memory", "completion",
                                                       "full"],
                       help=f"{AGENT_HELP}; default: baseline memory completion full")
    bench.add_argument("--workers", type=count, default=DEFAULT_WORKERS, help=WORKERS_HELP)
    _add_settings(bench)
    bench.add_argument("--backend", default="local", choices=("local", "ray"))
    bench.add_argument("--address", default=None, help="a running Ray cluster to join")
    bench.add_argument("--report-only", action="store_true",
                       help="run nothing: write the report from the episodes already there")
    bench.add_argument("--out", type=out_dir, required=True,
                       help="OUT/scenes/*.toml, OUT/episodes/AGENT/SCENE/seed0, "
                       "OUT/benchmark.md, OUT/benchmark.json")


def _add_reproduce_and_compare(sub) -> None:
    """reproduce (every published figure) and compare (finished episodes)."""
    rep = sub.add_parser("reproduce", help="run (or read back) every campaign and evaluation "
                         "behind the published figures; write docs/results.md")
    rep.add_argument("--quick", action="store_true",
                     help="a small version of each part, in minutes (results in OUT/results.md)")
    rep.add_argument("--workers", type=count, default=DEFAULT_WORKERS, help=WORKERS_HELP)
    rep.add_argument("--out", type=out_dir, default=None,
                     help="default runs/reproduce (runs/reproduce-quick with --quick)")
    rep.add_argument("--results", type=out_file, default=None,
                     help="the results page (default docs/results.md; OUT/results.md with "
                     "--quick)")
    rep.add_argument("--benchmark-agents", nargs="+", default=None, metavar="AGENT",
                     help="run the random-scene benchmark with these agents only (default: "
                     "the plan's, every agent; the page names those left out)")
    cmp_ = sub.add_parser("compare", help="finished episodes of several configurations "
                          "against a reference: successes, mean actions, Welch's t-test")
    cmp_.add_argument("configs", nargs="+", metavar="LABEL=DIR",
                      help="DIR holds SCENE/seedN/episode.json, e.g. runs/exp/baseline")
    cmp_.add_argument("--reference", default=None, help="label to test against (default: "
                      "the first)")
    cmp_.add_argument("--json", type=out_file, default=None, help="also write every figure here")


def _add_scene_commands(sub) -> None:
    """scene check, generate, render."""
    scene = sub.add_parser("scene", help="scene files: check, generate, render")
    scene_sub = scene.add_subparsers(dest="scene_command", required=True)
    check = scene_sub.add_parser("check", help="validate scene files and check in simulation "
                                 "that each can be played")
    check.add_argument("paths", nargs="+")
    check.add_argument("--no-simulate", action="store_true",
                       help="only validate the files and their meshes (no simulation: the "
                       "target hidden, settling, reach and the target's colour unchecked)")
    generate = scene_sub.add_parser("generate", help="random scene files over the reachable "
                                    "table, each checked in simulation (target hidden, settles,"
                                    " reachable; dense: most objects touch)")
    generate.add_argument("--count", type=count, required=True)
    generate.add_argument("--density", choices=("sparse", "dense"), required=True)
    generate.add_argument("--seed", type=nonnegative, default=0, help="scene i uses seed SEED + i")
    generate.add_argument("--palette", choices=("v1", "v2"), default="v2",
                          help="v2 (default): clutter colours are kept out of the target's "
                          "colour band; v1: as random-v1 drew them (some pass for the target)")
    generate.add_argument("--distractors", type=nonnegative, default=0,
                          help="add this many objects in the target's colour band on purpose "
                          "(look-alikes, for a benchmark of robustness to them)")
    generate.add_argument("--out", type=out_dir, required=True, help="writes DENSITY-SEED.toml")
    render = scene_sub.add_parser("render", help="write the camera view and a top view")
    render.add_argument("path")
    render.add_argument("--out", type=out_file, required=True, metavar="FILE.png",
                        help="the picture to write (.png added when FILE has no suffix)")
    render.add_argument("--seed", type=nonnegative, default=0)
    render.add_argument("--renderer", default="auto", choices=("auto", "opengl", "raycast"))


def _add_tool_commands(sub) -> None:
    """robot reach, target hue, segment eval."""
    robot = sub.add_parser("robot", help="the robot model: reach")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True)
    reach = robot_sub.add_parser("reach", help="where the robot's hands reach, pointing down")
    reach.add_argument("--scene", default=None, help="scene whose robot to map (default: the "
                       "default robot)")
    reach.add_argument("--out", type=out_file, default=Path("runs/reach.png"), help="PNG map")
    reach.add_argument("--json", type=out_file, default=None, help="also write the fractions")
    reach.add_argument("--step", type=between(0.005, 0.5), default=0.05,
                       help="grid spacing, metres (0.005-0.5)")
    target = sub.add_parser("target", help="the target's colour: measure its hue band")
    target_sub = target.add_subparsers(dest="target_command", required=True)
    hue = target_sub.add_parser("hue", help="the hue band ([target] hue_range) of the target's "
                                "pixels in a box of a photo from your camera")
    hue.add_argument("image", type=Path, help="an RGB photo (PNG, JPEG) with the target in it")
    hue.add_argument("--box", type=int, nargs=4, required=True,
                     metavar=("X0", "Y0", "X1", "Y1"),
                     help="pixels around the target, x1 and y1 excluded (draw it on the ball)")
    hue.add_argument("--json", type=out_file, default=None, help="also write the band as JSON")
    segment = sub.add_parser("segment", help="segmentation tools: eval")
    segment_sub = segment.add_subparsers(dest="segment_command", required=True)
    ev = segment_sub.add_parser("eval", help="compare a segmenter with the ground truth")
    ev.add_argument("--scenes", nargs="*", default=None,
                    help="scene files (default: the built-in scenes)")
    ev.add_argument("--seeds", type=count, default=3, help="jitter seeds per scene")
    ev.add_argument("--random", type=nonnegative, default=0, help="random clutter scenes to add")
    ev.add_argument("--json", type=out_file, default=None,
                    help="write per-frame and overall figures")
    ev.add_argument("--segmenter", default="scenecut", choices=("scenecut", "oracle"))


def _add_completion_commands(sub) -> None:
    """completion make-data, train, eval, scene-data, ship."""
    completion = sub.add_parser("completion",
                                help="shape completion: make-data, train, eval, ship")
    completion_sub = completion.add_subparsers(dest="completion_command", required=True)
    make = completion_sub.add_parser("make-data", help="synthesize a completion dataset")
    make.add_argument("--out", type=out_file, required=True, help="output .npz file")
    make.add_argument("--objects", default="train", choices=("train", "test", "none"),
                      help="YCB set: the 12 training objects, the 8 unseen test objects, none")
    make.add_argument("--meshes", nargs="*", default=[], help="extra mesh files or YCB names")
    make.add_argument("--examples", type=count, default=20, help="examples per mesh")
    make.add_argument("--catalogue", type=nonnegative, default=0,
                      help="examples of random catalogue shapes (superquadrics and others)")
    make.add_argument("--occlusion", default="random",
                      choices=("random", "quadrant", "none", "clutter"),
                      help="random masks (training), one quadrant (benchmark), none "
                           "(unoccluded baseline), clutter (random neighbouring objects on a "
                           "table, as the agent sees them)")
    make.add_argument("--side", type=at_least(8, 256), default=32,
                      help="voxels per side of each example's grid (side^3)")
    make.add_argument("--seed", type=nonnegative, default=0)
    tr = completion_sub.add_parser("train", help="train a completion network (needs [train])")
    tr.add_argument("--data", type=Path, nargs="+", required=True,
                    help="datasets from make-data (several are trained on together)")
    tr.add_argument("--out", type=out_dir, required=True, help="run folder (checkpoint, export)")
    tr.add_argument("--variant", default="free", choices=("recgan", "free"))
    tr.add_argument("--steps", type=count, default=2000)
    tr.add_argument("--batch", type=count, default=8)
    tr.add_argument("--checkpoint-every", type=count, default=200)
    tr.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    tr.add_argument("--seed", type=nonnegative, default=0)
    tr.add_argument("--threads", type=count, default=2, help="PyTorch CPU threads")
    ce = completion_sub.add_parser("eval", help="Chamfer/IoU of models and baselines")
    ce.add_argument("--model", nargs=2, action="append", metavar=("NAME", "ONNX"), default=[],
                    help="a method to evaluate, e.g. --model c runs/c/model.onnx")
    ce.add_argument("--set", nargs=2, action="append", metavar=("NAME", "NPZ"), default=[],
                    help="a benchmark set, e.g. --set seen data/bench-seen.npz")
    ce.add_argument("--objects", nargs="*", default=[],
                    help="mesh files or YCB names: a quadrant-occluded set is synthesized from "
                         "them (--examples each, --seed) and evaluated as set 'objects'")
    ce.add_argument("--examples", type=count, default=10)
    ce.add_argument("--seed", type=nonnegative, default=3)
    ce.add_argument("--json", type=out_file, default=None)
    ce.add_argument("--plot", type=out_file, default=None, help="box plot PNG (log scale)")
    ce.add_argument("--threshold", type=open_unit, default=None,
                    help="on the network output (default 0.85, calibrated to the loss's 0.85 "
                    "weight: occupied when more likely than not; 0.5 is 3D-RecGAN's)")
    ce.add_argument("--constraints", action="store_true",
                    help="score the networks after the agent's constraints (observed voxels "
                    "kept, nothing in known free space) instead of their raw output")
    sd = completion_sub.add_parser(
        "scene-data", help="a benchmark of the agent's own network inputs: the first frame of "
        "simulated scenes, with the simulator's ground truth")
    sd.add_argument("--out", type=out_file, required=True, help="output .npz file")
    sd.add_argument("--scenes", nargs="+", default=None,
                    help="scene files or built-in names (default: A B D1 D2 D3, or none with "
                    "--random)")
    sd.add_argument("--seeds", type=count, default=5, help="jitter seeds 0..N-1 per scene")
    sd.add_argument("--random", type=nonnegative, default=0, metavar="N",
                    help="also N random clutter scenes (alternately dense and sparse; no unseen "
                    "test object), for training data")
    sd.add_argument("--random-seed", type=nonnegative, default=0, help="seed of the random scenes")
    sd.add_argument("--side", type=at_least(8, 256), default=32,
                    help="voxels per side of each example's grid (side^3)")
    sd.add_argument("--segmenter", default="scenecut", choices=("scenecut", "oracle"))
    sh = completion_sub.add_parser(
        "ship", help="copy trained runs into the package's weights, with model card and "
        "reference outputs")
    sh.add_argument("--run", action="append", default=[], required=True, metavar="KEY=DIR",
                    help="a=DIR (recgan, unoccluded), b=DIR (recgan, occluded), c=DIR (free), "
                    "d=DIR (free, occluded + clutter), e=DIR (recgan, occluded + clutter)")
    sh.add_argument("--reference", type=Path, required=True,
                    help="dataset whose first examples become the reference inputs")
