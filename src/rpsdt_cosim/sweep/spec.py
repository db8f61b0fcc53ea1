"""Read and validate a sweep file: a base scenario plus the parameters to vary.

A sweep file (TOML)::

    [sweep]
    name = "clock"                       # default: the file's stem
    base = "aar_12oclock.toml"           # the base scenario, relative to this file
    design = "grid"                      # "grid" (every combination) or "lhs" (Latin hypercube)
    samples = 20                         # lhs only: number of cases
    seed = 1                             # lhs only: the sample is the same for the same seed
    set = ["transfer.kind=ideal"]        # overrides applied to every case (as --set takes them)
    quick = ["run.stop_time_s=0.5"]      # extra overrides under --quick

    [parameters]                         # dotted scenario keys (quoted) or derived parameters
    clock = { values = [12, 3, 6, 9] }                   # a list
    closing_speed = { start = 1.0, stop = 2.0, num = 3 }  # a range: num points, ends included
    "steps.h_c" = { start = 1e-4, stop = 4e-4, step = 1e-4 }  # a range by step, stop included

    [clock]                              # optional: the drogue geometry of the derived `clock`
    drogue_pitch_deg = 2.18
    aim_radius_m = 0.244

    [results]                            # optional
    metrics = ["peak_contact_force_n"]   # metrics plotted against each parameter
    rank = "peak_contact_force_n"        # default of --rank
    top = 5                              # default of --top

A Latin hypercube samples a range without ``num``/``step`` continuously over [start, stop]; a list or
a stepped range is sampled by stratified index over its values. Every error names the file and the key
and raises ``ScenarioError`` (exit code 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario.load import read_toml
from rpsdt_cosim.scenario.schema import close_match_hint

DERIVED = ("clock", "closing_speed")
"""Named derived parameters (see ``rpsdt_cosim.sweep.expand``)."""

_SECTIONS = ("sweep", "parameters", "clock", "results")
_SWEEP_KEYS = ("name", "base", "design", "samples", "seed", "set", "quick")
_PARAM_KEYS = ("values", "start", "stop", "num", "step")
_RESULT_KEYS = ("metrics", "rank", "top")
DEFAULT_METRICS = ("peak_contact_force_n", "estimated_lab_time_s", "drogue_max_pitch_deg")

Value = float | int | str | bool


@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    ``values`` holds the discrete values (a list or a range with ``num``/``step``); ``values`` is empty
    for a continuous range ``[low, high]`` (only a Latin hypercube samples those).
    """

    name: str
    values: tuple[Value, ...] = ()
    low: float = math.nan
    high: float = math.nan

    @property
    def continuous(self) -> bool:
        return not self.values


