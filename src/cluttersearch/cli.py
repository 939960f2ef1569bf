"""The `cluttersearch` command: demo, run, experiment, compare, scene, robot, segment,
completion."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path

from .arguments import (
    at_least,
    count,
    finite,
    nonnegative,
    open_unit,
    out_dir,
    out_file,
    positive,
)
from .registry import AGENTS

os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")


def _format_step(step) -> str:
    r = step.reward
    t = step.timing_s
    times = " ".join(f"{k}={v:.2f}s" for k, v in t.items())
    target = " (target)" if step.object_is_target else ""
    obj = step.object_id or step.object  # the identity episode.json's object_id holds
    return (f"action {step.index:2d}: {step.primitive:5s} object {obj}{target} "
            f"({step.arm} arm) | reward "
            f"{r['total']:+.3f} = info {r['information']:.0f}, disp {r['dispersion']:.3f}, "
            f"dir {r['direction']:+.3f}, coll {r['collision']:.0f} | {times}"
            + (" | not lifted: let go, arm home" if step.recovered else ""))


def _agent_config(args, file_settings: dict | None = None, where: str = ""):
    """The AgentConfig the command's flags, an experiment file's [agent] table and --set
    make, in that order (later wins); ConfigError for a bad key or value."""
    from .agent import AgentConfig
    from .config import parse_assignments, with_settings
    from .mapping.belief import SensorModel
    from .planning.planner import PlannerConfig

    planner = {"pick_place_non_targets": getattr(args, "pick_place", False),
               "sensed_prisms": getattr(args, "sensed_prisms", False),
               "spare_target": getattr(args, "spare_target", False)}
    if getattr(args, "sweep_weight", None) is not None:
        planner["sweep_weight"] = args.sweep_weight
    config = AgentConfig(segmenter=getattr(args, "segmenter", "scenecut"),
                         completion_model=getattr(args, "completion_model", None),
                         completion_threshold=getattr(args, "completion_threshold", None),
                         sensor=SensorModel(rays=getattr(args, "rays", "per-point")),
                         planner=PlannerConfig(**planner))
    if file_settings:
        config = with_settings(config, file_settings, where)
    return with_settings(config, parse_assignments(getattr(args, "settings", None) or []),
                         "--set")


def _run(args, overview: bool, record_path: Path | None = None,
         save_belief: Path | None = None) -> int:
    """One episode of args.agent on args.scene (the `demo` and `run` commands)."""
    from .agent import AgentNotAvailable, check_agent_name
    from .completion.infer import WeightsMissing, WeightsUnreadable
    from .config import ConfigError
    from .experiments.episode import run_sim_episode
    from .world.meshes import MeshLoadError
    from .world.scene import SceneError, check_meshes, find_scene, load_scene

    scene_path, agent, seed, out = args.scene, args.agent, args.seed, args.out
    segmenter, renderer, depth_noise = args.segmenter, args.renderer, args.depth_noise
    try:
        spec = check_agent_name(agent)
        config = _agent_config(args)
    except (AgentNotAvailable, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        scene = load_scene(find_scene(scene_path))
        problems = check_meshes(scene)
        if problems:
            raise SceneError(problems)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    truth = " (a reference: uses the simulator's truth)" if spec.uses_simulator_truth else ""
    print(f"scene {scene.name} ({len(scene.objects)} objects + target, move limit "
          f"{scene.max_actions}), robot {scene.robot.model}, agent {agent}{truth}, segmenter "
          f"{segmenter}, seed {seed}")
    snapshots = {}
    panels = []
    recording = None
    if record_path is not None:
        from .viz.recording import EpisodeRecording, MissingExtra

        try:
            recording = EpisodeRecording(record_path, scene.robot.build())
        except MissingExtra as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2

    if overview:
        from .viz.strip import strip_panel
    octomap = False
    if save_belief is not None:
        from .mapping import export

        try:
            import pyoctomap  # noqa: F401
            octomap = True
        except ImportError:
            print("note: no pyoctomap, so no .bt files (pip install 'cluttersearch[bench]'); "
                  "writing PLY only", file=sys.stderr)

    def keep(decision, observation):
        if save_belief is not None:
            export.save_belief(save_belief, len(snapshots.get("steps", [])), decision.belief,
                               decision.shadows, decision.object_ids, octomap)
            snapshots.setdefault("steps", []).append(1)
        snapshots["first"] = snapshots.get("first") or (decision, observation)
        if overview:
            panels.append(strip_panel(decision, len(panels) + 1))
        if recording is not None:
            recording.decision(decision, observation)

    try:
        record = run_sim_episode(scene, agent, seed, out, config, renderer, depth_noise,
                                 on_step=lambda s: print(_format_step(s), flush=True),
                                 on_decision=keep)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (WeightsMissing, WeightsUnreadable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if recording is not None:
            recording.close()
    result = "SUCCESS" if record["success"] else f"FAILURE ({record['failure']})"
    print(f"result: {result} after {record['actions']} actions "
          f"(wall {record['wall_time_s']:.1f} s, simulated {record['sim_time_s']:.1f} s)")
    print(f"wrote {out / 'episode.json'}")
    if save_belief is not None:
        kinds = "PLY and OctoMap .bt" if octomap else "PLY"
        print(f"wrote {len(snapshots.get('steps', []))} steps' beliefs ({kinds}) in {save_belief}")
    if overview and "first" in snapshots:
        from .viz.overview import save_overview

        decision, observation = snapshots["first"]
        path = save_overview(out / "overview.png", observation, decision.segmentation,
                             decision.belief, decision.shadows,
                             f"scene {scene.name}, first observation (segmenter "
                             f"{decision.segmentation.source})")
        print(f"wrote {path}")
    if overview and panels:
        from .viz.strip import save_strip

        result = "success" if record["success"] else f"failure: {record['failure']}"
        path = save_strip(out / "strip.png", panels, f"{scene.name}, agent {agent}, seed "
                          f"{seed}: {result} after {record['actions']} actions")
        print(f"wrote {path}")
    if recording is not None:
        print(f"wrote {record_path} ({recording.steps} steps; open it with "
              f"`cluttersearch view {record_path}`)")
    return 0


def cmd_view(path: Path, summary: bool) -> int:
    """Open a recording in the rerun viewer, or (--summary) print what it holds."""
    from .viz.recording import ENTITIES, MissingExtra, recording_steps, truncation

    if not path.is_file():
        print(f"error: {path}: no such recording", file=sys.stderr)
        return 1
    try:
        steps = recording_steps(path)
    except MissingExtra as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # rerun's reader: not an .rrd, or damaged
        print(f"error: {path}: not a readable rerun recording ({exc})", file=sys.stderr)
        return 1
    problem = truncation(steps)
    if summary:
        count = max((len(v) for k, v in steps.items() if k in ENTITIES), default=0)
        print(f"{path}: {count} steps, {len(steps)} entities")
        for entity, at in steps.items():
            print(f"  {entity}: {len(at)} steps")
        if problem:
            print(f"error: {path}: {problem}", file=sys.stderr)
            return 1
        return 0
    if problem:
        print(f"warning: {path}: {problem}", file=sys.stderr)
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        print(f"error: no display for the rerun viewer (DISPLAY is not set); `cluttersearch "
              f"view {path} --summary` prints what the recording holds, and `rerun {path}` "
              "opens it on a machine with a screen", file=sys.stderr)
        return 1
    import subprocess

    try:
        return subprocess.call([sys.executable, "-m", "rerun", str(path)])
    except OSError as exc:
        print(f"error: could not start the rerun viewer ({exc}); `rerun {path}` opens it "
              "where a display is available", file=sys.stderr)
        return 1


def cmd_experiment(args) -> int:
    from .agent import AgentConfig, AgentNotAvailable, check_agent_name
    from .arguments import out_dir
    from .completion.infer import WeightsUnreadable
    from .config import ConfigError, read_experiment
    from .experiments.campaign import CampaignError, markdown, run_campaign
    from .world.scene import SceneError

    try:
        file = (read_experiment(args.config, AgentConfig) if args.config is not None
                else None)
        campaign = dict(file.campaign) if file is not None else {}
        defaults = {"agents": ["baseline"], "scenes": ["A", "B", "D1", "D2", "D3"], "seeds": 5,
                    "workers": DEFAULT_WORKERS, "out": None}
        for key, default in defaults.items():  # the command line wins
            given = getattr(args, key)
            if given is not None:
                campaign[key] = given
            campaign.setdefault(key, default)
        if campaign["out"] is None:
            raise ConfigError("experiment: --out DIR is required (or [campaign] out in "
                              "--config FILE)")
        try:
            out = out_dir(str(campaign["out"]))
        except argparse.ArgumentTypeError as exc:
            raise ConfigError(f"{args.config or 'experiment'}: out: {exc}") from None
        config = _agent_config(args, file.agent if file else None, f"{args.config}: [agent]")
        for agent in campaign["agents"]:
            check_agent_name(agent)
        summary = run_campaign(campaign["agents"], campaign["scenes"],
                               list(range(campaign["seeds"])), out,
                               workers=campaign["workers"], backend=args.backend,
                               address=args.address, agent_config=config)
    except (SceneError, AgentNotAvailable, FileNotFoundError, WeightsUnreadable,
            ImportError, CampaignError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(markdown(summary), end="")
    print(f"wrote {out / 'summary.json'} and {out / 'summary.md'}")
    return 0


def cmd_config(as_json: bool) -> int:
    """Every agent setting with its type, default and help."""
    from .agent import AgentConfig
    from .config import describe_settings, resolved, settings

    if as_json:
        import json

        docs = {s.key: {"type": s.type_name, "help": s.doc} for s in settings(AgentConfig)}
        print(json.dumps({"defaults": resolved(AgentConfig()), "settings": docs}, indent=2))
        return 0
    print(describe_settings(AgentConfig), end="")
    return 0


def cmd_paper(args) -> int:
    from .agent import AgentNotAvailable, check_agent_name
    from .completion.infer import WeightsUnreadable
    from .config import ConfigError
    from .experiments import paper
    from .experiments.campaign import CampaignError
    from .world.scene import SceneError

    agents = tuple(args.agents or paper.AGENTS)
    scenes = tuple(args.scenes or paper.SCENES)
    try:
        config = _agent_config(args)
        for agent in agents:
            check_agent_name(agent)
        if args.report_only:
            report = paper.write_paper_report(args.out, agents, scenes, tuple(range(args.seeds)))
        else:
            report = paper.run_paper_experiment(args.out, args.seeds, args.workers, agents,
                                                scenes, agent_config=config)
    except (SceneError, AgentNotAvailable, FileNotFoundError, WeightsUnreadable,
            CampaignError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "table1.md").read_text(), end="")
    print()
    print((args.out / "hypotheses.md").read_text(), end="")
    print(f"wrote {args.out / 'table1.md'}, {args.out / 'table1.json'}, "
          f"{args.out / 'hypotheses.md'} and {args.out / 'figure7.png'}")
    return 0 if report["table"] else 1


def cmd_benchmark(args) -> int:
    from .agent import AgentNotAvailable, check_agent_name
    from .completion.infer import WeightsUnreadable
    from .experiments import benchmark
    from .experiments.campaign import CampaignError
    from .world.generate import GenerationFailed
    from .world.scene import SceneError

    if args.name not in benchmark.BENCHMARKS:
        print(f"error: unknown benchmark {args.name!r} (known: "
              f"{', '.join(benchmark.BENCHMARKS)})", file=sys.stderr)
        return 2
    from .config import ConfigError

    try:
        config = _agent_config(args)
        for agent in args.agents:
            check_agent_name(agent)
        if args.report_only:
            report = benchmark.write_benchmark_report(benchmark.BENCHMARKS[args.name],
                                                      args.out, args.agents)
        else:
            report = benchmark.run_benchmark(args.name, args.agents, args.out, args.workers,
                                             args.backend, args.address, agent_config=config)
    except (SceneError, AgentNotAvailable, WeightsUnreadable, GenerationFailed,
            CampaignError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(benchmark.report_markdown(report), end="")
    print(f"wrote {args.out / 'benchmark.md'} and {args.out / 'benchmark.json'}")
    return 0 if report["complete"] else 1


def cmd_reproduce(args) -> int:
    from .completion.infer import WeightsUnreadable
    from .experiments.reproduce import reproduce
    from .world.generate import GenerationFailed
    from .world.scene import SceneError

    try:
        path = reproduce(args.quick, args.out, args.results, args.workers,
                         benchmark_agents=tuple(args.benchmark_agents or ()) or None)
    except (SceneError, WeightsUnreadable, GenerationFailed) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def cmd_compare(configs: list[str], reference: str | None, json_path: Path | None) -> int:
    import json

    from .experiments.compare import CompareError, compare, markdown

    folders = {}
    for spec in configs:
        label, sep, folder = spec.partition("=")
        if not sep or not label or not folder:
            print(f"error: {spec!r}: expected LABEL=DIR", file=sys.stderr)
            return 2
        folders[label] = Path(folder)
    try:
        result = compare(folders, reference or next(iter(folders)))
    except CompareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"seeds {result['seeds']}; mean actions over successes ± standard error; Welch's t "
          f"against {result['reference']} (t > 0: more actions)")
    print(markdown(result), end="")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(result, indent=1))
        print(f"wrote {json_path}")
    return 0


def cmd_scene_check(paths: list[str], simulate: bool = True) -> int:
    """Validate each file, load every mesh it names, warn when the parked robot hides part of
    the table from the camera, and (simulate) check in simulation that the scene can be
    played (world.playable). Exit 1 when any file has a problem."""
    from .world.playable import playability
    from .world.scene import SceneError, check_meshes, load_scene
    from .world.sim import scene_robot_hidden_share

    bad = 0
    for path in paths:
        try:
            scene = load_scene(path)
            problems = check_meshes(scene)
            if problems:
                raise SceneError(problems)
        except SceneError as exc:
            bad += 1
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            continue
        problems = playability(scene) if simulate else []
        if problems:
            bad += 1
            for problem in problems:
                print(f"{path}: cannot be played: {problem}", file=sys.stderr)
            continue
        print(f"{path}: ok ({scene.name}: target + {len(scene.objects)} objects, robot "
              f"{scene.robot.model}{'' if simulate else '; not simulated'})")
        share = scene_robot_hidden_share(scene)
        where = (f"the parked robot hides {share:.1%} of the table x, y in [-0.4, 0.4] from "
                 f"the camera at {list(scene.camera.position)}")
        if share > 0.05:
            print(f"{path}: warning: {where} (more than 5 %: move the camera or the robot)",
                  file=sys.stderr)
        elif share > 0.0:
            print(f"{path}: {where}")
    return 1 if bad else 0


def cmd_target_hue(image: Path, box: list[int], json_path: Path | None) -> int:
    """Print the hue band of the target's pixels in `box` of a photo (perception/hue.py)."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    from .perception.hue import measure_hue_band

    try:
        with Image.open(image) as im:
            rgb = np.asarray(im.convert("RGB"))
    except (OSError, UnidentifiedImageError) as exc:
        print(f"error: {image}: not a readable image ({exc})", file=sys.stderr)
        return 2
    try:
        band = measure_hue_band(rgb, tuple(box))
    except ValueError as exc:
        print(f"error: {image}: {exc}", file=sys.stderr)
        return 1
    lo, hi = band.hue_range
    print(f"{image}: {band.pixels} of the box's {band.box_pixels} pixels are saturated and "
          f"bright enough; median hue {band.median_deg:.1f} degrees")
    print(f"hue_range = [{lo:.1f}, {hi:.1f}]        # for the scene file's [target] table")
    if band.outside_share > 0.01:
        print(f"warning: {band.outside_share:.1%} of the vivid pixels outside the box fall in "
              "this band: clutter of the target's colour (the ball test must tell them apart)")
    if json_path is not None:
        json_path.write_text(json.dumps({"image": str(image), "box": list(box),
                                         **band.as_dict()}, indent=2) + "\n")
        print(f"wrote {json_path}")
    return 0


