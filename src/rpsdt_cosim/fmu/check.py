"""A scenario checked against its FMUs before any of them runs.

Each FMU exists (ours are built when missing) and is read, not instantiated; then every role is checked
against the variable it names: an input role needs an input the master can write (never an output or a
parameter, which would leave the role unset while the run "completes"), an output role an output or
local it can read, a start value a parameter or input of a compatible type within its ``min``/``max``;
recorded variables must exist and hold numbers; connections join values of the same kind; input roles
that nothing sets are refused. The scenario layer validates keys and values only; opening FMUs is this
layer's job.
"""

from __future__ import annotations

import difflib
from typing import Any

from rpsdt_cosim.errors import FmuError, ScenarioError
from rpsdt_cosim.fmu.build import ensure_fmu
from rpsdt_cosim.fmu.describe import Element, FmuInfo, describe_fmu
from rpsdt_cosim.fmu.values import coerce_start
from rpsdt_cosim.scenario.model import Scenario, SubstructureSpec
from rpsdt_cosim.scenario.schema import Where, close_match_hint
from rpsdt_cosim.scenario.spec import (
    FLAG_ROLES,
    OUR_PLATE_NAMES,
    PARAMETER_ROLES,
    POSE_ROLES,
    REFERENCE_PLATE_ROLES,
    STIFFNESS_COORDS,
    WRENCH_ROLES,
)

#: Kinds of value a role can carry between the master and an FMU (strings and binaries cannot).
NUMERIC = ("real", "integer", "boolean")
_SETTABLE = ("parameter", "structuralParameter", "input")


def check_fmu_variables(sc: Scenario) -> None:
    """Check every FMU exists (building ours when missing) and fits every role, start value and record."""
    infos: dict[str, FmuInfo] = {}
    for sub in sc.substructures:
        where = Where(sc.path, ["substructures", sub.name])
        try:
            infos[sub.name] = describe_fmu(ensure_fmu(sub.fmu_path))
        except FmuError as exc:
            raise ScenarioError(f"{sc.path}: key '{where.key('fmu')}': {exc}") from exc
        _check_substructure(sc, sub, infos[sub.name], where)
    _check_connections(sc, infos, Where(sc.path, ["connections"]))


def _element(info: FmuInfo, sub: SubstructureSpec, name: str, where: Where, *key: str) -> Element:
    try:
        element = info.element(name)
    except ValueError as exc:
        raise where.error(f"FMU {sub.fmu_path.name}: {exc}.", *key) from exc
    if element is None:
        raise where.error(f"FMU {sub.fmu_path.name} has no variable '{name}'."
                          + close_match_hint(name, info.names(), "Its variables"), *key)
    return element


def _what(element: Element) -> str:
    var = element.variable
    return f"'{var.name}' is a {var.variability} {var.type_text()} {var.causality}"


def _fed_roles(sc: Scenario, sub: SubstructureSpec) -> set[str]:
    """Input roles of ``sub`` that the master writes: the wrench where it takes one, the contact flags,
    and the targets of connections."""
    roles = set(FLAG_ROLES)
    b_sub = sc.bodies[sc.body_b].substructure if sc.body_b in sc.bodies else ""
    a_sub = sc.bodies[sc.body_a].substructure if sc.body_a in sc.bodies else ""
    if sub.name == b_sub or (sc.reaction_on_a and sub.name == a_sub):
        roles.update(WRENCH_ROLES)
    if sub.name == b_sub:  # the stiffness coupling's K = -dW/dq (docs/coupling.md); zero under other schemes
        roles.update(f"k_{w}_{q}" for w in WRENCH_ROLES for q in STIFFNESS_COORDS)
    roles.update(to_role for to_sub, to_role, _f, _r in sc.connections if to_sub == sub.name)
    return roles


# table -> (causalities it may name, why, the roles that need a Real/Float, what those need)
_ROLE_RULES: dict[str, tuple[tuple[str, ...], str, Any, str]] = {
    "outputs": (("output", "local"), "an output role reads the FMU, so it needs an output (or local) variable",
                POSE_ROLES, "the pose role '{role}' needs a Real/Float variable"),
    "inputs": (("input",), "an input role writes into the FMU while it runs, so it needs an input variable",
               WRENCH_ROLES, "the wrench role '{role}' needs a Real/Float input"),
}


def _check_role(info: FmuInfo, sub: SubstructureSpec, where: Where, table: str, role: str, name: str) -> None:
    """An output or input role: the variable's causality, a numeric scalar, Real/Float for pose and wrench."""
    fmu = f"FMU {sub.fmu_path.name}"
    causalities, why, real_roles, needs = _ROLE_RULES[table]
    element = _element(info, sub, name, where, table, role)
    var = element.variable
    if var.causality not in causalities:
        raise where.error(f"{fmu}: {_what(element)}; {why}.", table, role)
    _numeric_scalar(element, where, fmu, table, role)
    if role in real_roles and var.kind != "real":
        raise where.error(f"{fmu}: {needs.format(role=role)}; {_what(element)}.", table, role)


