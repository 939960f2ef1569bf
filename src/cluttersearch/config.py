"""The agent's settings as one tree, by dotted name, with their types, defaults and help.

Every field of `agent.AgentConfig` and of the dataclasses under it (planner, sensor, memory,
detector, tracker, target_check, planner.motion, memory.decay) is one `Setting`:
`planner.push_turn_deg`, `memory.free_alpha_hidden`, `target_room`. Its help is the docstring
written under the field, or the comment beside it, read from the source; its type is the
field's annotation. The command line's `--set KEY=VALUE`, an experiment file's `[agent]` table
(`cluttersearch experiment --config exp.toml`) and `cluttersearch config` are made from this
tree, so a new setting is one field with a docstring and appears everywhere. Values are
checked here, in one place, before any work starts: an unknown key, a value of the wrong
type, a non-finite number or one outside its field's bounds (`BOUNDS`) is a `ConfigError`
naming the file or option and the key.

An experiment file (TOML):

    [campaign]            # every key optional; the command line overrides each
    agents = ["baseline", "full"]
    scenes = ["D1", "D2", "D3"]
    seeds = 10            # trial seeds 0..9
    workers = 2
    out = "runs/d"        # relative to the current folder

    [agent]               # AgentConfig's fields ...
    target_room = 0.6

    [agent.planner]       # ... and its dataclasses' fields, as tables
    push_turn_deg = 30.0
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import textwrap
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A setting that cannot be used; the message names where it came from and the key."""


@dataclass(frozen=True)
class Setting:
    """key: dotted name under AgentConfig; kind: the field's type (a class, or a typing
    form such as float | None or tuple[float, float]); default: AgentConfig()'s value; doc:
    its help, one paragraph."""

    key: str
    kind: Any
    default: Any
    doc: str

    @property
    def type_name(self) -> str:
        return _type_name(self.kind)


BOUNDS: dict[str, tuple[float, float, str]] = {
    "voxel_size": (0.005, 0.1, "metres"),
    "planner.push_samples": (0, 1000, "closed"),
    "planner.slide_samples": (0, 1000, "closed"),
    "planner.pick_samples": (0, 100, "closed"),
    "planner.max_ik_checks": (1, 10000, "closed"),
    "planner.grasps_per_slide": (1, 50, "closed"),
    "planner.motion.max_samples": (1, 100000, "closed"),
    "planner.motion.shortcut_attempts": (0, 10000, "closed"),
    "planner.selection_rounds": (1, 20, "closed"),
    "target_check.min_points": (0, 1000000, "closed"),
    "completion_threshold": (0.0, 1.0, "open"),
    "completion_obstacle_threshold": (0.0, 1.0, "open"),
    "completion_max_depth": (0.0, 1.0, "open"),
    "target_room": (0.0, 1.0, "closed"),
    "completed_shadow_patience": (0, 1000, "closed"),
    "failed_pick_radius": (0.0, 1.0, "closed"),
    "failed_pick_yaw": (0.0, 180.0, "closed"),
    "sensor.hit": (0.0, 1.0, "open"),
    "sensor.miss": (0.0, 1.0, "open"),
    "sensor.occupancy_threshold": (0.0, 1.0, "open"),
    "sensor.clamp_min": (0.0, 1.0, "open"),
    "sensor.clamp_max": (0.0, 1.0, "open"),
    "planner.tau_greedy": (0.0, 1.0, "closed"),
    "planner.push_turn_deg": (0.0, 90.0, "closed"),
    "memory.free_alpha_hidden": (0.0, 1.0, "closed"),
    "detector.min_saturation": (0.0, 1.0, "closed"),
    "detector.min_value": (0.0, 1.0, "closed"),
    "detector.tau_target": (0.0, 1.0, "closed"),
    "execution.free_speed_fraction": (0.05, 1.0, "closed"),
    "planner.clear_margin": (0.0, 0.5, "metres"),
    "simulation.render_samples": (0, 16, "closed"),
    "simulation.noslip_iterations": (0, 100, "closed"),
}
"""Numeric settings with a range (low, high, "open" or "closed"; "metres" is closed); other
integers must be at least 0 and other numbers finite. The ranges of the counts and of the
voxel size keep every setting's work and memory bounded (a voxel of 5 mm is 8 times the
default grid; a million push samples a step would never finish)."""


def _type_name(kind: Any) -> str:
    if isinstance(kind, type):
        return kind.__name__
    return str(kind).replace("typing.", "").replace("NoneType", "None")


