"""`completion make-data`, `scene-data`, `train`, `eval` and `ship`: the completion
network's offline tools."""

from __future__ import annotations

import json
import sys
from pathlib import Path

MAX_DATASET_BYTES = 8_000_000_000
"""make-data refuses a dataset whose grids would take more than this (this machine's memory
budget for one dataset)."""


def cmd_make_data(args) -> int:
    from ..training.data import (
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
    total = args.examples * len(objects) + args.catalogue
    grids = total * args.side ** 3 * 3  # bytes: partial, free and truth grids
    if total == 0:
        print("error: nothing to synthesize: --objects none, no --meshes and --catalogue 0",
              file=sys.stderr)
        return 2
    if grids > MAX_DATASET_BYTES:
        print(f"error: {total} examples of {args.side}^3 would take {grids / 1e9:.0f} GB "
              f"(at most {MAX_DATASET_BYTES / 1e9:.0f} GB): fewer --examples, --catalogue or "
              "a lower --side", file=sys.stderr)
        return 2
    config = SynthesisConfig(side=args.side, occlusion=args.occlusion)
    data = make_dataset(objects, args.examples, args.catalogue, config, args.seed,
                        progress=print)
    path = save_dataset(args.out, data)
    print(f"wrote {len(data['partial'])} examples ({args.side}^3, occlusion "
          f"{args.occlusion}, seed {args.seed}) to {path}")
    return 0


def cmd_scene_data(args) -> int:
    from ..training.data import save_dataset
    from ..training.scenes import random_scenes, scene_dataset
    from ..world.meshes import MeshLoadError
    from ..world.scene import SceneError, find_scene

    names = args.scenes if args.scenes is not None else (
        [] if args.random else ["A", "B", "D1", "D2", "D3"])
    try:
        scenes = [find_scene(name) for name in names]
        scenes += random_scenes(args.random, args.random_seed)
        data = scene_dataset(scenes, args.seeds, args.side, args.segmenter,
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
        from ..training.train import TrainConfig, train
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = TrainConfig(variant=args.variant, steps=args.steps, batch_size=args.batch,
                         checkpoint_every=args.checkpoint_every, seed=args.seed,
                         threads=args.threads)
    from ..training.data import DatasetError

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

    from ..completion.grid import DEFAULT_SIDE
    from ..completion.infer import OnnxCompleter, WeightsMissing, WeightsUnreadable
    from ..training.data import (
        DatasetError,
        SynthesisConfig,
        load_object_meshes,
        make_dataset,
        save_dataset,
    )
    from ..training.evaluate import box_plot, evaluate_sets

    sets = dict(args.set)
    if args.objects:
        try:
            meshes = load_object_meshes(list(args.objects))
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        side = OnnxCompleter(args.model[0][1]).side if args.model else DEFAULT_SIDE
        data = make_dataset(meshes, args.examples, 0,
                            SynthesisConfig(side=side, occlusion="quadrant"),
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
    from ..training.ship import ship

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
