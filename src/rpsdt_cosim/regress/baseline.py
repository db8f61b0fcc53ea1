"""Baseline files: what a scenario's run produced once, with the tolerances a rerun must stay within.

A baseline is a small TOML file beside the scenarios (``scenarios/baselines/<name>.toml``), reviewed
like code::

    # Why this variant is reduced (the comment block at the top is kept by --update).
    [baseline]
    scenario = "../droptest.toml"            # relative to this file
    overrides = ["run.stop_time_s=0.5"]      # --set style, applied to the scenario
    created = 2025-01-31
    rpsdt_cosim = "0.1.0"

    [metrics]                                # dotted summary.json keys
    status = { value = "completed" }
    peak_contact_force_n = { value = 591.67, abs = 1e-9, rel = 1e-6 }
    contact_phases.count = { value = 1 }

    [channels.plate_z]                       # a logged signal, resampled
    topic = "/substructure/plate"
    key = "z"
    times_s = [...]
    values = [...]

A converge baseline has a ``[converge]`` table (``h_c`` ladder, ``transfer``, ``tolerance``) instead of
channels: its metrics are the keys of the ladder's result (``converged``, ``rows.0.peak_contact_force_n``,
``richardson.peak_contact_force_n.limit``; see ``regress.ladder``).

Reading validates every key and raises ``ScenarioError`` naming the file and the dotted key.
"""

from __future__ import annotations

import datetime
import itertools
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario.load import read_toml
from rpsdt_cosim.scenario.schema import Field, Table, Where, close_match_hint, validate_table

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

#: A metric value: what a flattened ``summary.json`` leaf can be (None is JSON null).
Scalar = bool | int | float | str

#: Tolerances --update writes for a new floating-point metric or channel. Runs are deterministic
#: (sensor noise is seeded), so a change beyond these is a change of the code or the model.
DEFAULT_REL = 1e-6
DEFAULT_ABS = 1e-9

#: Summary keys never compared: wall time varies, the message is prose, the name is the file's.
NEVER_COMPARED = ("wall_time_s", "message", "scenario")

_HEADER = Table({
    "scenario": Field("str", doc="path of the scenario file, relative to the baseline file"),
    "overrides": Field("strs", default=[], doc="--set style KEY=VALUE overrides applied to the scenario"),
    "created": Field("str", default="", doc="date of the last --update"),
    "rpsdt_cosim": Field("str", default="", doc="rpsdt-cosim version of the last --update"),
    "note": Field("str", default="", doc="why this variant, for reviewers"),
    "exclude": Field("strs", default=[], doc="summary keys (or key prefixes) not to compare"),
})
_METRIC = Table({
    "value": Field("scalar", default=None),
    "null": Field("bool", default=False, doc="the summary holds null (JSON) here"),
    "abs": Field("float", default=None, min=0.0),
    "rel": Field("float", default=None, min=0.0),
    "note": Field("str", default=""),
})
_CHANNEL = Table({
    "topic": Field("str", doc="MCAP topic, e.g. /substructure/plate"),
    "key": Field("str", doc="message key, e.g. z (dotted for nested objects)"),
    "index": Field("int", default=None, min=0, doc="component of a list-valued key"),
    "abs": Field("float", default=None, min=0.0),
    "rel": Field("float", default=None, min=0.0),
    "note": Field("str", default=""),
    "min": Field("float", default=None),
    "max": Field("float", default=None),
    "mean": Field("float", default=None),
    "rms": Field("float", default=None),
    "times_s": Field("floats", default=None),
    "values": Field("floats", default=None),
})
_CONVERGE = Table({
    "h_c": Field("floats", length=None, positive=True, doc="the ladder of contact steps (s), coarse first"),
    "transfer": Field("str", default="ideal", choices=("ideal", "emulated"), doc="transfer system of every rung"),
    "tolerance": Field("float", default=0.03, positive=True, doc="relative tolerance of the verdict's peak force"),
})
_TOP = ("baseline", "metrics", "channels", "converge")
_STATS = ("min", "max", "mean", "rms")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass
class MetricSpec:
    """One compared summary value.

    Attributes
    ----------
    value
        The stored value; None when not yet stored (``--update`` fills it) or when ``null``.
    null
        The summary held JSON null (a non-finite or undefined value).
    abs, rel
        Tolerances as stated in the file, or None for the defaults (see ``compare.tolerance``).
    """

    value: Scalar | None = None
    null: bool = False
    abs: float | None = None
    rel: float | None = None
    note: str = ""

    @property
    def stored(self) -> bool:
        return self.null or self.value is not None