def cmd_robot_reach(scene_ref: str | None, out: Path, json_path: Path | None, step: float
                    ) -> int:
    """The reach map of a scene's robot (or the default robot): PNG and reached fractions."""
    import numpy as np

    from .robot.reach import reach_map
    from .viz.reach import save_reach_png
    from .world.scene import RobotSpec, SceneError, find_scene, load_scene

    try:
        robot_spec = load_scene(find_scene(scene_ref)).robot if scene_ref else RobotSpec()
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    robot = robot_spec.build()
    xs = np.round(np.arange(-0.4, 0.4 + 1e-9, step), 4)
    heights = np.array([0.03, 0.10, 0.20])
    print(f"robot {robot.name} ({robot.description}): hand pointing down at heights "
          f"{heights.tolist()} m over x, y in [-0.4, 0.4], {step} m grid")
    result = reach_map(robot, xs, xs, heights)
    summary = result.summary()
    for h, share in zip(heights, summary["reached_per_height"], strict=True):
        print(f"  {h * 100:.0f} cm: {share:.1%} reached by at least one arm")
    for arm in robot.arm_names:
        print(f"  {arm} arm alone: {summary[f'reached_{arm}']:.1%}")
    print(f"  all heights, any arm: {summary['reached_any_arm']:.1%}")
    save_reach_png(result, out, f"{robot.name}: reach, hand pointing down")
    print(f"wrote {out}")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(summary, indent=1))
        print(f"wrote {json_path}")
    return 0


