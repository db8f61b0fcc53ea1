"""Read what an FMU is without running it: FMI version, variables, capabilities.

Works for any FMI 2.0 or 3.0 FMU (ours or a third party's). Used by ``rpsdt-cosim inspect`` and by the
scenario checks that run before any FMU is instantiated.
"""

from __future__ import annotations

import math
import platform
import re
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

from rpsdt_cosim.errors import FmuError
from rpsdt_cosim.fmu.limits import check_unpacked_size

try:
    from fmpy import read_model_description
    from fmpy.model_description import ModelDescription
except ImportError as exc:  # pragma: no cover - fmpy is a hard dependency
    raise ImportError("rpsdt-cosim needs fmpy: pip install fmpy") from exc


@dataclass(frozen=True)
class VariableInfo:
    """One model variable as the model description declares it."""

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    unit: str | None
    start: str | None
    description: str | None
    min: float | None = None
    max: float | None = None
    #: Array dimensions (FMI 3.0), ``()`` for a scalar.
    shape: tuple[int, ...] = ()
    #: Enumeration items ``(name, value)``.
    items: tuple[tuple[str, int], ...] = ()

    @property
    def size(self) -> int:
        """How many scalar values the variable holds (1 for a scalar)."""
        return math.prod(self.shape) if self.shape else 1

    @property
    def kind(self) -> str:
        """``real``, ``integer``, ``boolean``, ``string``, ``binary`` or ``clock``: what values it takes."""
        return type_kind(self.type)

    def type_text(self) -> str:
        """The type with its dimensions, e.g. ``Float64[3]`` or ``Int32[2,2]``."""
        return self.type + (f"[{','.join(str(n) for n in self.shape)}]" if self.shape else "")


_KINDS = {"Real": "real", "Float64": "real", "Float32": "real", "Boolean": "boolean", "String": "string",
          "Binary": "binary", "Clock": "clock"}


def type_kind(fmi_type: str) -> str:
    """The kind of value an FMI type holds; every Int/UInt type, Integer and Enumeration is ``integer``."""
    return _KINDS.get(fmi_type, "integer")


def _number(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


@dataclass(frozen=True)
class Element:
    """A variable named in a scenario, or one element of an array variable (``y[2]``, 1-based)."""

    variable: VariableInfo
    #: Row-major position in the array (0-based), ``None`` for the whole variable.
    index: int | None

    @property
    def is_scalar(self) -> bool:
        return self.index is not None or not self.variable.shape


@dataclass(frozen=True)
class FmuInfo:
    """The facts about an FMU that the master and ``inspect`` need."""

    path: Path
    fmi_version: str
    model_name: str
    model_identifier: str
    guid: str
    generation_tool: str | None
    description: str | None
    variables: tuple[VariableInfo, ...]
    can_get_and_set_state: bool
    can_serialize_state: bool
    can_handle_variable_step: bool
    might_return_early: bool
    has_event_mode: bool
    default_step_s: float | None
    platforms: tuple[str, ...]
    can_interpolate_inputs: bool = False

    @property
    def is_fmi3(self) -> bool:
        return self.fmi_version.startswith("3")

    def variable(self, name: str) -> VariableInfo | None:
        for var in self.variables:
            if var.name == name:
                return var
        return None

    def names(self) -> list[str]:
        return [v.name for v in self.variables]

    def element(self, text: str) -> Element | None:
        """The variable or array element a scenario names (``v``, ``y[2]``, ``A[1,2]``), or ``None``.

        Indices are 1-based, one per dimension (FMI 3.0 arrays are row-major). Raises ``ValueError`` for an
        index outside the array or an element of a scalar.
        """
        var = self.variable(text)
        if var is not None:
            return Element(var, None)
        match = _ELEMENT.fullmatch(text)
        if match is None:
            return None
        var = self.variable(match.group(1))
        if var is None:
            return None
        indices = [int(i) for i in match.group(2).split(",")]
        if not var.shape:
            raise ValueError(f"'{var.name}' is a scalar ({var.type}), so it has no element {text}")
        if len(indices) != len(var.shape) or any(not 1 <= i <= n for i, n in zip(indices, var.shape, strict=False)):
            raise ValueError(f"'{var.name}' is {var.type_text()}: {text} is outside it (indices start at 1)")
        flat = 0
        for i, n in zip(indices, var.shape, strict=True):
            flat = flat * n + (i - 1)
        return Element(var, flat)


_ELEMENT = re.compile(r"(.+)\[\s*(\d+(?:\s*,\s*\d+)*)\s*\]")


def current_platform() -> str:
    """The FMI 2.0 binaries folder name for this machine (``linux64``, ``darwin64``, ``win64``)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    if system == "Linux":
        return "linux" + bits
    if system == "Darwin":
        return "darwin64"
    return "win" + bits


def _binary_platforms(names: list[str]) -> tuple[str, ...]:
    found = set()
    for name in names:
        parts = name.split("/")
        if len(parts) >= 3 and parts[0] == "binaries" and parts[2]:
            found.add(parts[1])
    return tuple(sorted(found))


def fmi3_platform() -> str:
    """This machine's FMI 3.0 binaries folder, e.g. ``x86_64-linux``."""
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(machine, machine)
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "windows"}.get(platform.system(), "linux")
    return f"{arch}-{system}"