@dataclass
class ChannelSpec:
    """One compared signal: a topic key resampled onto ``times_s``, plus statistics of the full record."""

    topic: str
    key: str
    index: int | None = None
    abs: float | None = None
    rel: float | None = None
    note: str = ""
    stats: dict[str, float] = field(default_factory=dict)
    times_s: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)

    @property
    def stored(self) -> bool:
        return bool(self.times_s)


@dataclass(frozen=True)
class ConvergeSpec:
    """``[converge]``: the baseline is a convergence ladder (``rpsdt-cosim converge``) of its scenario."""

    h_c_s: tuple[float, ...]
    transfer: str = "ideal"
    tolerance: float = 0.03


@dataclass
class Baseline:
    """A parsed baseline file. ``scenario_path`` is resolved; ``scenario`` is the text as written."""

    path: Path
    scenario: str
    overrides: list[str] = field(default_factory=list)
    created: str = ""
    version: str = ""
    note: str = ""
    exclude: list[str] = field(default_factory=list)
    header_comment: str = ""
    metrics: dict[str, MetricSpec] = field(default_factory=dict)
    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    converge: ConvergeSpec | None = None

    @property
    def scenario_path(self) -> Path:
        return (self.path.parent / self.scenario).resolve()

    @property
    def name(self) -> str:
        return self.path.stem

    def excluded(self, name: str) -> bool:
        """True for a summary key that is never compared or that ``exclude`` names (or a prefix of it)."""
        return any(name == e or name.startswith(e + ".") for e in (*NEVER_COMPARED, *self.exclude))


#: What to do with a baseline that cannot be read: the file is reviewed like code, so it is in version control.
_RESTORE = ("restore it from version control (git checkout -- FILE) or write it anew from a run with "
            "rpsdt-cosim regress SCENARIO --update")


def _read_baseline_toml(path: Path) -> dict[str, Any]:
    """The TOML of a baseline file, or one ``ScenarioError`` that names the file, the fault and the remedy."""
    hint = _RESTORE.replace("FILE", str(path))
    if path.is_dir():
        raise ScenarioError(f"baseline file {path} is a folder, not a file: regress reads every *.toml in the "
                            "baselines folder; rename or move it.")
    if not path.is_file():
        why = "a broken symbolic link" if path.is_symlink() else "missing"
        raise ScenarioError(f"baseline file {path} is {why}: {hint}.")
    try:
        with path.open("rb") as handle:
            data: dict[str, Any] = tomllib.load(handle)
            return data
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc}); the baseline is corrupt: {hint}.") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); the baseline is corrupt: {hint}.") from None
    except RecursionError:
        raise ScenarioError(f"{path}: arrays or tables nested too deep for a baseline; it is corrupt: {hint}.") \
            from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read ({exc.strerror}): {hint}.") from None


def is_baseline_file(path: Path) -> bool:
    """True for a TOML file with a ``[baseline]`` table (a scenario file has ``[scenario]`` instead)."""
    return "baseline" in read_toml(path)


def scenario_reference(baseline_path: Path, scenario_path: Path) -> str:
    """The ``scenario`` entry for a new baseline: the scenario's path relative to the baseline's folder."""
    rel = os.path.relpath(scenario_path.resolve(), baseline_path.parent.resolve())
    return Path(rel).as_posix()