def cmd_scene_generate(count: int, density: str, seed: int, out: Path, palette: str = "v2",
                       distractors: int = 0) -> int:
    import time

    from .world.generate import GenerationFailed, generate_scene, write_scene

    if count < 1 or distractors < 0 or seed < 0:
        print(f"error: --count must be 1 or more, --distractors 0 or more, --seed 0 or more "
              f"(got {count}, {distractors}, {seed})", file=sys.stderr)
        return 2
    failed = 0
    for i in range(count):
        started = time.perf_counter()
        try:
            generated = generate_scene(seed + i, density, palette=palette,
                                       distractors=distractors)
        except GenerationFailed as exc:
            print(f"error: {exc}", file=sys.stderr)
            failed += 1
            continue
        path = write_scene(generated, out)
        print(f"{path}: {generated.objects} objects + target, attempt {generated.attempt}, "
              f"{generated.touching} touching ({time.perf_counter() - started:.0f} s)",
              flush=True)
    return 1 if failed else 0


def cmd_scene_render(path: str, out: Path, seed: int, renderer: str) -> int:
    import numpy as np

    from .viz.overview import save_scene_render
    from .world.meshes import MeshLoadError
    from .world.scene import SceneError, find_scene, load_scene
    from .world.sim import SimWorld

    try:
        scene = load_scene(find_scene(path))
        world = SimWorld(scene, np.random.default_rng(seed), renderer=renderer)
    except (SceneError, MeshLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    observation = world.observe()
    top = world.render_top()
    out = out if out.suffix else out.with_suffix(".png")  # what matplotlib would write
    written = save_scene_render(out, observation.rgb, top,
                                f"scene {scene.name}, jitter seed {seed}")
    world.close()
    print(f"wrote {written}")
    return 0


def cmd_make_data(args) -> int:
    from .training.data import (
        TEST_YCB,
        TRAIN_YCB,
        SynthesisConfig,
        load_object_meshes,
        make_dataset,
        save_dataset,
    )

    names = {"train": list(TRAIN_YCB), "test": list(TEST_YCB), "none": []}[args.objects]
    try:
        objects = load_object_meshes(names + list(args.meshes))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = SynthesisConfig(resolution=args.resolution, occlusion=args.occlusion)
    data = make_dataset(objects, args.examples, args.catalogue, config, args.seed,
                        progress=print)
    path = save_dataset(args.out, data)
    print(f"wrote {len(data['partial'])} examples ({args.resolution}^3, occlusion "
          f"{args.occlusion}, seed {args.seed}) to {path}")
    return 0


def cmd_scene_data(args) -> int:
    from .training.data import save_dataset
    from .training.scenes import random_scenes, scene_dataset
    from .world.meshes import MeshLoadError
    from .world.scene import SceneError, find_scene

    names = args.scenes if args.scenes is not None else (
        [] if args.random else ["A", "B", "D1", "D2", "D3"])
    try:
        scenes = [find_scene(name) for name in names]
        scenes += random_scenes(args.random, args.random_seed)
        data = scene_dataset(scenes, args.seeds, args.resolution, args.segmenter,
                             progress=print)
    except (SceneError, MeshLoadError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = save_dataset(args.out, data)
    unsettled = data["meta"]["unsettled_scenes"]
    print(f"wrote {len(data['partial'])} examples ({data['meta']['skipped_segments']} segments "
          f"left out: under half on one object; {len(unsettled)} random scenes left out: did "
          f"not settle) to {path}")
    return 0


def cmd_train(args) -> int:
    try:
        from .training.train import TrainConfig, train
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = TrainConfig(variant=args.variant, steps=args.steps, batch_size=args.batch,
                         checkpoint_every=args.checkpoint_every, seed=args.seed,
                         threads=args.threads)
    from .training.data import DatasetError

    try:
        record = train(args.data, args.out, config, resume=args.resume)
    except DatasetError as exc:  # a missing or malformed dataset, or datasets that do not match
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"trained {record['variant']} for {record['steps']} steps in {record['seconds']} s; "
          f"wrote {args.out}/model.onnx")
    return 0


def cmd_completion_eval(args) -> int:
    import tempfile

    from .completion.infer import OnnxCompleter, WeightsMissing, WeightsUnreadable
    from .training.data import (
        DatasetError,
        SynthesisConfig,
        load_object_meshes,
        make_dataset,
        save_dataset,
    )
    from .training.evaluate import box_plot, evaluate_sets

    sets = dict(args.set)
    if args.objects:
        try:
            meshes = load_object_meshes(list(args.objects))
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        resolution = (OnnxCompleter(args.model[0][1]).resolution if args.model else 32)
        data = make_dataset(meshes, args.examples, 0,
                            SynthesisConfig(resolution=resolution, occlusion="quadrant"),
                            args.seed)
        sets["objects"] = str(save_dataset(Path(tempfile.mkdtemp()) / "objects.npz", data))
    if not sets:
        print("error: give at least one --set NAME NPZ or --objects MESH...", file=sys.stderr)
        return 2
    try:
        result = evaluate_sets(dict(args.model), sets, args.threshold, args.constraints)
    except (DatasetError, WeightsMissing, WeightsUnreadable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"network output threshold {result['threshold']:.2f}")
    for set_name, methods in result["summary"].items():
        print(f"set {set_name}:")
        for m, s in methods.items():
            print(f"  {m:8s} Chamfer mean {s['chamfer_mean']:.2e} median "
                  f"{s['chamfer_median']:.2e} m^2, IoU {s['iou_mean']:.3f}; per true voxel, "
                  f"median added outside {s['overfill_median']:.2f}, missed "
                  f"{s['missed_median']:.2f}")
    methods = list(next(iter(result["objects"].values())))
    print("mean Chamfer per object, m^2: " + " ".join(f"{m:>9s}" for m in methods))
    for obj, per_method in result["objects"].items():
        print(f"  {obj:28s} " + " ".join(f"{per_method[m]:9.2e}" for m in methods))
    for name, t in result["t_tests"].items():
        print(f"paired t-test {name}: t = {t['t']:.2f}, p = {t['p']:.3g} (n = {t['n']})")
    if len(result["t_tests_per_set"]) > 1:
        for set_name, tests in result["t_tests_per_set"].items():
            print(f"set {set_name}: " + "; ".join(f"{name} t = {t['t']:.2f}, p = {t['p']:.2g}"
                                                  for name, t in tests.items()))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))
        print(f"wrote {args.json}")
    if args.plot:
        box_plot(result, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_completion_ship(args) -> int:
    from .training.ship import ship

    runs = {}
    for item in args.run:
        key, _, folder = item.partition("=")
        runs[key] = Path(folder)
    try:
        card = ship(runs, args.reference)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for name, entry in card.items():
        print(f"{name}: {entry['steps']} steps, {entry['seconds']:.0f} s, "
              f"reconstruction {entry['final_reconstruction_loss']}")
    return 0


AGENT_HELP = (f"agents: {', '.join(AGENTS)} (oracle-shape and oracle-target are references "
              "that use the simulator's truth)")
SENSED_PRISMS_HELP = ("plan grasps and push contacts on each object's sensed voxels only "
                      "(completed voxels still count as obstacles and known space)")
BENCHMARK_NAMES = ("random-v1", "random-v1-quick", "random-v2", "random-v2-quick",
                   "lookalike-v1")  # experiments.benchmark.BENCHMARKS (a test checks)
DEFAULT_WORKERS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
    os.cpu_count() or 1)
