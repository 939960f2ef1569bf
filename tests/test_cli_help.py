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


def test_every_command_ends_its_help_with_examples_that_parse(tmp_path, monkeypatch):
    import shlex

    from cluttersearch.cli import EXAMPLES

    monkeypatch.chdir(tmp_path)  # examples name relative output folders
    leaves = [p for p, parser in PARSERS if p and not any(
        isinstance(a, argparse._SubParsersAction) for a in parser._actions)]
    assert set(leaves) == set(EXAMPLES)
    for path in leaves:
        text = dict(PARSERS)[path].format_help()
        assert "examples:" in text
        for example in EXAMPLES[path]:
            assert example in text
            words = shlex.split(example)
            assert words[0] == "cluttersearch" and tuple(words[1:1 + len(path)]) == path
            build_parser().parse_args(words[1:])  # exits (SystemExit) if it does not parse
