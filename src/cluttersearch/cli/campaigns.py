"""`experiment`, `config`, `paper`, `benchmark`, `reproduce` and `compare`: campaigns of
episodes and their reports."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..arguments import (
    out_dir,
)
from .episode import _agent_config
from .parser import DEFAULT_WORKERS


def cmd_experiment(args) -> int:
    from ..agent import AgentConfig, AgentNotAvailable, check_agent_name
    from ..completion.infer import WeightsUnreadable
    from ..config import ConfigError, read_experiment
    from ..experiments.campaign import CampaignError, markdown, run_campaign
    from ..world.scene import SceneError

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
    from ..agent import AgentConfig
    from ..config import describe_settings, resolved, settings

    if as_json:
        import json

        docs = {s.key: {"type": s.type_name, "help": s.doc} for s in settings(AgentConfig)}
        print(json.dumps({"defaults": resolved(AgentConfig()), "settings": docs}, indent=2))
        return 0
    print(describe_settings(AgentConfig), end="")
    return 0


def cmd_paper(args) -> int:
    from ..agent import AgentNotAvailable, check_agent_name
    from ..completion.infer import WeightsUnreadable
    from ..config import ConfigError
    from ..experiments import paper
    from ..experiments.campaign import CampaignError
    from ..world.scene import SceneError

    agents = tuple(args.agents or paper.AGENTS)
    scenes = tuple(args.scenes or paper.SCENES)
    try:
        config = _agent_config(args)
        for agent in agents:
            check_agent_name(agent)
        if args.report_only:
            if not any((args.out / agent).is_dir() for agent in agents):
                print(f"error: {args.out}: no episodes to report (expected "
                      f"{args.out}/AGENT/SCENE/seedN/episode.json); run without --report-only "
                      "first", file=sys.stderr)
                return 2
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
    from ..agent import AgentNotAvailable, check_agent_name
    from ..completion.infer import WeightsUnreadable
    from ..experiments import benchmark
    from ..experiments.campaign import CampaignError
    from ..world.generate import GenerationFailed
    from ..world.scene import SceneError

    if args.name not in benchmark.BENCHMARKS:
        print(f"error: unknown benchmark {args.name!r} (known: "
              f"{', '.join(benchmark.BENCHMARKS)})", file=sys.stderr)
        return 2
    from ..config import ConfigError

    try:
        config = _agent_config(args)
        for agent in args.agents:
            check_agent_name(agent)
        if args.report_only:
            if not (args.out / "episodes").is_dir():
                print(f"error: {args.out}: no benchmark episodes to report (expected "
                      f"{args.out}/episodes/AGENT/SCENE/seed0/episode.json); run without "
                      "--report-only first", file=sys.stderr)
                return 2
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
    from ..completion.infer import WeightsUnreadable
    from ..experiments.reproduce import reproduce
    from ..world.generate import GenerationFailed
    from ..world.scene import SceneError

    try:
        path = reproduce(args.quick, args.out, args.results, args.workers,
                         benchmark_agents=tuple(args.benchmark_agents or ()) or None)
    except (SceneError, WeightsUnreadable, GenerationFailed) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def cmd_compare(configs: list[str], reference: str | None, json_path: Path | None) -> int:

    from ..experiments.compare import CompareError, compare, markdown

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
