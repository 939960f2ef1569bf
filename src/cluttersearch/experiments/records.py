"""Episode records read back: each one checked before it is reused or counted.

An episode.json is finished when it holds `wall_time_s`. A finished record is valid when its
counted fields have their types and bounds (`record_problems`): `success` a boolean, `actions`
a whole number of at least 0 (at most `max_actions`, and the steps it lists, give or take the
one whose recovery raised), `failure` a string (or null on success), `seed` a whole number of
at least 0, `agent` and `scene` strings, `steps` a list of tables. A record that is not JSON
or not valid is never counted: the campaign moves it aside (`set_aside`: episode.json ->
episode.json.invalid, numbered when taken) and runs the episode again; `compare` stops with
a one-line error naming the file. JSON is written with NaN and infinity refused
(`dumps`): they are not JSON.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def dumps(value: Any, indent: int | None = 2) -> str:
    """json.dumps refusing NaN and infinity (ValueError names the first offending key)."""
    try:
        return json.dumps(value, indent=indent, allow_nan=False)
    except ValueError:
        where = _non_finite(value, "")
        raise ValueError(f"not JSON: a non-finite number at {where or 'the top'}") from None


def _non_finite(value: Any, where: str) -> str | None:
    if isinstance(value, float) and not math.isfinite(value):
        return where
    items = (value.items() if isinstance(value, dict)
             else enumerate(value) if isinstance(value, (list, tuple)) else ())
    for key, item in items:
        found = _non_finite(item, f"{where}.{key}" if where else str(key))
        if found is not None:
            return found
    return None


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def record_problems(record: Any) -> list[str]:
    """What is wrong with a finished episode record (module docstring); [] when valid."""
    if not isinstance(record, dict):
        return [f"expected a JSON object, got {type(record).__name__}"]
    problems = []
    for key in ("agent", "scene"):
        if not isinstance(record.get(key), str):
            problems.append(f"{key}: expected a string, got {record.get(key)!r}")
    seed = record.get("seed")
    if not _whole(seed) or seed < 0:
        problems.append(f"seed: expected a whole number >= 0, got {seed!r}")
    success = record.get("success")
    if not isinstance(success, bool):
        problems.append(f"success: expected true or false, got {success!r}")
    actions = record.get("actions")
    if not _whole(actions) or actions < 0:
        problems.append(f"actions: expected a whole number >= 0, got {actions!r}")
        actions = None
    limit = record.get("max_actions")
    if limit is not None and (not _whole(limit) or limit < 0):
        problems.append(f"max_actions: expected a whole number >= 0, got {limit!r}")
    elif actions is not None and limit is not None and actions > limit:
        problems.append(f"actions: {actions} is more than max_actions {limit}")
    failure = record.get("failure")
    if success is True and failure is not None:
        problems.append(f"failure: a success has none, got {failure!r}")
    if success is False and not isinstance(failure, str):
        problems.append(f"failure: a failed episode says why (a string), got {failure!r}")
    wall = record.get("wall_time_s")
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not math.isfinite(wall) \
            or wall < 0:
        problems.append(f"wall_time_s: expected seconds >= 0, got {wall!r}")
    if "steps" in record:
        steps = record["steps"]
        if not isinstance(steps, list) or not all(isinstance(s, dict) for s in steps):
            problems.append("steps: expected a list of tables")
        elif actions is not None and not len(steps) <= actions <= len(steps) + 1:
            problems.append(f"actions: {actions} but {len(steps)} steps listed")
    return problems


class InvalidRecord(ValueError):
    """An episode.json that is not JSON, or not a valid finished record."""


def read_record(path: Path) -> dict[str, Any] | None:
    """The finished record at path; None when it is not finished (no `wall_time_s`); raises
    InvalidRecord (its message names the file) when it is unreadable or invalid."""
    path = Path(path)
    try:
        record = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidRecord(f"{path}: not a readable JSON file ({exc})") from None
    if isinstance(record, dict) and "wall_time_s" not in record:
        return None
    problems = record_problems(record)
    if problems:
        raise InvalidRecord(f"{path}: {'; '.join(problems)}")
    return record


def set_aside(path: Path) -> Path:
    """Move an invalid record out of the way (never deleted): episode.json ->
    episode.json.invalid, or .invalid.2, .invalid.3, ... when taken; returns the new path."""
    path = Path(path)
    target = path.with_name(path.name + ".invalid")
    n = 1
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.invalid.{n}")
    path.rename(target)
    return target