WORKERS_HELP = (f"episodes run in parallel, each in its own process (default: this machine's "
                f"{DEFAULT_WORKERS} cores)")
RAY_MODES = ("per-point", "per-voxel")  # mapping.belief.RAY_MODES, without importing numba
RAYS_HELP = ("per-point (default): the belief casts every depth pixel's ray (exact); "
             "per-voxel: one measured ray per distinct end voxel (5x faster integration, "
             "0.4 %% fewer free voxels; fewer successes on the paper's scenes, not on random-v1: "
             "docs/benchmarks.md)")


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


SET_HELP = ("set any agent setting, dotted as `cluttersearch config` lists them (repeat for "
            "more): --set target_room=0.8 --set planner.push_turn_deg=30")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cluttersearch", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True)

    def episode_args(p, scene_default=None):
        p.add_argument("--scene", default=scene_default, required=scene_default is None,
                       help="scene file or built-in scene name (A, B, C1-C3, D1-D3)")
        p.add_argument("--agent", default="baseline", help=AGENT_HELP)
        p.add_argument("--seed", type=nonnegative, default=0,
                       help="trial seed (jitter, noise, planner)")
        p.add_argument("--segmenter", default="scenecut", choices=("scenecut", "oracle"),
                       help="scenecut (class-agnostic, default) or oracle (ground truth)")
        p.add_argument("--renderer", default="auto", choices=("auto", "opengl", "raycast"))
        p.add_argument("--depth-noise", default=None, choices=("kinect", "none"),
                       help="override the scene's depth noise model")
        p.add_argument("--completion-model", default=None,
                       help="ONNX weights for --agent completion or full (default: the shipped "
                       "free-space model, c_free_occluded.onnx)")
        p.add_argument("--completion-threshold", type=open_unit, default=None,
                       help="on the network output for --agent completion (default 0.85)")
        p.add_argument("--pick-place", action="store_true",
                       help="the variant that also moves clutter by pick-and-place (off: "
                       "clutter moves only by Push and Slide, as in the paper)")
        p.add_argument("--sensed-prisms", action="store_true",
                       help=SENSED_PRISMS_HELP)
        p.add_argument("--rays", choices=RAY_MODES, default="per-point", help=RAYS_HELP)
        p.add_argument("--set", dest="settings", action="append", default=[],
                       metavar="KEY=VALUE", help=SET_HELP)

    demo = sub.add_parser("demo", help="run the baseline agent on scene D1 with seed 0")
    episode_args(demo, "D1")
    demo.add_argument("--out", type=out_dir, default=Path("runs/demo"))
    run = sub.add_parser("run", help="run one episode and write DIR/episode.json")
    episode_args(run)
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
    exp.add_argument("--segmenter", default="scenecut", choices=("scenecut", "oracle"))
    exp.add_argument("--completion-model", default=None,
                     help="ONNX weights for --agents completion (default: the shipped model)")
    exp.add_argument("--completion-threshold", type=open_unit, default=None,
                     help="on the network output for --agents completion (default 0.85: "
                     "occupied when more likely than not; higher completes less)")
    exp.add_argument("--workers", type=count, default=None, help=WORKERS_HELP)
    exp.add_argument("--pick-place", action="store_true",
                     help="the variant that also moves clutter by pick-and-place")
    exp.add_argument("--sensed-prisms", action="store_true",
                     help=SENSED_PRISMS_HELP)
    exp.add_argument("--rays", choices=RAY_MODES, default="per-point", help=RAYS_HELP)
    exp.add_argument("--sweep-weight", type=finite, default=None, metavar="W",
                     help="the reward's weight per hidden voxel a candidate drags its object "
                     "or the hand through (PlannerConfig.sweep_weight; 0 leaves the term "
                     "out; default: the planner's)")
    exp.add_argument("--spare-target", action="store_true",
                     help="when the target is visible but not graspable, never push or slide "
                     "another object through its place (PlannerConfig.spare_target)")
    exp.add_argument("--backend", choices=("local", "ray"), default="local",
                     help="local: a process pool of --workers (default); ray: every episode a "
                     "Ray task (pip install 'cluttersearch[distributed]')")
    exp.add_argument("--address", default=None,
                     help="with --backend ray: join this Ray cluster (default: start Ray here "
                     "with --workers CPUs)")
    exp.add_argument("--set", dest="settings", action="append", default=[],
                     metavar="KEY=VALUE", help=SET_HELP)
    exp.add_argument("--out", type=out_dir, default=None,
                     help="OUT/AGENT/SCENE/seedN/episode.json and OUT/summary.{json,md} "
                     "(required unless the experiment file names it)")
    paper = sub.add_parser("paper", help="the paper's experiment: every agent (references "
                           "included) on the eight scenes; table 1, figure 7, H3-H6")
    paper.add_argument("--seeds", type=count, default=10, help="trial seeds 0..N-1 (paper: 10)")
    paper.add_argument("--agents", nargs="+", default=None,
                       help=f"{AGENT_HELP}; default: every one")
    paper.add_argument("--scenes", nargs="+", default=None, help="default: the eight scenes")
    paper.add_argument("--workers", type=count, default=DEFAULT_WORKERS, help=WORKERS_HELP)
    paper.add_argument("--set", dest="settings", action="append", default=[],
                       metavar="KEY=VALUE", help=SET_HELP)
    paper.add_argument("--sensed-prisms", action="store_true",
                       help=SENSED_PRISMS_HELP)
    paper.add_argument("--rays", choices=RAY_MODES, default="per-point", help=RAYS_HELP)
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
    bench.add_argument("--set", dest="settings", action="append", default=[],
                       metavar="KEY=VALUE", help=SET_HELP)
    bench.add_argument("--backend", default="local", choices=("local", "ray"))
    bench.add_argument("--address", default=None, help="a running Ray cluster to join")
    bench.add_argument("--report-only", action="store_true",
                       help="run nothing: write the report from the episodes already there")
    bench.add_argument("--out", type=out_dir, required=True,
                       help="OUT/scenes/*.toml, OUT/episodes/AGENT/SCENE/seed0, "
                       "OUT/benchmark.md, OUT/benchmark.json")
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
                     "baseline memory completion full; the page names those left out)")
    cmp_ = sub.add_parser("compare", help="finished episodes of several configurations "
                          "against a reference: successes, mean actions, Welch's t-test")
    cmp_.add_argument("configs", nargs="+", metavar="LABEL=DIR",
                      help="DIR holds SCENE/seedN/episode.json, e.g. runs/exp/baseline")
    cmp_.add_argument("--reference", default=None, help="label to test against (default: "
                      "the first)")
    cmp_.add_argument("--json", type=out_file, default=None, help="also write every figure here")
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
    robot = sub.add_parser("robot", help="the robot model: reach")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True)
    reach = robot_sub.add_parser("reach", help="where the robot's hands reach, pointing down")
    reach.add_argument("--scene", default=None, help="scene whose robot to map (default: the "
                       "default robot)")
    reach.add_argument("--out", type=out_file, default=Path("runs/reach.png"), help="PNG map")
    reach.add_argument("--json", type=out_file, default=None, help="also write the fractions")
    reach.add_argument("--step", type=positive, default=0.05, help="grid spacing, metres")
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
    make.add_argument("--resolution", type=at_least(8, 256), default=32)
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
    sd.add_argument("--resolution", type=at_least(8, 256), default=32)
    sd.add_argument("--segmenter", default="scenecut", choices=("scenecut", "oracle"))
    sh = completion_sub.add_parser(
        "ship", help="copy trained runs into the package's weights, with model card and "
        "reference outputs")
    sh.add_argument("--run", action="append", default=[], required=True, metavar="KEY=DIR",
                    help="a=DIR (recgan, unoccluded), b=DIR (recgan, occluded), c=DIR (free), "
                    "d=DIR (free, occluded + clutter), e=DIR (recgan, occluded + clutter)")
    sh.add_argument("--reference", type=Path, required=True,
                    help="dataset whose first examples become the reference inputs")
    _add_examples(parser)
    return parser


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
        from .experiments.segment_eval import run_cli
        from .world.scene import builtin_scene_dir

        paths = args.scenes or sorted(str(p) for p in builtin_scene_dir().glob("*.toml"))
        return run_cli(paths, args.seeds, args.random, args.json, args.segmenter)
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


if __name__ == "__main__":
    sys.exit(main())
