"""Typed configuration tables: one declaration per key, read into a frozen dataclass with file/key messages.

A configuration table (``[transfer.controller]``, ``[transfer.sslc]``, ...) is a frozen dataclass whose
fields are declared with :func:`setting`: the default, the unit, the bounds and a line of meaning.  That one
declaration serves three readers:

* :func:`read_settings`, which turns the TOML table into the dataclass at load time (a typo gets the
  closest key, a value out of bounds gets the file, the key, the bound and the unit);
* :func:`check_bounds`, called from the dataclass's ``__post_init__``, so an object built in code obeys the
  same bounds (with a ``TransferError``, as the transfer system's own checks raise);
* :func:`setting_rows`, from which ``tools/config_tables.py`` writes docs/configuration.md.

A field declared with plain ``dataclasses.field`` (or a plain default) is not a key of the table: the
loader fills it (:func:`read_settings`'s ``fixed``) or the object keeps its default.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

from rpsdt_cosim.errors import RpsdtError, ScenarioError, TransferError
from rpsdt_cosim.spatial import Pose


class Where(Protocol):
    """Where a table is, for messages (:class:`rpsdt_cosim.scenario.schema.Where`)."""

    file: Path

    def key(self, *more: str) -> str: ...

    def error(self, message: str, *more: str) -> ScenarioError: ...

T = TypeVar("T")
_META = "rpsdt_setting"
_MISSING: Any = dataclasses.MISSING
KINDS = ("float", "int", "bool", "str", "floats", "pose")


@dataclass(frozen=True)
class Setting:
    """What a key is: its kind, unit, bounds, allowed values and meaning (the field's default is its own)."""

    kind: str
    unit: str = ""
    min: float | None = None  # inclusive
    max: float | None = None  # inclusive
    above: float | None = None  # exclusive lower bound (``positive`` is ``above=0``)
    length: int | None = None  # for ``floats``
    choices: tuple[str, ...] | None = None
    doc: str = ""

    def bounds_text(self) -> str:
        """``> 0``, ``0 .. 1``, ``>= 1``, ``one of a, b`` or "" (for messages and the docs)."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        low = f"> {self.above:g}" if self.above is not None else f">= {self.min:g}" if self.min is not None else ""
        if self.max is None:
            return low
        return f"{low.replace('>= ', '')} .. {self.max:g}" if low.startswith(">= ") else \
            f"{low} and <= {self.max:g}" if low else f"<= {self.max:g}"


class SettingError(TransferError):
    """A cross-key check in a settings ``__post_init__`` that names the key to change.

    A ``TransferError`` for an object built in code; :func:`read_settings` reports it with file and key.
    """

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


def setting(default: Any = _MISSING, unit: str = "", *, kind: str = "", min: float | None = None,
            max: float | None = None, positive: bool = False, above: float | None = None,
            length: int | None = None, choices: tuple[str, ...] | None = None, doc: str = "",
            default_factory: Callable[[], Any] | None = None) -> Any:
    """A dataclass field that is a key of its table; ``kind`` is inferred from the default when omitted."""
    sample = default_factory() if default_factory is not None else default
    kind = kind or _infer_kind(sample)
    if kind not in KINDS:
        raise TypeError(f"setting kind {kind!r} is not one of {KINDS}")
    meta = {_META: Setting(kind, unit, min, max, 0.0 if positive else above, length, choices, doc)}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _infer_kind(value: Any) -> str:
    for kind, types in (("bool", bool), ("int", int), ("float", float), ("str", str), ("pose", Pose)):
        if isinstance(value, types):
            return kind
    if isinstance(value, tuple):
        return "floats"
    raise TypeError(f"give the kind of a setting whose default is {value!r}")


def declared(cls: type) -> Iterator[tuple[str, Setting, Any]]:
    """``(key, Setting, default)`` for every key of a settings class, in declaration order."""
    for f in dataclasses.fields(cls):
        spec = f.metadata.get(_META)
        if isinstance(spec, Setting):
            factory = f.default_factory
            default = factory() if callable(factory) else f.default
            yield f.name, spec, default


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a table"}.get(type(value), type(value).__name__)


def _out_of_bounds(spec: Setting, value: float) -> str:
    """Why ``value`` breaks the bounds, or ""."""
    if not math.isfinite(value):
        return "must be finite"
    if spec.above is not None and not value > spec.above:
        return f"must be > {spec.above:g}"
    if spec.min is not None and value < spec.min:
        return f"must be >= {spec.min:g}"
    if spec.max is not None and value > spec.max:
        return f"must be <= {spec.max:g}"
    return ""


def _convert(spec: Setting, value: Any) -> tuple[Any, str]:
    """The typed value and "", or None and what is wrong (type, length, bounds), for one TOML value."""
    kind, unit = spec.kind, f" {spec.unit}" if spec.unit and spec.unit != "1" else ""
    if kind in ("float", "int"):
        number = int if kind == "int" else (int, float)
        if isinstance(value, bool) or not isinstance(value, number):
            wanted = "an integer" if kind == "int" else "a number"
            return None, f"expected {wanted}, got {_type_name(value)} ({value!r})"
        why = _out_of_bounds(spec, value)
        return (float(value) if kind == "float" else value), (f"{why}{unit}, got {value}{unit}" if why else "")
    if kind == "bool":
        return (value, "") if isinstance(value, bool) else \
            (None, f"expected true or false, got {_type_name(value)} ({value!r})")
    if kind == "str":
        if not isinstance(value, str):
            return None, f"expected a string, got {_type_name(value)} ({value!r})"
        if spec.choices is not None and value not in spec.choices:
            hint = difflib.get_close_matches(value, spec.choices, n=1, cutoff=0.6)
            return None, (f"'{value}' is not one of {', '.join(spec.choices)}."
                          + (f" Did you mean '{hint[0]}'?" if hint else ""))
        return value, ""
    length = 7 if kind == "pose" else spec.length
    if not isinstance(value, list):
        return None, f"expected a list, got {_type_name(value)} ({value!r})"
    if length is not None and len(value) != length:
        return None, f"expected {length} values, got {len(value)}"
    items = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            return None, f"[{i}]: expected a number, got {_type_name(item)} ({item!r})"
        why = _out_of_bounds(spec, item) if kind == "floats" else "" if math.isfinite(item) else "must be finite"
        if why:
            return None, f"[{i}]: {why}{unit}, got {item}{unit}"
        items.append(float(item))
    if kind == "pose":
        try:
            return Pose.from_list(items), ""
        except ValueError as exc:
            return None, f"not a pose [x, y, z, qw, qx, qy, qz]: {exc}"
    return tuple(items), ""


def _what_to_do(spec: Setting) -> str:
    bounds = spec.bounds_text()
    unit = f" ({spec.unit})" if spec.unit and spec.unit != "1" else ""
    meaning = f": {spec.doc}" if spec.doc else ""
    return f" Set a value {bounds}{unit}{meaning}." if bounds else (f" ({spec.doc})" if spec.doc else "")


def read_settings(cls: type[T], table: Any, where: Where, fixed: Mapping[str, Any] | None = None) -> T:
    """The table as ``cls``: unknown keys with the closest name, types, lengths and bounds by key.

    ``where`` names the file and the table; ``fixed`` sets fields that are not keys (the probe-drogue's
    scale from ``transfer.geometric_scale``).  A key in the class's ``REFUSED`` map is refused with its
    reason; the class's own ``__post_init__`` checks across keys.
    """
    if not isinstance(table, dict):
        raise where.error(f"expected a table, got {_type_name(table)}.")
    keys = {name: spec for name, spec, _ in declared(cls)}
    refused: Mapping[str, str] = getattr(cls, "REFUSED", {})
    kwargs: dict[str, Any] = dict(fixed or {})
    for name, value in table.items():
        if name in refused:
            raise where.error(refused[name], name)
        spec = keys.get(name)
        if spec is None:
            match = difflib.get_close_matches(name, list(keys), n=1, cutoff=0.6)
            hint = f" Did you mean '{match[0]}'?" if match else f" Known keys here: {', '.join(keys)}."
            raise where.error("unknown key." + hint, name)
        typed, problem = _convert(spec, value)
        if problem:
            raise where.error(problem + ("." if not problem.endswith((".", "?")) else "")
                              + (_what_to_do(spec) if "must be" in problem else ""), name)
        kwargs[name] = typed
    try:
        return cls(**kwargs)
    except SettingError as exc:
        raise where.error(exc.message, exc.key) from None
    except (TypeError, ValueError, RpsdtError) as exc:
        raise ScenarioError(f"{where.file}: table [{where.key()}]: {exc}") from None


def check_bounds(obj: Any, label: str, cls: type | None = None) -> None:
    """Raise ``TransferError`` if a declared key of ``obj`` (or of ``cls``'s keys on ``obj``) is out of bounds.

    For objects built in code; a scenario's values were checked by :func:`read_settings` with file and key.
    """
    for name, spec, _ in declared(cls or type(obj)):
        value = getattr(obj, name)
        if value is None or spec.kind not in ("float", "int", "floats"):
            continue
        for item in (value if spec.kind == "floats" else (value,)):
            why = _out_of_bounds(spec, item)
            if why:
                meaning = f" ({spec.doc})" if spec.doc else ""
                raise TransferError(f"{label} {name}{meaning} {why}, got {item}")
        if spec.kind == "floats" and spec.length is not None and len(value) != spec.length:
            raise TransferError(f"{label} {name} needs {spec.length} values, got {value}")


def setting_rows(cls: type) -> list[tuple[str, str, str, str, str, str]]:
    """``(key, type, unit, bounds, default, meaning)`` for each key of ``cls``, for the docs."""
    rows = []
    for name, spec, default in declared(cls):
        kind = {"floats": f"{spec.length} numbers" if spec.length else "list of numbers",
                "pose": "pose [x, y, z, qw, qx, qy, qz]"}.get(spec.kind, spec.kind)
        rows.append((name, kind, spec.unit, spec.bounds_text(), _default_text(default), spec.doc))
    return rows


def _default_text(value: Any) -> str:
    if value is None:
        return "(see meaning)"
    if isinstance(value, Pose):
        return "[" + ", ".join(f"{v:g}" for v in value.to_list()) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return f"{value:g}"
