"""docs/api.md's snippets run as written, and the names it uses come from the package."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import cluttersearch

API_DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"
SNIPPETS = re.findall(r"```python\n(.*?)```", API_DOC.read_text(), flags=re.S)


def test_every_public_name_resolves():
    for name in cluttersearch.__all__:
        assert getattr(cluttersearch, name) is not None, name
    with pytest.raises(AttributeError):
        cluttersearch.no_such_name  # noqa: B018


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_the_snippet_runs(index, capsys):
    assert len(SNIPPETS) == 3
    exec(compile(SNIPPETS[index], f"docs/api.md snippet {index + 1}", "exec"), {})
    out = capsys.readouterr().out
    assert out.strip()  # each snippet prints what it made
    if index == 0:
        assert out.startswith("Belief(") and "hidden voxels" in out
    if index == 1:
        assert out.startswith("Action(")
    if index == 2:
        assert out.split()[1].isdigit()
