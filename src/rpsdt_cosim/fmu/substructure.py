"""A numerical substructure: an FMU seen through the scenario's role -> variable maps.

The master speaks in roles (``z``, ``fz``, ``probe_x`` ...); this class turns them into value references
once, reads every recorded output in one FMI call per type and step, and writes inputs in one call. A
role may name any numeric variable (Real, Float32/64, the integer types, Enumeration, Boolean) or one
element of an FMI 3.0 array (``y[2]``); the master sees every value as a float (true = 1.0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from rpsdt_cosim.errors import FmuError
from rpsdt_cosim.fmu.build import ensure_fmu
from rpsdt_cosim.fmu.describe import Element, VariableInfo
from rpsdt_cosim.fmu.instance import FmuInstance, LogSink, StepOutcome
from rpsdt_cosim.fmu.values import declared_start
from rpsdt_cosim.scenario.model import SubstructureSpec

_FAST = ("Real", "Float64")  # read and written through the per-step fast path
_NUMERIC = ("real", "integer", "boolean")


def element_label(var: VariableInfo, index: int | None) -> str:
    """``name``, or ``name[i]`` / ``name[i,j]`` (1-based) for an array element."""
    if index is None:
        return var.name
    indices, rest = [], index
    for n in reversed(var.shape):
        indices.append(rest % n + 1)
        rest //= n
    return f"{var.name}[{','.join(str(i) for i in reversed(indices))}]"


def _expand(var: VariableInfo) -> list[Element]:
    return [Element(var, i) for i in range(var.size)] if var.shape else [Element(var, None)]


class _Reader:
    """Reads a list of scalars (variables or array elements) with one FMI call per type."""

    def __init__(self, fmu: FmuInstance, elements: Sequence[Element]) -> None:
        self.fmu = fmu
        self.fast = all(e.index is None and not e.variable.shape and e.variable.type in _FAST for e in elements)
        self.vrs = [e.variable.value_reference for e in elements]
        groups: dict[str, list[VariableInfo]] = {}
        for e in elements:
            members = groups.setdefault(e.variable.type, [])
            if e.variable not in members:
                members.append(e.variable)
        self.groups = [(t, [v.value_reference for v in vs], sum(v.size for v in vs)) for t, vs in groups.items()]
        offsets: dict[str, tuple[int, int]] = {}
        for g, (_t, vs) in enumerate(groups.items()):
            at = 0
            for v in vs:
                offsets[v.name] = (g, at)
                at += v.size
        self.places = [(offsets[e.variable.name][0], offsets[e.variable.name][1] + (e.index or 0)) for e in elements]

    def read(self) -> list[float]:
        if self.fast:
            return self.fmu.get_reals(self.vrs)
        raw = [self.fmu.get_values(t, vrs, n) for t, vrs, n in self.groups]
        return [float(raw[g][i]) for g, i in self.places]


class Substructure:
    """One FMU of the scenario, instantiated and ready to initialise."""

    def __init__(self, spec: SubstructureSpec, log_sink: LogSink | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.fmu = FmuInstance(ensure_fmu(spec.fmu_path), spec.name, log_sink)
        info = self.fmu.info
        elements: dict[str, Element] = {}
        for var in info.variables:
            if var.causality == "output" and var.kind in _NUMERIC:
                elements.update((element_label(var, e.index), e) for e in _expand(var))
        role_labels = {}
        for role, name in spec.outputs.items():
            element = self._numeric(name)
            role_labels[role] = element_label(element.variable, element.index)
            elements.setdefault(role_labels[role], element)
        for name in spec.record:
            found = self._numeric(name)
            for e in ([found] if found.index is not None else _expand(found.variable)):
                elements.setdefault(element_label(e.variable, e.index), e)
        self.recorded_names: tuple[str, ...] = tuple(elements)
        self._reader = _Reader(self.fmu, list(elements.values()))
        index = {label: i for i, label in enumerate(elements)}
        self._role_index = {role: index[label] for role, label in role_labels.items()}
        self.input_roles = tuple(spec.inputs)
        self._inputs = {role: self._numeric(var) for role, var in spec.inputs.items()}
        self._input_vrs = {role: e.variable.value_reference for role, e in self._inputs.items()
                           if e.index is None and e.variable.type in _FAST}
        self._arrays: dict[str, list[Any]] = {}  # inputs written element-wise: the whole array, as last set
        self.values: list[float] = [0.0] * len(elements)
        #: FMI canHandleVariableCommunicationStepSize: without it the master takes no adaptive long steps.
        self.can_vary_step = info.can_handle_variable_step
        #: FMI 2.0 canInterpolateInputs: the inputs may be given time derivatives (a first-order hold).
        self.can_interpolate_inputs = info.can_interpolate_inputs
        if not self.can_vary_step and log_sink is not None:
            log_sink("note", f"{info.path.name} cannot handle a variable communication step size "
                             "(canHandleVariableCommunicationStepSize = false): free phases keep fixed steps of h_s.")

    def _numeric(self, name: str) -> Element:
        try:
            element = self.fmu.info.element(name)
        except ValueError as exc:
            raise FmuError(f"FMU '{self.name}': {exc}.") from exc
        if element is None:
            raise FmuError(f"FMU '{self.name}' ({self.fmu.info.path}) has no variable '{name}'.")
        if element.variable.kind not in _NUMERIC:
            raise FmuError(f"FMU '{self.name}': variable '{name}' is {element.variable.type}; only numbers and "
                           "booleans can be mapped or recorded.")
        return element

    def initialize(self, start_time_s: float) -> None:
        initialize_connected([self], [], start_time_s)

    def refresh(self) -> list[float]:
        """Read every recorded output into ``values`` (one FMI call per type) and check it is finite."""
        values = self._reader.read()
        # One sum instead of a check per value: a sum of finite values is finite unless it overflows,
        # and only then (or for a real inf/nan) are the values looked at one by one.
        if not math.isfinite(sum(values)):
            for name, value in zip(self.recorded_names, values, strict=True):
                if not math.isfinite(value):
                    raise FmuError(
                        f"FMU '{self.name}': output '{name}' became {value} at simulated time "
                        f"t = {self.fmu.time_s:.9g} s; the model diverged or got a bad input."
                    )
        self.values = values
        return values

    def role(self, role: str) -> float:
        """The last read value of an output role."""
        return self.values[self._role_index[role]]

    def has_role(self, role: str) -> bool:
        return role in self._role_index

    def role_index(self, role: str) -> int:
        """Where an output role sits in ``values`` (for readers that index ``values`` directly)."""
        return self._role_index[role]

    def set_inputs(self, values: Mapping[str, float]) -> None:
        """Set input roles (unknown roles are ignored: not every body takes every wrench component)."""
        for role, value in values.items():
            if role not in self._input_vrs and role in self._inputs:  # written every time: a restored state
                self._set_other(self._inputs[role], value)  # may hold another value
        vrs, vals = self._real_inputs(values)
        if vrs:
            self.fmu.set_reals(vrs, vals)

    def _real_inputs(self, values: Mapping[str, float]) -> tuple[list[int], list[float]]:
        """The value references and values of the roles mapped to Real/Float64 scalar inputs."""
        vrs, vals = [], []
        for role, value in values.items():
            vr = self._input_vrs.get(role)
            if vr is not None:
                vrs.append(vr)
                vals.append(value)
        return vrs, vals

    def _set_other(self, element: Element, value: float) -> None:
        var = element.variable
        if element.index is None:
            self.fmu.set_values(var.type, [var.value_reference], [value])
            return
        array = self._arrays.setdefault(var.name, declared_start(var))
        array[element.index] = value
        self.fmu.set_values(var.type, [var.value_reference], array)

    def set_input_derivatives(self, rates: Mapping[str, float]) -> None:
        """First time derivatives of input roles over the next steps (only for ``can_interpolate_inputs``)."""
        vrs, vals = self._real_inputs(rates)
        if vrs:
            self.fmu.set_real_input_derivatives(vrs, vals)

    def do_step(self, time_s: float, step_s: float) -> StepOutcome:
        return self.fmu.do_step(time_s, step_s)

    def step(self, time_s: float, step_s: float) -> bool:
        """Advance by ``step_s``; True if the FMU returned early (FMI 3.0). The master's per-step call."""
        return self.fmu.step(time_s, step_s)

    def close(self) -> None:
        self.fmu.close()


Connection = tuple[Substructure, str, Substructure, str]  # (to, input role, from, output role)


def initialize_connected(subs: Sequence[Substructure], connections: Sequence[Connection],
                         start_time_s: float) -> None:
    """Initialise FMUs together, so connected inputs hold their sources' values at the start time.

    Every FMU enters initialization mode with its start values; then each connection copies its source
    output to its target input until nothing changes (at most one pass per connection and one more,
    enough for any acyclic chain in any order); then every FMU leaves initialization mode.
    """
    for sub in subs:
        sub.fmu.enter_initialization(sub.spec.start, start_time_s)
    written: dict[tuple[str, str], float] = {}
    for _ in range(len(connections) + 1 if connections else 0):
        changed = False
        for to_sub, to_role, from_sub, from_role in connections:
            from_sub.refresh()
            value = from_sub.role(from_role)
            if written.get((to_sub.name, to_role)) != value:
                to_sub.set_inputs({to_role: value})
                written[to_sub.name, to_role] = value
                changed = True
        if not changed:
            break
    for sub in subs:
        sub.fmu.exit_initialization()
    for sub in subs:
        sub.refresh()