def _check_substructure(sc: Scenario, sub: SubstructureSpec, info: FmuInfo, where: Where) -> None:
    fmu = f"FMU {sub.fmu_path.name}"
    for role, name in sub.outputs.items():
        _check_role(info, sub, where, "outputs", role, name)
    fed = _fed_roles(sc, sub)
    for role, name in sub.inputs.items():
        if role not in fed:
            known = sorted(fed)
            raise where.error(
                f"nothing sets the input role '{role}' (mapped to '{name}'): the master writes "
                f"{', '.join(known)} here; wire other inputs in [connections]."
                + (close_match_hint(role, known) if difflib.get_close_matches(role, known, 1, 0.6) else ""),
                "inputs", role)
        _check_role(info, sub, where, "inputs", role, name)
    for name, value in sub.start.items():
        _check_start(info, sub, name, value, where)
    for role, name in sub.parameters.items():
        if role not in PARAMETER_ROLES:
            raise where.error(f"'{role}' is not a parameter role; known: {', '.join(PARAMETER_ROLES)}."
                              + close_match_hint(role, list(PARAMETER_ROLES)), "parameters", role)
        element = _element(info, sub, name, where, "parameters", role)
        if element.variable.causality not in ("parameter", "calculatedParameter", "structuralParameter") \
                or element.variable.kind != "real" or not element.is_scalar:
            raise where.error(f"{fmu}: {_what(element)}; a parameter role names a scalar Real/Float "
                              "parameter.", "parameters", role)
    if sc.reference_experiment and sc.body_b in sc.bodies and sub.name == sc.bodies[sc.body_b].substructure:
        roles = sub.parameters or {r: n for r, n in OUR_PLATE_NAMES.items() if info.variable(n) is not None}
        missing = [r for r in REFERENCE_PLATE_ROLES if r not in roles]
        if missing:
            raise where.error(
                f"outputs.reference_experiment = true, and the drop-rig reference takes the plate's "
                f"{', '.join(missing)} by role: name the FMU's variables, e.g. parameters = {{ mass = \"...\", "
                "damping = \"...\", z0 = \"...\" }} (roles: " + ", ".join(PARAMETER_ROLES) + ").", "parameters")
    for name in sub.record:
        element = _element(info, sub, name, where, "record")
        if element.variable.kind not in NUMERIC:
            raise where.error(f"{fmu}: {_what(element)}; only numbers and booleans can be recorded.", "record")


def _numeric_scalar(element: Element, where: Where, fmu: str, *key: str) -> None:
    var = element.variable
    if var.kind not in NUMERIC:
        raise where.error(f"{fmu}: {_what(element)}; a role carries a number or a boolean.", *key)
    if not element.is_scalar:
        raise where.error(f"{fmu}: {_what(element)}; a role is one value: map an element such as "
                          f"'{var.name}[1]'.", *key)


def _check_start(info: FmuInfo, sub: SubstructureSpec, name: str, value: Any, where: Where) -> None:
    element = _element(info, sub, name, where, "start", name)
    var = element.variable
    fmu = f"FMU {sub.fmu_path.name}"
    if var.causality not in _SETTABLE or var.variability == "constant":
        raise where.error(f"{fmu}: {_what(element)}; start values go to parameters and inputs only.",
                          "start", name)
    try:
        coerce_start(element, value)
    except ValueError as exc:
        raise where.error(f"{fmu}: {exc}.", "start", name) from exc


def _check_connections(sc: Scenario, infos: dict[str, FmuInfo], where: Where) -> None:
    """Both ends of a connection carry the same kind of value: a Real into an Integer would be rounded."""
    for to_sub, to_role, from_sub, from_role in sc.connections:
        target = infos[to_sub].element(sc.substructure(to_sub).inputs[to_role])
        source = infos[from_sub].element(sc.substructure(from_sub).outputs[from_role])
        if target is None or source is None:  # pragma: no cover - the role checks above found both
            continue
        if target.variable.kind != source.variable.kind:
            raise where.error(
                f"connects {from_sub}.{from_role} ('{source.variable.name}', {source.variable.type}) to "
                f"{to_sub}.{to_role} ('{target.variable.name}', {target.variable.type}): a connection joins "
                "values of one kind (Real/Float to Real/Float, integers to integers, Boolean to Boolean).",
                f"{to_sub}.{to_role}")
