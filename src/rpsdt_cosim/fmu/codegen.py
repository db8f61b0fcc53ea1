"""``model.toml`` -> ``modelDescription.xml`` and ``model_vars.h`` / ``model_vars.c``: one source, two outputs.

:func:`load_model_spec` reads and checks a model's ``model.toml`` (identity, default experiment, every
variable) into a :class:`ModelSpec`; the generators turn that one spec into the FMI 2.0 XML and the C
variable table, so the value references, types, causalities and start values in the XML and in the
binary always agree. Used by :mod:`rpsdt_cosim.fmu.build`.
"""

from __future__ import annotations

import hashlib
import math
import re
import sys
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import FmuError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

Start = float | int | bool | str

_TYPES = ("Real", "Integer", "Boolean", "String")
# (causality, variability) -> (default initial, allowed initials): FMI 2.0 section 2.2.7, Table 2.
_INITIALS: dict[tuple[str, str], tuple[str | None, tuple[str, ...]]] = {
    ("parameter", "fixed"): ("exact", ("exact",)),
    ("parameter", "tunable"): ("exact", ("exact",)),
    ("calculatedParameter", "fixed"): ("calculated", ("calculated", "approx")),
    ("calculatedParameter", "tunable"): ("calculated", ("calculated", "approx")),
    ("input", "discrete"): (None, ()),
    ("input", "continuous"): (None, ()),
    ("output", "constant"): ("exact", ("exact",)),
    ("output", "discrete"): ("calculated", ("calculated", "exact", "approx")),
    ("output", "continuous"): ("calculated", ("calculated", "exact", "approx")),
    ("local", "constant"): ("exact", ("exact",)),
    ("local", "fixed"): ("calculated", ("calculated", "approx")),
    ("local", "tunable"): ("calculated", ("calculated", "approx")),
    ("local", "discrete"): ("calculated", ("calculated", "exact", "approx")),
    ("local", "continuous"): ("calculated", ("calculated", "exact", "approx")),
}
# Unit name -> exponents of the SI base units (FMI 2.0 BaseUnit); model.toml may add more under [units].
_UNITS: dict[str, dict[str, float]] = {
    "1": {}, "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2},
    "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "N/m": {"kg": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2}, "kg/m": {"kg": 1, "m": -1},
    "kg/m3": {"kg": 1, "m": -3}, "kg.m2": {"kg": 1, "m": 2}, "Hz": {"s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1}, "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}
_BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
_VAR_KEYS = ("name", "vr", "type", "causality", "variability", "initial", "start", "unit", "min", "max",
             "description", "depends_on", "count", "field", "computed")
_MODEL_KEYS = ("modelIdentifier", "description", "guid_seed", "version", "author", "default_experiment",
               "can_interpolate_inputs", "reference")
#: Largest value reference: the glue's vr -> variable lookup is a table of this size + 1.
MAX_VR = 65535
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_FIELD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?\Z")
_LOG_CATEGORY = re.compile(r'LOG_CATEGORY\(\s*\w+\s*,\s*"([^"]+)"\s*,\s*"([^"]*)"\s*\)')


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a model (an array of ``count`` gives ``count`` of these)."""

    name: str  # as in modelDescription.xml: "F_c", or "x[2]" for an element of array x
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None  # effective initial (the FMI 2.0 default where model.toml gives none)
    initial_given: bool  # written to the XML only when model.toml gives it
    start: Start | None
    unit: str | None
    min: float | None
    max: float | None
    description: str
    depends_on: tuple[str, ...] | None  # outputs: the inputs it depends on directly; None = all
    #: The ModelState member holding it, as C after ``s->`` ("m", "aim[0]", "y[3]" for an array
    #: element); None for a computed variable, which model.c's compute_<type>() returns.
    field: str | None = None

    @property
    def settable_init(self) -> bool:
        """May be set in instantiated and initializationMode (FMI 2.0 section 2.2.7)."""
        return self.variability != "constant" and (self.causality == "input" or self.initial in ("exact", "approx"))

    @property
    def settable_step(self) -> bool:
        """May be set between steps: inputs and tunable parameters."""
        return self.causality == "input" or (self.causality == "parameter" and self.variability == "tunable")


@dataclass(frozen=True)
class ModelSpec:
    """A model's ``model.toml``, checked."""

    source: Path  # the model.toml
    identifier: str
    description: str
    guid_seed: str
    version: str
    author: str
    variables: tuple[Variable, ...]
    c_names: tuple[tuple[str, int, int], ...]  # (C identifier, first vr, count; count 0 = scalar)
    units: dict[str, dict[str, float]]
    experiment: dict[str, float]  # startTime, stopTime, stepSize (s), those given
    #: canInterpolateInputs: the model takes first derivatives of its Real inputs (model.c provides
    #: MODEL_DEF.set_real_derivative).
    can_interpolate_inputs: bool = False
    #: [model.reference] start: start values of the stored reference result (<name>_ref.csv), by name.
    reference_start: tuple[tuple[str, Start], ...] = ()


def load_model_spec(model_dir: Path) -> ModelSpec:
    """Read and check ``model_dir/model.toml``; :class:`FmuError` names the file, entry and key at fault."""
    path = model_dir / "model.toml"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FmuError(f"Cannot read {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise FmuError(f"{path} is not valid TOML: {exc}") from exc
    _no_unknown_keys(data, ("model", "variable", "units"), f"{path}")
    model = _table(data.get("model"), f"{path}: [model]")
    _no_unknown_keys(model, _MODEL_KEYS, f"{path}: [model]")
    identifier = _text(model, "modelIdentifier", f"{path}: [model]")
    if not _IDENT.match(identifier):
        raise FmuError(f"{path}: [model] modelIdentifier '{identifier}' must be a C identifier.")
    units = dict(_UNITS)
    for name, exps in _table(data.get("units", {}), f"{path}: [units]").items():
        where = f"{path}: [units.\"{name}\"]"
        _no_unknown_keys(_table(exps, where), _BASE_UNIT_KEYS, where)
        units[name] = {k: _number(v, f"{where} {k}") for k, v in exps.items()}
    experiment_in = _table(model.get("default_experiment", {}), f"{path}: [model.default_experiment]")
    _no_unknown_keys(experiment_in, ("start_time", "stop_time", "step_size"), f"{path}: [model.default_experiment]")
    experiment = {xml: _number(experiment_in[key], f"{path}: [model.default_experiment] {key}") for key, xml in
                  (("start_time", "startTime"), ("stop_time", "stopTime"), ("step_size", "stepSize"))
                  if key in experiment_in}
    entries = data.get("variable")
    if not isinstance(entries, list) or not entries:
        raise FmuError(f"{path}: no [[variable]] entries; a model needs at least one variable.")
    variables: list[Variable] = []
    c_names: list[tuple[str, int, int]] = []
    for i, entry in enumerate(entries, start=1):
        new, c_name = _variables(_table(entry, f"{path}: [[variable]] #{i}"), units, f"{path}: [[variable]] #{i}")
        variables += new
        c_names.append((c_name, new[0].vr, len(new) if len(new) > 1 or "count" in entry else 0))
    _check_unique(variables, c_names, path)
    _check_dependencies(variables, path)
    return ModelSpec(source=path, identifier=identifier, description=_text(model, "description", f"{path}: [model]"),
                     guid_seed=str(model.get("guid_seed", f"rpsdt-cosim/{identifier}")),
                     version=str(model.get("version", "1.0")), author=str(model.get("author", "")),
                     variables=tuple(variables), c_names=tuple(c_names), units=units, experiment=experiment,
                     can_interpolate_inputs=_flag(model, "can_interpolate_inputs", f"{path}: [model]"),
                     reference_start=_reference_start(model, variables, path))


def _reference_start(model: dict[str, Any], variables: list[Variable], path: Path) -> tuple[tuple[str, Start], ...]:
    where = f"{path}: [model.reference]"
    reference = _table(model.get("reference", {}), where)
    _no_unknown_keys(reference, ("start",), where)
    start = _table(reference.get("start", {}), f"{where} start")
    by_name = {v.name: v for v in variables}
    for name, value in start.items():
        var = by_name.get(name)
        if var is None or not var.settable_init:
            raise FmuError(f"{where} start: '{name}' is not a variable that takes a start value "
                           "(a parameter or an input).")
        _start(value, var.type, [var.min, var.max], f"{where} start '{name}'")
    return tuple(start.items())


def _flag(table: dict[str, Any], key: str, where: str) -> bool:
    value = table.get(key, False)
    if not isinstance(value, bool):
        raise FmuError(f"{where} {key} must be true or false, got {value!r}.")
    return value


def _variables(entry: dict[str, Any], units: dict[str, dict[str, float]], where: str) -> tuple[list[Variable], str]:
    _no_unknown_keys(entry, _VAR_KEYS, where)
    name = _text(entry, "name", where)
    where = f"{where} ('{name}')"
    if not _IDENT.match(name):
        raise FmuError(f"{where}: name must be a C identifier (letters, digits, _), since it names VR_{name}.")
    vr, count = entry.get("vr"), entry.get("count", 1)
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise FmuError(f"{where}: count must be a positive integer, but is {count!r}.")
    if not isinstance(vr, int) or isinstance(vr, bool) or not 0 <= vr <= MAX_VR + 1 - count:
        raise FmuError(f"{where}: vr must be an integer in 0..{MAX_VR} (for every element), but is {vr!r}; "
                       "keep value references dense: the glue looks them up in a table of MAX_VR + 1 entries.")
    type_ = _choice(entry, "type", _TYPES, where)
    causality = _choice(entry, "causality", sorted({c for c, _ in _INITIALS}), where)
    variability = _choice(entry, "variability", sorted({v for _, v in _INITIALS}), where)
    if (causality, variability) not in _INITIALS:
        raise FmuError(f"{where}: causality '{causality}' with variability '{variability}' is not allowed by FMI 2.0.")
    if variability == "continuous" and type_ != "Real":
        raise FmuError(f"{where}: only Real variables can be continuous; use variability 'discrete'.")
    default_initial, allowed = _INITIALS[causality, variability]
    initial = entry.get("initial", default_initial)
    if "initial" in entry and initial not in allowed:
        raise FmuError(f"{where}: initial '{initial}' is not allowed for {causality}/{variability} "
                       f"(allowed: {', '.join(allowed) or 'none'}).")
    unit = entry.get("unit")
    if unit is not None and (type_ != "Real" or unit not in units):
        raise FmuError(f"{where}: unit {unit!r} is unknown or on a non-Real variable; known units: "
                       f"{', '.join(sorted(units))} (add others under [units.\"name\"] with SI exponents).")
    bounds = [_bound(entry, key, type_, where) for key in ("min", "max")]
    starts = entry.get("start")
    if not isinstance(starts, list):
        starts = [starts] * count
    if len(starts) != count:
        raise FmuError(f"{where}: start has {len(starts)} values but count is {count}.")
    needs_start = causality == "input" or initial in ("exact", "approx")
    depends = entry.get("depends_on")
    if depends is not None and (causality != "output" or not isinstance(depends, list)):
        raise FmuError(f"{where}: depends_on must be a list of input names, and only outputs have it.")
    fields = _fields(entry, name, causality, count, where)
    result = []
    for k, start in enumerate(starts):
        if start is None and needs_start:
            raise FmuError(f"{where}: start is required for causality '{causality}' with initial '{initial}'.")
        if start is not None and not needs_start:
            raise FmuError(f"{where}: no start allowed: initial '{initial}' means the model calculates the value.")
        result.append(Variable(
            name=name if count == 1 and "count" not in entry else f"{name}[{k + 1}]", vr=vr + k, type=type_,
            causality=causality, variability=variability, initial=initial, initial_given="initial" in entry,
            start=None if start is None else _start(start, type_, bounds, where), unit=unit, min=bounds[0],
            max=bounds[1], description=str(entry.get("description", "")),
            depends_on=None if depends is None else tuple(str(d) for d in depends), field=fields[k]))
    return result, name


def _fields(entry: dict[str, Any], name: str, causality: str, count: int, where: str) -> list[str | None]:
    """The ModelState member of each element: ``field`` (default: the variable's name), or None if computed.

    An array's field names a C array whose element k holds name[k + 1]; only outputs, locals and
    calculated parameters may be computed, since whatever the glue may set needs a place to go.
    """
    computed = _flag(entry, "computed", where)
    if computed:
        if "field" in entry or causality not in ("output", "local", "calculatedParameter"):
            raise FmuError(f"{where}: computed = true is for outputs, locals and calculated parameters without a "
                           "field; model.c's compute_<type>() returns the value.")
        return [None] * count
    field = entry.get("field", name)
    if not isinstance(field, str) or not _FIELD.match(field) or ("count" in entry and "[" in field):
        raise FmuError(f"{where}: field must name a ModelState member as C after 's->' ('m', 'aim[0]'; an array's "
                       f"field is a C array, without an index), but is {field!r}.")
    return [f"{field}[{k}]" for k in range(count)] if "count" in entry else [field]


def _check_unique(variables: list[Variable], c_names: list[tuple[str, int, int]], path: Path) -> None:
    seen_vr: dict[int, str] = {}
    for v in variables:
        if v.vr in seen_vr:
            raise FmuError(f"{path}: value reference {v.vr} is used by both '{seen_vr[v.vr]}' and '{v.name}'.")
        seen_vr[v.vr] = v.name
    names = [c for c, _, _ in c_names]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise FmuError(f"{path}: variable names must be unique: {', '.join(duplicates)} repeated.")


def _check_dependencies(variables: list[Variable], path: Path) -> None:
    inputs = {v.name for v in variables if v.causality == "input"}
    inputs |= {v.name.split("[")[0] for v in variables if v.causality == "input"}
    for v in variables:
        for d in v.depends_on or ():
            if d not in inputs:
                raise FmuError(f"{path}: output '{v.name}' depends_on '{d}', which is not an input "
                               f"(inputs: {', '.join(sorted(inputs)) or 'none'}).")


# ---- generators -------------------------------------------------------------------------------------

def read_log_categories(header: Path) -> list[tuple[str, str]]:
    """(name, description) of every ``LOG_CATEGORY(ID, "name", "description")`` line in the glue's header."""
    try:
        found = _LOG_CATEGORY.findall(header.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FmuError(f"Cannot read the glue's log categories {header}: {exc}") from exc
    if not found:
        raise FmuError(f"{header} declares no LOG_CATEGORY(ID, \"name\", \"description\") entries.")
    return [(n, d) for n, d in found]


def model_description(spec: ModelSpec, categories: list[tuple[str, str]],
                      source_files: Sequence[str] = (), fmi: int = 2) -> tuple[str, str]:
    """The ``modelDescription.xml`` text and its GUID (derived from the XML's content).

    ``fmi`` is 2 or 3 (:func:`rpsdt_cosim.fmu.codegen3.description_xml3`; the GUID is then the
    ``instantiationToken``). ``source_files`` (the C files in ``sources/``) are listed as the FMI 2.0
    co-simulation interface's ``SourceFiles``: FMI 2.0 importers such as ``fmpy compile`` rebuild the
    binary from that list (FMI 3.0 has ``sources/buildDescription.xml`` only).
    """
    placeholder = "{00000000-0000-0000-0000-000000000000}"
    if fmi == 3:
        from rpsdt_cosim.fmu.codegen3 import description_xml3

        text = description_xml3(spec, categories, placeholder)
    else:
        text = _description_xml(spec, categories, placeholder, source_files)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"{spec.guid_seed}:{digest}")) + "}"
    return text.replace(placeholder, guid, 1), guid


def _description_xml(spec: ModelSpec, categories: list[tuple[str, str]], guid: str,
                     source_files: Sequence[str] = ()) -> str:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": spec.identifier, "guid": guid, "description": spec.description,
        "author": spec.author, "version": spec.version, "generationTool": "rpsdt-cosim (rpsdt_cosim.fmu.build)",
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true" if spec.can_interpolate_inputs else "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    if source_files:
        files = ET.SubElement(cosim, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", {"name": name})
    add_units_categories_experiment(root, spec, categories)
    variables = ET.SubElement(root, "ModelVariables")
    for v in spec.variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.initial_given and v.initial is not None:
            attrs["initial"] = v.initial
        if not v.description:
            del attrs["description"]
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        type_attrs = {}
        if v.unit is not None:
            type_attrs["unit"] = v.unit
        for key, bound in (("min", v.min), ("max", v.max)):
            if bound is not None:
                type_attrs[key] = _num(bound) if v.type == "Real" else str(int(bound))
        if v.start is not None:
            type_attrs["start"] = _start_text(v.start)
        ET.SubElement(sv, v.type, type_attrs)
    index = {v.name: i for i, v in enumerate(spec.variables, start=1)}
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    for v in spec.variables:
        if v.causality == "output":
            attrs = {"index": str(index[v.name])}
            if v.depends_on is not None:
                deps = sorted(index[u.name] for u in spec.variables if u.causality == "input"
                              and (u.name in v.depends_on or u.name.split("[")[0] in v.depends_on))
                attrs["dependencies"] = " ".join(map(str, deps))
                if deps:
                    attrs["dependenciesKind"] = " ".join(["dependent"] * len(deps))
            ET.SubElement(outputs, "Unknown", attrs)
    initial_unknowns = [v for v in spec.variables if v.causality == "calculatedParameter"
                        or (v.causality == "output" and v.initial in ("approx", "calculated"))]
    if initial_unknowns:
        iu = ET.SubElement(structure, "InitialUnknowns")
        for v in initial_unknowns:
            ET.SubElement(iu, "Unknown", {"index": str(index[v.name])})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def add_units_categories_experiment(root: ET.Element, spec: ModelSpec, categories: list[tuple[str, str]]) -> None:
    """``UnitDefinitions``, ``LogCategories`` and ``DefaultExperiment``: the same elements in FMI 2.0 and 3.0."""
    used_units = sorted({v.unit for v in spec.variables if v.unit is not None})
    if used_units:
        unit_defs = ET.SubElement(root, "UnitDefinitions")
        for unit in used_units:
            exps = {k: _num(x) for k, x in spec.units[unit].items() if x != 0}
            ET.SubElement(ET.SubElement(unit_defs, "Unit", {"name": unit}), "BaseUnit", exps)
    log = ET.SubElement(root, "LogCategories")
    for name, description in categories:
        ET.SubElement(log, "Category", {"name": name, "description": description})
    if spec.experiment:
        ET.SubElement(root, "DefaultExperiment", {k: _num(x) for k, x in spec.experiment.items()})


# ---- small helpers ------------------------------------------------------------------------------------

def _table(value: object, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise FmuError(f"{where}: expected a table, got {type(value).__name__}.")
    return value


def _no_unknown_keys(table: dict[str, Any], known: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise FmuError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(known)}).")


def _text(table: dict[str, Any], key: str, where: str) -> str:
    value = table.get(key)
    if not isinstance(value, str) or not value.strip():
        raise FmuError(f"{where}: '{key}' must be a non-empty string.")
    return value


def _choice(table: dict[str, Any], key: str, choices: Sequence[str], where: str) -> str:
    value = table.get(key)
    if value not in choices:
        raise FmuError(f"{where}: {key} must be one of {', '.join(choices)}, but is {value!r}.")
    return str(value)


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise FmuError(f"{where}: expected a finite number, got {value!r}.")
    return float(value)


def _bound(entry: dict[str, Any], key: str, type_: str, where: str) -> float | None:
    value = entry.get(key)
    if value is None:
        return None
    if type_ not in ("Real", "Integer") or isinstance(value, bool) or not isinstance(value, int | float):
        raise FmuError(f"{where}: {key} must be a number, and only Real and Integer variables have one.")
    if type_ == "Integer" and not isinstance(value, int):
        raise FmuError(f"{where}: {key} of an Integer must be an integer, but is {value!r}.")
    if not math.isfinite(value):
        raise FmuError(f"{where}: {key} must be finite.")
    return float(value)


def _start(value: object, type_: str, bounds: list[float | None], where: str) -> Start:
    ok = {"Real": isinstance(value, int | float) and not isinstance(value, bool),
          "Integer": isinstance(value, int) and not isinstance(value, bool),
          "Boolean": isinstance(value, bool), "String": isinstance(value, str)}[type_]
    if not ok:
        raise FmuError(f"{where}: start {value!r} is not a {type_}.")
    if type_ == "Real":
        value = float(value)  # type: ignore[arg-type]
        if not math.isfinite(value):
            raise FmuError(f"{where}: start must be finite.")
    if type_ in ("Real", "Integer"):
        low, high = bounds
        if (low is not None and value < low) or (high is not None and value > high):  # type: ignore[operator]
            raise FmuError(f"{where}: start {value!r} is outside [min, max] = [{low}, {high}].")
    return value  # type: ignore[return-value]


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


def _start_text(value: Start) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)