def describe_fmu(path: Path) -> FmuInfo:
    """Read an FMU's model description and check that it can run on this machine.

    Raises
    ------
    FmuError
        If the file is missing, is not a zip archive, has an invalid model description, is not a
        co-simulation FMU, or carries no binary for this platform.
    """
    path = Path(path)
    if not path.is_file():
        raise FmuError(f"FMU file {path} does not exist: build it (rpsdt-cosim build-fmus) or fix the path.")
    if not zipfile.is_zipfile(path):
        raise FmuError(f"FMU file {path} is not a zip archive, so it is not an FMU: rebuild or replace it.")
    try:
        md: ModelDescription = read_model_description(str(path), validate=True)
    except Exception as exc:  # fmpy raises bare Exception with the validation problems
        raise FmuError(f"FMU {path}: the model description is invalid: {exc}") from exc
    if md.coSimulation is None:
        raise FmuError(
            f"FMU {path} ({md.modelName}) has no co-simulation interface; rpsdt-cosim steps co-simulation FMUs "
            "only. Export it for co-simulation."
        )
    with zipfile.ZipFile(path) as archive:
        check_unpacked_size(path, archive)
        platforms = _binary_platforms(archive.namelist())
    wanted = fmi3_platform() if md.fmiVersion.startswith("3") else current_platform()
    if wanted not in platforms:
        listed = ", ".join(platforms) if platforms else "none"
        raise FmuError(
            f"FMU {path} has no binary for this platform ({wanted}); it carries: {listed}. "
            "Rebuild it from its sources for this machine."
        )
    cs = md.coSimulation
    variables = tuple(
        VariableInfo(
            name=v.name,
            value_reference=int(v.valueReference),
            type=str(v.type),
            causality=str(v.causality),
            variability=str(v.variability),
            unit=v.unit if v.unit else (v.declaredType.unit if v.declaredType is not None else None),
            start=None if v.start is None else str(v.start),
            description=v.description,
            min=_number(v.min if v.min is not None else (v.declaredType.min if v.declaredType else None)),
            max=_number(v.max if v.max is not None else (v.declaredType.max if v.declaredType else None)),
            shape=tuple(int(n) for n in (v.shape or ())),
            items=tuple((str(i.name), int(i.value)) for i in (v.declaredType.items if v.declaredType else ())
                        if i.value is not None),
        )
        for v in md.modelVariables
    )
    step = md.defaultExperiment.stepSize if md.defaultExperiment is not None else None
    return FmuInfo(
        path=path,
        fmi_version=str(md.fmiVersion),
        model_name=str(md.modelName),
        model_identifier=str(cs.modelIdentifier),
        guid=str(md.guid if md.guid is not None else md.instantiationToken),
        generation_tool=md.generationTool,
        description=md.description,
        variables=variables,
        can_get_and_set_state=bool(cs.canGetAndSetFMUstate),
        can_serialize_state=bool(cs.canSerializeFMUstate),
        # Both FMI 2.0 and 3.0 declare it (default false); an FMU without it wants one constant step.
        can_handle_variable_step=bool(cs.canHandleVariableCommunicationStepSize),
        can_interpolate_inputs=bool(getattr(cs, "canInterpolateInputs", False)) and md.fmiVersion.startswith("2"),
        might_return_early=bool(cs.mightReturnEarlyFromDoStep),
        has_event_mode=bool(getattr(cs, "hasEventMode", False)),
        default_step_s=None if step is None else float(step),
        platforms=platforms,
    )


def format_info(info: FmuInfo) -> str:
    """Human-readable report for ``rpsdt-cosim inspect``."""

    def yes(flag: bool) -> str:
        return "yes" if flag else "no"

    lines = [
        f"FMU            {info.path}",
        f"model          {info.model_name} ({info.model_identifier})",
        f"FMI version    {info.fmi_version}, co-simulation",
        f"generated by   {info.generation_tool or '-'}",
        f"platforms      {', '.join(info.platforms)}",
        "capabilities   "
        f"get/set state: {yes(info.can_get_and_set_state)}, "
        f"serialize state: {yes(info.can_serialize_state)}, "
        f"variable step: {yes(info.can_handle_variable_step)}, "
        f"early return: {yes(info.might_return_early)}, "
        f"event mode: {yes(info.has_event_mode)}",
    ]
    if info.description:
        lines.append(f"description    {info.description}")
    if info.default_step_s is not None:
        lines.append(f"default step   {info.default_step_s:g} s")
    rows = [("name", "causality", "variability", "type", "unit", "min..max", "start")]
    order = {"parameter": 0, "calculatedParameter": 1, "input": 2, "output": 3, "local": 4, "independent": 5}
    for var in sorted(info.variables, key=lambda v: (order.get(v.causality, 9), v.value_reference)):
        rows.append((var.name, var.causality, var.variability, var.type_text(), var.unit or "",
                     _range_text(var), var.start or ""))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines.append("")
    lines.append(f"{len(info.variables)} variables:")
    for idx, row in enumerate(rows):
        lines.append("  " + "  ".join(cell.ljust(widths[i]) for i, cell in enumerate(row)).rstrip())
        if idx == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _range_text(var: VariableInfo) -> str:
    """``min..max`` (either side may be open), or the items of an Enumeration."""
    if var.items:
        return "{" + ",".join(f"{n}={v}" for n, v in var.items) + "}"
    if var.min is None and var.max is None:
        return ""
    return ("" if var.min is None else f"{var.min:g}") + ".." + ("" if var.max is None else f"{var.max:g}")
