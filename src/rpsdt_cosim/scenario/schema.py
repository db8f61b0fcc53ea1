"""A small declarative schema for TOML tables, with errors that name the file and the key.

Why not a general validation library: the messages are the product here. Every problem names the file,
the dotted key, the value and what is expected, and suggests the closest known key for a typo.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario.settings import read_settings

_REQUIRED = object()


@dataclass(frozen=True)
class Field:
    """One scalar or list value.

    ``kind`` is one of ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"floats"`` (list of numbers),
    ``"strs"`` (list of strings), ``"scalar"`` (any number, bool or string), ``"scalars"`` (a scalar or a
    list of them).
    """

    kind: str
    default: Any = _REQUIRED
    min: float | None = None
    max: float | None = None
    positive: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED


@dataclass(frozen=True)
class Table:
    """A TOML table with known keys."""

    fields: Mapping[str, Field | Table | MapOf | FreeTable | Settings]
    required: bool = True
    doc: str = ""


@dataclass(frozen=True)
class MapOf:
    """A table of user-named tables of the same shape (``[substructures.<name>]``)."""

    item: Table
    required: bool = True
    min_items: int = 0
    #: A regular expression every entry's name must match in full, and what it means for the message.
    names: tuple[str, str] | None = None


@dataclass(frozen=True)
class FreeTable:
    """A table whose keys the user chooses (start values, role mappings); values are scalars."""

    value_kind: str = "scalar"
    required: bool = False


@dataclass(frozen=True)
class Settings:
    """A configuration table read into a frozen dataclass declared with :func:`.settings.setting`."""

    cls: type
    required: bool = False


@dataclass
class Where:
    """The location of a value, for messages."""

    file: Path
    path: list[str] = field(default_factory=list)

    def key(self, *more: str) -> str:
        return ".".join([*self.path, *more]) or "(top level)"

    def child(self, name: str) -> Where:
        return Where(self.file, [*self.path, name])

    def error(self, message: str, *more: str) -> ScenarioError:
        return ScenarioError(f"{self.file}: key '{self.key(*more)}': {message}")


def close_match_hint(name: str, known: list[str], what: str = "Known keys here") -> str:
    """`` Did you mean 'x'?`` for a close match, else the list of what is known."""
    match = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    if match:
        return f" Did you mean '{match[0]}'?"
    return f" {what}: {', '.join(sorted(known))}." if known else ""


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a table"}.get(type(value), type(value).__name__)


def _check_scalar(spec: Field, value: Any, where: Where, name: str) -> Any:
    kind = spec.kind
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise where.error(f"expected a number, got {_type_name(value)} ({value!r}).", name)
        value = float(value)
        if not math.isfinite(value):
            raise where.error(f"must be finite, got {value}.", name)
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise where.error(f"expected an integer, got {_type_name(value)} ({value!r}).", name)
    elif kind == "bool":
        if not isinstance(value, bool):
            raise where.error(f"expected true or false, got {_type_name(value)} ({value!r}).", name)
        return value
    elif kind == "str":
        if not isinstance(value, str):
            raise where.error(f"expected a string, got {_type_name(value)} ({value!r}).", name)
        if spec.choices is not None and value not in spec.choices:
            hint = close_match_hint(value, list(spec.choices))
            raise where.error(f"'{value}' is not one of {', '.join(spec.choices)}.{hint}", name)
        return value
    elif kind in ("floats", "strs"):
        if not isinstance(value, list):
            raise where.error(f"expected a list, got {_type_name(value)} ({value!r}).", name)
        if spec.length is not None and len(value) != spec.length:
            raise where.error(f"expected {spec.length} values, got {len(value)}.", name)
        item = Field("float" if kind == "floats" else "str", min=spec.min, max=spec.max, positive=spec.positive)
        return [_check_scalar(item, v, where, f"{name}[{i}]") for i, v in enumerate(value)]
    elif kind == "scalar":
        if not isinstance(value, (bool, int, float, str)):
            raise where.error(f"expected a number, boolean or string, got {_type_name(value)}.", name)
        return value
    elif kind == "scalars":  # a scalar or a (nested) list of them
        if isinstance(value, list):
            return [_check_scalar(spec, v, where, f"{name}[{i}]") for i, v in enumerate(value)]
        return _check_scalar(Field("scalar"), value, where, name)
    if spec.positive and value <= 0:
        raise where.error(f"must be > 0, got {value}.", name)
    if spec.min is not None and value < spec.min:
        raise where.error(f"must be >= {spec.min:g}, got {value}.", name)
    if spec.max is not None and value > spec.max:
        raise where.error(f"must be <= {spec.max:g}, got {value}.", name)
    return value


def validate_table(spec: Table, raw: Any, where: Where) -> dict[str, Any]:
    """Check ``raw`` against ``spec``; return a copy with defaults filled in."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where.file}: key '{where.key()}': expected a table, got {_type_name(raw)}.")
    known = list(spec.fields)
    for name in raw:
        if name not in spec.fields:
            raise where.error("unknown key." + close_match_hint(name, known), name)
    out: dict[str, Any] = {}
    for name, sub in spec.fields.items():
        present = name in raw
        if isinstance(sub, Field):
            if not present:
                if sub.required:
                    raise where.error(f"is required ({sub.doc or sub.kind}).", name)
                out[name] = sub.default
            else:
                out[name] = _check_scalar(sub, raw[name], where, name)
        elif isinstance(sub, Table):
            if not present and sub.required:
                raise where.error(f"the table [{where.key(name)}] is required.", name)
            out[name] = validate_table(sub, raw.get(name, {}), where.child(name))
        elif isinstance(sub, MapOf):
            value = raw.get(name, {})
            if not isinstance(value, dict):
                raise where.error(f"expected a table of named tables, got {_type_name(value)}.", name)
            if len(value) < sub.min_items and sub.required:
                raise where.error(f"needs at least {sub.min_items} entry.", name)
            if sub.names is not None:
                pattern, meaning = sub.names
                for k in value:
                    if re.fullmatch(pattern, k) is None:
                        raise where.child(name).error(f"the name {k!r} is not allowed: {meaning}.", k)
            out[name] = {k: validate_table(sub.item, v, where.child(name).child(k)) for k, v in value.items()}
        elif isinstance(sub, Settings):
            value = raw.get(name, {})
            if not isinstance(value, dict):
                raise where.error(f"expected a table, got {_type_name(value)}.", name)
            out[name] = read_settings(sub.cls, value, where.child(name))
        else:
            value = raw.get(name, {})
            if not isinstance(value, dict):
                raise where.error(f"expected a table, got {_type_name(value)}.", name)
            item = Field(sub.value_kind)
            out[name] = {k: _check_scalar(item, v, where.child(name), k) for k, v in value.items()}
    return out