def read_baseline(path: Path) -> Baseline:
    """Read and validate a baseline file.

    Raises
    ------
    ScenarioError
        The file is missing or not TOML, a key is unknown or has the wrong type, the scenario file does
        not exist, or a metric is excluded; the message names the file and the dotted key.
    """
    path = Path(path)
    raw = _read_baseline_toml(path)
    where = Where(path)
    for name in raw:
        if name not in _TOP:
            raise where.error("unknown table." + close_match_hint(name, list(_TOP)), name)
    if "baseline" not in raw:
        raise where.error("the table [baseline] is required (scenario = \"../<scenario>.toml\").", "baseline")
    head = dict(raw["baseline"]) if isinstance(raw["baseline"], dict) else raw["baseline"]
    if isinstance(head, dict) and isinstance(head.get("created"), datetime.date):
        head["created"] = head["created"].isoformat()
    h = validate_table(_HEADER, head, where.child("baseline"))
    base = Baseline(path=path, scenario=h["scenario"], overrides=list(h["overrides"]), created=h["created"],
                    version=h["rpsdt_cosim"], note=h["note"], exclude=list(h["exclude"]),
                    header_comment=_header_comment(path))
    if not base.scenario_path.is_file():
        raise where.error(f"the scenario file {base.scenario_path} does not exist (the path is relative to "
                          "the baseline file).", "baseline", "scenario")
    if "converge" in raw:
        base.converge = _converge(raw, where)
    for name, table in _metric_leaves(raw.get("metrics", {}), where.child("metrics"), []):
        mw = where.child("metrics").child(name)
        if base.excluded(name):
            raise mw.error("is never compared or is named in baseline.exclude; remove it or the exclusion.")
        if not name or any(not part.strip() for part in name.split(".")):
            raise mw.error("a metric needs a non-empty dotted summary key (e.g. peak_contact_force_n).")
        m = validate_table(_METRIC, table, mw)
        if isinstance(m["value"], float) and math.isnan(m["value"]):
            raise mw.error("value is nan, which equals nothing, so this check could never pass; store what the "
                           "summary holds (null = true for a JSON null) or rerun with --update.")
        if m["null"] and m["value"] is not None:
            raise mw.error("has both a value and null = true; keep one.")
        if isinstance(m["value"], (bool, str)) and (m["abs"] is not None or m["rel"] is not None):
            raise mw.error(f"abs and rel apply to numbers, but the value is {m['value']!r} (compared exactly).")
        base.metrics[name] = MetricSpec(m["value"], m["null"], m["abs"], m["rel"], m["note"])
    channels = raw.get("channels", {})
    if not isinstance(channels, dict):
        raise where.error("expected a table of [channels.<name>] tables.", "channels")
    for name, table in channels.items():
        cw = where.child("channels").child(name)
        c = validate_table(_CHANNEL, table, cw)
        times, values = c["times_s"] or [], c["values"] or []
        if len(times) != len(values):
            raise cw.error(f"times_s has {len(times)} entries but values has {len(values)}.", "times_s")
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise cw.error("times must increase strictly.", "times_s")
        stats = {k: c[k] for k in _STATS if c[k] is not None}
        base.channels[name] = ChannelSpec(c["topic"], c["key"], c["index"], c["abs"], c["rel"], c["note"],
                                          stats, list(times), list(values))
    return base


def _converge(raw: dict[str, Any], where: Where) -> ConvergeSpec:
    c = validate_table(_CONVERGE, raw["converge"], where.child("converge"))
    ladder = tuple(c["h_c"])
    if len(ladder) < 2:
        raise where.error(f"a ladder needs at least two contact steps (s), coarse first; got {list(ladder)}.",
                          "converge", "h_c")
    if any(b >= a for a, b in itertools.pairwise(ladder)):
        raise where.error(f"the steps must decrease (coarse first, the finest is the reference); got {list(ladder)}.",
                          "converge", "h_c")
    if raw.get("channels"):
        raise where.error("a converge baseline compares the ladder's metrics; remove the [channels] tables "
                          "(or the [converge] table, for a baseline of one run).", "channels")
    return ConvergeSpec(ladder, c["transfer"], c["tolerance"])


