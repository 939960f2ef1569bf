"""The code's shape, checked so that it cannot drift: no function of the package is 80 lines
or longer (split it into steps with names)."""

from __future__ import annotations

import ast
from pathlib import Path

import cluttersearch

LIMIT = 80  # lines, decorators excluded, docstring included


def test_every_function_is_shorter_than_80_lines():
    root = Path(cluttersearch.__file__).parent
    long = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines >= LIMIT:
                    long.append(f"{path.relative_to(root)}:{node.lineno} {node.name} "
                                f"({lines} lines)")
    assert not long, "functions of 80 lines or more: " + ", ".join(long)