def field_docs(cls: type) -> dict[str, str]:
    """A dataclass's field -> its help: the string literal right under the field, else the
    comment on the field's line (empty when neither)."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    lines = source.splitlines()
    body = ast.parse(source).body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for i, node in enumerate(body):
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        name = node.target.id
        after = body[i + 1] if i + 1 < len(body) else None
        if (isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)):
            docs[name] = " ".join(after.value.value.split())
            continue
        line = lines[node.end_lineno - 1]
        if "#" in line:
            docs[name] = line.split("#", 1)[1].strip()
    return docs


def _is_config_class(kind: Any) -> bool:
    return isinstance(kind, type) and dataclasses.is_dataclass(kind)


def settings(root: type) -> list[Setting]:
    """Every leaf setting of the tree under the dataclass `root` (agent.AgentConfig), in
    field order (the tree's classes are not imported here: the agent imports this module)."""
    out: list[Setting] = []

    def walk(cls: type, instance: Any, prefix: str) -> None:
        hints = typing.get_type_hints(cls)
        docs = field_docs(cls)
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            kind = hints[f.name]
            value = getattr(instance, f.name)
            if _is_config_class(kind):
                walk(kind, value, f"{prefix}{f.name}.")
            else:
                out.append(Setting(prefix + f.name, kind, value, docs.get(f.name, "")))

    walk(root, root(), "")
    return out


def _bounded(key: str, value: float, where: str) -> None:
    if key not in BOUNDS:
        return
    low, high, how = BOUNDS[key]
    inside = low < value < high if how == "open" else low <= value <= high
    if not inside:
        brackets = ("(", ")") if how == "open" else ("[", "]")
        raise ConfigError(f"{where}: {key} = {value!r} must lie in "
                          f"{brackets[0]}{low:g}, {high:g}{brackets[1]}")


def convert(setting: Setting, value: Any, where: str) -> Any:
    """A value (from TOML, or the text of --set) as the setting's type, checked."""
    kind = setting.kind
    key = setting.key
    options = typing.get_args(kind) if isinstance(kind, types.UnionType) else (kind,)
    if type(None) in options:
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        options = tuple(o for o in options if o is not type(None))
    (target,) = options[:1] or (str,)
    origin = typing.get_origin(target)
    if origin is tuple:
        parts = typing.get_args(target)
        if isinstance(value, str):
            value = [v for v in value.replace("(", "").replace(")", "").split(",") if v.strip()]
        if not isinstance(value, (list, tuple)) or len(value) != len(parts):
            raise ConfigError(f"{where}: {key} expects {len(parts)} values "
                              f"({_type_name(target)}), got {value!r}")
        element = Setting(key, parts[0], None, "")
        return tuple(convert(element, v, where) for v in value)
    if target is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "on", "off", "1", "0"):
            return value.lower() in ("true", "on", "1")
        raise ConfigError(f"{where}: {key} expects true or false, got {value!r}")
    if target is int:
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise ConfigError(f"{where}: {key} expects an integer, got {value!r}")
        try:
            number = int(value)
        except ValueError:
            raise ConfigError(f"{where}: {key} expects an integer, got {value!r}") from None
        if abs(number) > 10 ** 9:
            raise ConfigError(f"{where}: {key} = {number} is out of range")
        if key not in BOUNDS and number < 0:
            raise ConfigError(f"{where}: {key} must be at least 0, got {number}")
        _bounded(key, float(number), where)
        return number
    if target is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ConfigError(f"{where}: {key} expects a number, got {value!r}")
        try:
            number = float(value)
        except (ValueError, OverflowError):
            raise ConfigError(f"{where}: {key} expects a number, got {value!r}") from None
        if not math.isfinite(number):
            raise ConfigError(f"{where}: {key} expects a finite number, got {value!r}")
        _bounded(key, number, where)
        return number
    if target is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: {key} expects text, got {value!r}")
        return value
    raise ConfigError(f"{where}: {key} ({_type_name(kind)}) cannot be set here")


RENAMED: dict[str, str] = {"resolution": "voxel_size"}
"""Settings renamed (old dotted key -> new, in the same table): `resolution`, the belief's voxel
edge in metres, became `voxel_size` in 0.11.0 (the word also meant the completion grid's voxels
per side and the camera's pixels). An old key given is refused with its new name; records
written before are read with the new names (experiments/campaign.py)."""


def _lookup(root: type, key: str, where: str) -> Setting:
    table = {s.key: s for s in settings(root)}
    if key not in table:
        close = ([RENAMED[key]] if key in RENAMED
                 else [k for k in table if k.split(".")[-1] == key.split(".")[-1]])
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ConfigError(f"{where}: no setting {key!r}{hint}; `cluttersearch config` lists "
                          "them all")
    return table[key]


