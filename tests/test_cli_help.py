"""Every parser's help renders (a `%` in a help string once broke `cluttersearch --help`)."""

from __future__ import annotations

import argparse

import pytest

from cluttersearch.cli import build_parser


def _parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


PARSERS = list(_parsers(build_parser()))


def test_every_command_is_listed() -> None:
    names = {" ".join(path) for path, _ in PARSERS}
    assert {"", "run", "experiment", "scene", "scene generate", "scene check"} <= names


@pytest.mark.parametrize("path", [p for p, _ in PARSERS], ids=lambda p: " ".join(p) or "top")
def test_help_renders(path: tuple[str, ...]) -> None:
    parser = dict(PARSERS)[path]
    text = parser.format_help()
    assert text.startswith("usage: cluttersearch")
    children = [p[-1] for p, _ in PARSERS if len(p) == len(path) + 1 and p[:-1] == path]
    for child in children:  # a group's help names each of its commands
        assert child in text


def test_every_registered_agent_is_named_where_agents_are_chosen():
    from cluttersearch.registry import AGENTS

    for path in (("run",), ("demo",), ("experiment",), ("paper",), ("benchmark",)):
        text = " ".join(dict(PARSERS)[path].format_help().split())
        for name in AGENTS:
            assert name in text.replace("oracle- shape", "oracle-shape").replace(
                "oracle- target", "oracle-target"), (path, name)