def _metric_leaves(node: Any, where: Where, prefix: list[str]) -> list[tuple[str, dict[str, Any]]]:
    """Flatten ``[metrics]``: a table whose entries are all tables is a namespace (dotted keys)."""
    if not isinstance(node, dict):
        raise where.error("expected a table { value = ..., abs = ..., rel = ... }.", *prefix)
    if prefix and (not node or not all(isinstance(v, dict) for v in node.values())):
        return [(".".join(prefix), node)]
    leaves: list[tuple[str, dict[str, Any]]] = []
    for key, value in node.items():
        leaves.extend(_metric_leaves(value, where, [*prefix, key]))
    return leaves


def _header_comment(path: Path) -> str:
    """The comment block at the top of the file (kept when --update rewrites it)."""
    lines: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#") or (not line.strip() and lines):
            lines.append(line)
        else:
            break
    return "\n".join(lines).strip()


def _scalar(value: Any) -> str:
    if isinstance(value, float):
        value = round_sig(value)
    return tomli_w.dumps({"v": value})[4:].strip()


def round_sig(value: float, digits: int = 12) -> float:
    """``value`` rounded to ``digits`` significant digits, so stored numbers stay readable."""
    return float(f"{value:.{digits}g}") if math.isfinite(value) else value


def _key(dotted: str) -> str:
    return ".".join(p if _BARE_KEY.match(p) else _scalar(p) for p in dotted.split("."))


def _inline(items: dict[str, Any]) -> str:
    return "{ " + ", ".join(f"{k} = {_scalar(v)}" for k, v in items.items()) + " }"


def _array(values: list[float], per_line: int = 6) -> str:
    rows = [", ".join(_scalar(v) for v in values[i:i + per_line]) for i in range(0, len(values), per_line)]
    return "[\n" + "".join(f"    {row},\n" for row in rows) + "]"


def _date(text: str) -> datetime.date | str:
    """A TOML date for an ISO date, else the text as it was written; today when empty."""
    try:
        return datetime.date.fromisoformat(text) if text else datetime.date.today()
    except ValueError:
        return text


def dumps_baseline(base: Baseline) -> str:
    """The TOML text of a baseline: header comment, ``[baseline]``, ``[metrics]`` inline, channels."""
    out = [base.header_comment, ""] if base.header_comment else []
    out.append("[baseline]")
    head: dict[str, Any] = {"scenario": base.scenario, "overrides": base.overrides}
    head.update({k: v for k, v in (("note", base.note), ("exclude", base.exclude)) if v})
    head["created"] = _date(base.created)
    head["rpsdt_cosim"] = base.version
    out += [f"{k} = {_scalar(v)}" for k, v in head.items()]
    if base.converge is not None:
        cv = base.converge
        out += ["", "[converge]", f"h_c = {_scalar(list(cv.h_c_s))}", f"transfer = {_scalar(cv.transfer)}",
                f"tolerance = {_scalar(cv.tolerance)}"]
    out += ["", "[metrics]"]
    for name, m in base.metrics.items():
        items: dict[str, Any] = {"null": True} if m.null else {"value": m.value}
        items.update({k: v for k, v in (("abs", m.abs), ("rel", m.rel)) if v is not None})
        if m.note:
            items["note"] = m.note
        out.append(f"{_key(name)} = {_inline(items)}")
    for name, c in base.channels.items():
        out += ["", f"[channels.{_key(name)}]", f"topic = {_scalar(c.topic)}", f"key = {_scalar(c.key)}"]
        extra = {"index": c.index, "abs": c.abs, "rel": c.rel, "note": c.note or None, **c.stats}
        out += [f"{k} = {_scalar(v)}" for k, v in extra.items() if v is not None]
        out += [f"times_s = {_array(c.times_s)}", f"values = {_array(c.values)}"]
    return "\n".join(out) + "\n"


def write_baseline(base: Baseline) -> None:
    """Write ``base`` to ``base.path`` (atomically); the text is parsed back first as a check."""
    text = dumps_baseline(base)
    tomllib.loads(text)  # a formatting slip fails here, not in the next CI run
    base.path.parent.mkdir(parents=True, exist_ok=True)
    tmp = base.path.with_suffix(".toml.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(base.path)
