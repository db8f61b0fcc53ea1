"""Expand a sweep into cases: the design points, the derived parameters, and each case's ``--set`` overrides.

Derived parameters (AAR scenarios)
----------------------------------
``closing_speed`` (m/s)
    sets ``start.closing_speed`` of the substructure that has it (the receiver).
``clock`` (o'clock, 1..12; fractions allowed)
    moves the receiver's aim point ``aim_x/aim_y/aim_z`` around the drogue axis. The base scenario's aim
    is taken as the 12 o'clock point. Frames: tanker body axes (x forward, y right, z down); the drogue
    frame D is pitched nose up by θ (``[clock] drogue_pitch_deg``), so ``R = R_y(θ)`` maps D to the tanker
    frame, ``R e_x = [cos θ, 0, -sin θ]`` (the axis) and ``R e_z = [sin θ, 0, cos θ]``. With the aim radius
    ``r`` (``[clock] aim_radius_m``), the 12 o'clock aim ``A12`` lies at ``-r e_z`` in D, so the foot of the
    axis at the aim's station is ``P = A12 + r R e_z``. Hit position ``k`` o'clock, ``φ = 2π k / 12``::

        aim(k) = P + r R (sin φ e_y - cos φ e_z) = P + r [-sin θ cos φ, sin φ, -cos θ cos φ]

    Sign convention: looking forward along the probe (+x), 12 o'clock is up (-z), 3 o'clock is to the
    right (+y), 6 o'clock is below the axis (the mirror of 12), 9 o'clock is -y. The approach distance
    stays as in the base scenario: the receiver still starts the same distance behind its aim.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, overload

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario import Scenario, load_scenario
from rpsdt_cosim.scenario.load import read_toml
from rpsdt_cosim.sweep.plan import DesignPoints, clean
from rpsdt_cosim.sweep.spec import ClockGeometry, SweepSpec, Value

AIM_KEYS = ("aim_x", "aim_y", "aim_z")


@dataclass(frozen=True)
class Case:
    """One expanded case: its id (the run folder's name), parameter values and every ``--set`` override."""

    case_id: str
    parameters: dict[str, Value]
    overrides: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {"case": self.case_id, "parameters": dict(self.parameters), "overrides": list(self.overrides)}


def design_points(spec: SweepSpec) -> list[dict[str, Value]]:
    """Every case's parameter values as a list (grid: last parameter varies fastest): for small sweeps and
    tests; the sweep itself reads them one at a time from :class:`DesignPoints`."""
    return list(DesignPoints(spec))


def clock_aim(aim12_m: Sequence[float], clock: float, geo: ClockGeometry) -> tuple[float, float, float]:
    """The aim point (tanker frame, m) at ``clock`` o'clock, from the 12 o'clock aim (see module docstring)."""
    theta = math.radians(geo.drogue_pitch_deg)
    phi = 2.0 * math.pi * clock / 12.0
    s, c, r = math.sin(theta), math.cos(theta), geo.aim_radius_m
    foot = (aim12_m[0] + r * s, aim12_m[1], aim12_m[2] + r * c)
    return (foot[0] - r * s * math.cos(phi), foot[1] + r * math.sin(phi), foot[2] - r * c * math.cos(phi))


def _format(value: Value) -> str:
    """A value as TOML text for ``--set`` (strings quoted, booleans lower case)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def _substructure_with(base_raw: dict[str, Any], keys: Sequence[str], spec: SweepSpec, param: str) -> str:
    subs = base_raw.get("substructures", {})
    for name, sub in subs.items():
        start = sub.get("start", {}) if isinstance(sub, dict) else {}
        if all(k in start for k in keys):
            return str(name)
    raise ScenarioError(f"{spec.path}: key 'parameters.{param}': the base scenario {spec.base} has no substructure "
                        f"with start values {', '.join(keys)}, so '{param}' cannot be set; use a dotted key.")


def _derived(name: str, value: Value, base_raw: dict[str, Any], spec: SweepSpec) -> list[str]:
    if isinstance(value, (bool, str)):
        raise ScenarioError(f"{spec.path}: key 'parameters.{name}': expected numbers, got {value!r}.")
    if name == "closing_speed":
        sub = _substructure_with(base_raw, ("closing_speed",), spec, name)
        return [f"substructures.{sub}.start.closing_speed={_format(value)}"]
    if not 0.0 < value <= 12.0:
        raise ScenarioError(f"{spec.path}: key 'parameters.clock': hit positions are 1..12 o'clock, got {value!r}.")
    sub = _substructure_with(base_raw, AIM_KEYS, spec, name)
    start = base_raw["substructures"][sub]["start"]
    aim = clock_aim([float(start[k]) for k in AIM_KEYS], float(value), spec.clock)
    return [f"substructures.{sub}.start.{k}={clean(v)!r}" for k, v in zip(AIM_KEYS, aim, strict=True)]


class CasePlan(Sequence[Case]):
    """The cases of a sweep, each built from its index when asked for: none is stored (see :mod:`.plan`)."""

    def __init__(self, spec: SweepSpec, quick: bool = False) -> None:
        self.spec, self.points = spec, DesignPoints(spec)
        self.n_cases = self.points.n_cases
        self._base_raw = read_toml(spec.base)
        self._common = (*spec.fixed, *(spec.quick if quick else ()))
        self._width = max(4, len(str(self.n_cases)))
        from rpsdt_cosim.sweep.spec import DERIVED

        for p in spec.parameters:  # each value of a derived parameter once, not each case: bounded work
            if p.name in DERIVED:
                for value in p.values or (p.low, p.high):
                    _derived(p.name, value, self._base_raw, spec)

    def __len__(self) -> int:
        return self.n_cases

    def case(self, i: int) -> Case:
        """Case ``i`` (0-based; its id counts from 1): the sweep's ``set``, ``quick``, then the parameters."""
        from rpsdt_cosim.sweep.spec import DERIVED

        point = self.points.point(i)
        overrides = list(self._common)
        for name, value in point.items():
            if name in DERIVED:
                overrides += _derived(name, value, self._base_raw, self.spec)
            else:
                overrides.append(f"{name}={_format(value)}")
        return Case(f"case_{i + 1:0{self._width}d}", point, tuple(overrides))

    @overload
    def __getitem__(self, i: int) -> Case: ...

    @overload
    def __getitem__(self, i: slice) -> list[Case]: ...

    def __getitem__(self, i: int | slice) -> Case | list[Case]:
        if isinstance(i, slice):
            return [self.case(k) for k in range(*i.indices(self.n_cases))]
        return self.case(i + self.n_cases if i < 0 else i)

    def __iter__(self) -> Iterator[Case]:
        return (self.case(k) for k in range(self.n_cases))


def expand(spec: SweepSpec, quick: bool = False) -> CasePlan:
    """Every case of the sweep with its overrides, lazily: a sequence whose cases are built when read."""
    return CasePlan(spec, quick)


#: Up to this many cases every one is checked before any runs; a larger sweep checks this many, evenly
#: spread over it (the first and the last among them), and a case that still fails ends as an error row.
CHECK_ALL = 2000


def checked_indices(n_cases: int, limit: int = CHECK_ALL) -> list[int]:
    """Which cases :func:`check_cases` loads: all of them, or ``limit`` spread evenly from first to last."""
    if n_cases <= limit:
        return list(range(n_cases))
    return sorted({round(k * (n_cases - 1) / (limit - 1)) for k in range(limit)})


def check_cases(spec: SweepSpec, cases: Sequence[Case]) -> list[Scenario]:
    """``load_scenario`` on every case before anything runs (on :func:`checked_indices` of a large sweep);
    the error names the case and its parameters."""
    from rpsdt_cosim.runner import load_checked  # here: the CLI imports this package to build its parser

    scenarios = []
    for n, k in enumerate(checked_indices(len(cases))):
        case = cases[k]
        # The FMUs are read once; again only for a case that changes an FMU path.
        check = n == 0 or any(".fmu=" in o for o in case.overrides)
        try:
            scenarios.append(load_checked(spec.base, case.overrides) if check
                             else load_scenario(spec.base, case.overrides))
        except ScenarioError as exc:
            raise ScenarioError(f"{spec.path}: {case.case_id} {case.parameters} is not a valid scenario: {exc}") \
                from exc
    return scenarios