@dataclass(frozen=True)
class ClockGeometry:
    """The trimmed drogue of the derived ``clock`` parameter (tanker frame: x forward, y right, z down).

    ``drogue_pitch_deg`` is the drogue's trim pitch (nose up positive) and ``aim_radius_m`` the distance of
    the 12 o'clock aim from the drogue axis (0.8 of the 0.305 m canopy rim radius in aar_12oclock.toml).
    """

    drogue_pitch_deg: float = 2.18  # the default hose FMU's trim with the canopy normal force (hd_trim.c)
    aim_radius_m: float = 0.244


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file."""

    path: Path
    name: str
    base: Path
    design: str
    parameters: tuple[Parameter, ...]
    samples: int = 0
    seed: int = 0
    fixed: tuple[str, ...] = ()
    quick: tuple[str, ...] = ()
    clock: ClockGeometry = field(default_factory=ClockGeometry)
    metrics: tuple[str, ...] = DEFAULT_METRICS
    rank: str = ""
    top: int = 10


def _err(path: Path, key: str, message: str) -> ScenarioError:
    return ScenarioError(f"{path}: key '{key}': {message}")


def _table(raw: dict[str, Any], name: str, path: Path) -> dict[str, Any]:
    value = raw.get(name, {})
    if not isinstance(value, dict):
        raise _err(path, name, f"expected a table [{name}], got {value!r}.")
    return value


def _unknown(table: dict[str, Any], known: tuple[str, ...], path: Path, prefix: str) -> None:
    for key in table:
        if key not in known:
            raise _err(path, f"{prefix}{key}", "unknown key." + close_match_hint(key, list(known)))


def _number(value: Any, path: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(path, key, f"expected a finite number, got {value!r}.")
    return float(value)


def _strings(value: Any, path: Path, key: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _err(path, key, f"expected a list of strings, got {value!r}.")
    for item in value:
        if "=" not in item and key.endswith(("set", "quick")):
            raise _err(path, key, f"{item!r}: expected KEY=VALUE, for example \"run.stop_time_s=1.0\".")
    return tuple(value)


def _range_values(start: float, stop: float, table: dict[str, Any], path: Path, key: str) -> tuple[Value, ...]:
    if "num" in table:
        num = table["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise _err(path, f"{key}.num", f"expected an integer >= 1, got {num!r}.")
        if num == 1:
            return (start,)
        return tuple(start + (stop - start) * i / (num - 1) for i in range(num))
    step = _number(table["step"], path, f"{key}.step")
    if step == 0 or (stop - start) * step < 0:
        raise _err(path, f"{key}.step", f"step {step:g} never gets from start {start:g} to stop {stop:g}.")
    count = math.floor((stop - start) / step + 1e-9) + 1  # stop included when it lies on the grid
    if all(isinstance(table[k], int) and not isinstance(table[k], bool) for k in ("start", "stop", "step")):
        return tuple(int(start) + i * int(step) for i in range(count))  # integers stay integers (1..12 o'clock)
    return tuple(start + i * step for i in range(count))


def _parameter(name: str, table: dict[str, Any], path: Path) -> Parameter:
    key = f"parameters.{name}"
    _unknown(table, _PARAM_KEYS, path, f"{key}.")
    if "values" in table:
        if set(table) != {"values"}:
            raise _err(path, key, "give either values = [...] or start/stop with num or step, not both.")
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise _err(path, f"{key}.values", f"expected a non-empty list, got {values!r}.")
        for i, v in enumerate(values):
            if not isinstance(v, (bool, int, float, str)):
                raise _err(path, f"{key}.values[{i}]", f"expected a number, boolean or string, got {v!r}.")
        return Parameter(name, tuple(values))
    for end in ("start", "stop"):
        if end not in table:
            raise _err(path, key, f"needs values = [...] or start and stop (missing '{end}').")
    start, stop = _number(table["start"], path, f"{key}.start"), _number(table["stop"], path, f"{key}.stop")
    if "num" in table and "step" in table:
        raise _err(path, key, "give num or step, not both.")
    if "num" not in table and "step" not in table:
        if stop <= start:
            raise _err(path, f"{key}.stop", f"must be above start ({start:g}), got {stop:g}.")
        return Parameter(name, (), start, stop)
    return Parameter(name, _range_values(start, stop, table, path, key), start, stop)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, dict[str, Any]]:
    """``steps.h_c = {...}`` (nested) and ``"steps.h_c" = {...}`` (quoted) name the same parameter."""
    out: dict[str, dict[str, Any]] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value and not set(value) & set(_PARAM_KEYS):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def _clock(raw: dict[str, Any], path: Path) -> ClockGeometry:
    table = _table(raw, "clock", path)
    _unknown(table, ("drogue_pitch_deg", "aim_radius_m"), path, "clock.")
    geo = ClockGeometry()
    pitch = _number(table.get("drogue_pitch_deg", geo.drogue_pitch_deg), path, "clock.drogue_pitch_deg")
    radius = _number(table.get("aim_radius_m", geo.aim_radius_m), path, "clock.aim_radius_m")
    if radius <= 0:
        raise _err(path, "clock.aim_radius_m", f"must be > 0, got {radius:g}.")
    return ClockGeometry(pitch, radius)


def load_sweep(path: Path) -> SweepSpec:
    """Read and validate a sweep file; raise ``ScenarioError`` naming the file and key."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"sweep file {path} does not exist.")
    raw = read_toml(path)
    _unknown(raw, _SECTIONS, path, "")
    sw = _table(raw, "sweep", path)
    _unknown(sw, _SWEEP_KEYS, path, "sweep.")
    if "base" not in sw or not isinstance(sw["base"], str):
        raise _err(path, "sweep.base", "is required: the base scenario file, relative to the sweep file.")
    base = (path.parent / sw["base"]).resolve()
    if not base.is_file():
        raise _err(path, "sweep.base", f"the base scenario {base} does not exist.")
    name = sw.get("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name:
        raise _err(path, "sweep.name", f"expected a non-empty name without '/', got {name!r}.")
    design = sw.get("design", "grid")
    if design not in ("grid", "lhs"):
        raise _err(path, "sweep.design", f"'{design}' is not one of grid, lhs.")
    samples, seed = sw.get("samples", 0), sw.get("seed", 0)
    for key, value, low in (("samples", samples, 1 if design == "lhs" else 0), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise _err(path, f"sweep.{key}", f"expected an integer >= {low}, got {value!r}.")
    params_raw = _flatten(_table(raw, "parameters", path))
    if not params_raw:
        raise _err(path, "parameters", "name at least one parameter to vary, e.g. clock = { values = [12, 3] }.")
    params = []
    for pname, ptable in params_raw.items():
        if not isinstance(ptable, dict):
            raise _err(path, f"parameters.{pname}", f"expected a table such as {{ values = [...] }}, got {ptable!r}.")
        param = _parameter(pname, ptable, path)
        if design == "grid" and param.continuous:
            raise _err(path, f"parameters.{pname}", "a grid needs discrete values: add num or step to the range.")
        params.append(param)
    res = _table(raw, "results", path)
    _unknown(res, _RESULT_KEYS, path, "results.")
    metrics = _strings(res.get("metrics", list(DEFAULT_METRICS)), path, "results.metrics")
    rank = res.get("rank", "")
    top = res.get("top", 10)
    if not isinstance(rank, str):
        raise _err(path, "results.rank", f"expected a summary metric name, got {rank!r}.")
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise _err(path, "results.top", f"expected an integer >= 1, got {top!r}.")
    return SweepSpec(path=path, name=name, base=base, design=design, parameters=tuple(params), samples=samples,
                     seed=seed, fixed=_strings(sw.get("set", []), path, "sweep.set"),
                     quick=_strings(sw.get("quick", []), path, "sweep.quick"), clock=_clock(raw, path),
                     metrics=metrics, rank=rank, top=top)