def with_settings(config: Any, values: dict[str, Any], where: str) -> Any:
    """A copy of the AgentConfig with each dotted key set to its value (checked), the rest
    as in `config`; where: the file or option the values came from, for errors."""
    root = type(config)
    converted = {key: convert(_lookup(root, key, where), value, where)
                 for key, value in values.items()}

    def rebuild(instance: Any, prefix: str) -> Any:
        changes = {}
        for f in dataclasses.fields(instance):
            if not f.init:
                continue
            key = prefix + f.name
            value = getattr(instance, f.name)
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                if any(k.startswith(key + ".") for k in converted):
                    changes[f.name] = rebuild(value, key + ".")
            elif key in converted:
                changes[f.name] = converted[key]
        if not changes:
            return instance
        try:
            return dataclasses.replace(instance, **changes)
        except ValueError as exc:  # a dataclass's own check (SensorModel.rays)
            raise ConfigError(f"{where}: {exc}") from None

    return rebuild(config, "")


def parse_assignments(texts: list[str], where: str = "--set") -> dict[str, str]:
    """["planner.push_turn_deg=30", ...] -> {"planner.push_turn_deg": "30"}."""
    out: dict[str, str] = {}
    for text in texts:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{where} {text!r}: expected KEY=VALUE, such as "
                              "planner.push_turn_deg=30")
        out[key.strip()] = value.strip()
    return out


def _flatten(table: dict[str, Any], prefix: str, out: dict[str, Any]) -> None:
    for key, value in table.items():
        if isinstance(value, dict):
            _flatten(value, f"{prefix}{key}.", out)
        else:
            out[prefix + key] = value


CAMPAIGN_KEYS = {"agents": list, "scenes": list, "seeds": int, "workers": int, "out": str}


@dataclass
class ExperimentFile:
    """An experiment file read and checked: campaign: its [campaign] keys (CAMPAIGN_KEYS);
    agent: its [agent] settings, dotted."""

    path: Path
    campaign: dict[str, Any]
    agent: dict[str, Any]


MAX_FILE_BYTES = 1_000_000


def read_experiment(path: Path, root: type) -> ExperimentFile:
    """Read and check an experiment file (module docstring) whose [agent] table sets the
    fields of `root` (agent.AgentConfig); ConfigError names the file and key of anything
    wrong."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise ConfigError(f"{where}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_FILE_BYTES} bytes; not an experiment file")
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from None
    unknown = set(document) - {"campaign", "agent"}
    if unknown:
        raise ConfigError(f"{where}: unknown table or key {sorted(unknown)[0]!r} (expected "
                          "[campaign] and [agent])")
    campaign = document.get("campaign", {})
    agent = document.get("agent", {})
    if not isinstance(campaign, dict) or not isinstance(agent, dict):
        raise ConfigError(f"{where}: campaign and agent must be tables")
    for key, value in campaign.items():
        kind = CAMPAIGN_KEYS.get(key)
        if kind is None:
            raise ConfigError(f"{where}: [campaign] has no key {key!r} (keys: "
                              f"{', '.join(CAMPAIGN_KEYS)})")
        if kind is list:
            if (not isinstance(value, list) or not value
                    or not all(isinstance(v, str) and v for v in value)):
                raise ConfigError(f"{where}: [campaign] {key} must be a non-empty list of names")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 10_000:
                raise ConfigError(f"{where}: [campaign] {key} must be an integer from 1 to "
                                  f"10000, got {value!r}")
        elif not isinstance(value, str) or not value:
            raise ConfigError(f"{where}: [campaign] {key} must be a folder name")
    flat: dict[str, Any] = {}
    _flatten(agent, "", flat)
    for key in flat:
        _lookup(root, key, f"{where}: [agent]")
    return ExperimentFile(path, dict(campaign), flat)


def resolved(config: Any) -> dict[str, Any]:
    """The whole AgentConfig as a JSON-ready nested dict (what a record keeps); the shipped
    completion model by its file name, so that records do not depend on the checkout."""
    from .completion import model_name

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return {f.name: plain(getattr(value, f.name))
                    for f in dataclasses.fields(value) if f.init}
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    tree = plain(config)
    if tree.get("completion_model"):
        tree["completion_model"] = model_name(tree["completion_model"])
    return tree


def describe_settings(root: type, width: int = 100) -> str:
    """Every setting under `root` with its type, default and help (`cluttersearch config`)."""
    lines = []
    for s in settings(root):
        default = s.default
        if s.key == "completion_model" and default:
            default = f"shipped {Path(default).name}"
        lines.append(f"{s.key} ({s.type_name}) = {default!r}")
        if s.doc:
            lines.extend(textwrap.wrap(s.doc, width, initial_indent="    ",
                                       subsequent_indent="    "))
    return "\n".join(lines) + "\n"
