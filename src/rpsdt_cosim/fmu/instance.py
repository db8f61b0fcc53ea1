"""A running co-simulation FMU (FMI 2.0 or 3.0) behind one small, typed interface.

This module and ``describe`` are the only code that imports fmpy. Every FMI call that fails becomes an
``FmuError`` naming the FMU, the function, the simulated time and the FMU's own last log messages.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import shutil
import tempfile
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

from rpsdt_cosim.errors import FmuError, FmuTerminated
from rpsdt_cosim.fmu.describe import Element, FmuInfo, VariableInfo, describe_fmu, type_kind
from rpsdt_cosim.fmu.values import Typed, coerce_start, declared_start

LogSink = Callable[[str, str], None]  # (status label, message)

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
_DISCARD = 2
_FMI2_TERMINATED = 3  # fmi2StatusKind fmi2Terminated
# a value written to an FMU variable of this kind (the master's floats become integers and booleans)
_CONVERT: dict[str, Callable[[Any], Any]] = {"integer": lambda v: round(v) if isinstance(v, float) else int(v),
                                             "boolean": bool, "real": float}
# fmpy's FMU-state methods: (FMI 2.0 name, FMI 3.0 name), indexed by is_fmi3
_STATE_METHODS = {"get": ("getFMUstate", "getFMUState"), "set": ("setFMUstate", "setFMUState"),
                  "free": ("freeFMUstate", "freeFMUState"), "serialize": ("serializeFMUstate", "serializeFMUState"),
                  "deserialize": ("deSerializeFMUstate", "deserializeFMUState")}


@dataclass(frozen=True)
class StepOutcome:
    """What ``do_step`` reports: whether the FMU stopped early (FMI 3.0) and where."""

    early_return: bool
    last_successful_time_s: float
    terminate_requested: bool


# fmpy's logger proxy (which formats the C logger's variadic arguments) keeps ONE Python callback for the
# whole process, so every FMI 2.0 instance shares one callback that dispatches on the instance name.
_FMI2_INSTANCES: dict[str, FmuInstance] = {}
_FMI2_SHARED: fmi2CallbackFunctions | None = None


def _dispatch_fmi2_log(_c: Any, name: bytes, status: int, _category: Any, message: bytes) -> None:
    instance = _FMI2_INSTANCES.get(name.decode("utf-8", "replace") if name else "")
    if instance is not None:
        instance._on_log(int(status), message.decode("utf-8", "replace"))


def _fmi2_callbacks() -> fmi2CallbackFunctions:
    global _FMI2_SHARED
    if _FMI2_SHARED is None:
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_dispatch_fmi2_log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _FMI2_SHARED = callbacks
    return _FMI2_SHARED


class FmuInstance:
    """One instantiated co-simulation FMU.

    Parameters
    ----------
    path
        The ``.fmu`` file.
    instance_name
        The substructure's name in the scenario; it appears in every message.
    log_sink
        Receives the FMU's log messages ``(status, message)``; the last few are also kept for errors.
    debug_logging
        Switch on the FMU's debug logging.
    """

    def __init__(
        self,
        path: Path,
        instance_name: str,
        log_sink: LogSink | None = None,
        debug_logging: bool = False,
    ) -> None:
        self.info: FmuInfo = describe_fmu(path)
        self.name = instance_name
        self._log_sink = log_sink
        self._recent_log: deque[str] = deque(maxlen=8)
        self._time_s = 0.0
        self._unzip_dir = Path(tempfile.mkdtemp(prefix=f"rpsdt_{instance_name}_"))
        self._vars = {v.name: v for v in self.info.variables}
        self._closed = False
        self._terminate_at: float | None = None  # set when an FMI 3.0 step asked to end the simulation
        # Input values last written per value reference, so an unchanged input is not written again; any
        # state restore forgets them (the restored state carries its own inputs).
        self._last_reals: dict[int, float] = {}
        self._readers: dict[tuple[int, ...], tuple[Any, Any, int]] = {}
        self._raw: dict[str, Any] = {}
        try:
            extract(str(path), str(self._unzip_dir))
            self._fmu: Any = self._instantiate(debug_logging)
        except FmuError:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise
        except Exception as exc:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise FmuError(f"FMU '{instance_name}' ({path}): cannot be instantiated: {exc}{self._log_tail()}") from exc

    # -- life cycle -------------------------------------------------------------------------------------
    def _on_log(self, status: int, message: str) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self._recent_log.append(f"[{label}] {message}")
        if self._log_sink is not None:
            self._log_sink(label, message)

    def _instantiate(self, debug_logging: bool) -> Any:
        info = self.info
        kwargs = {
            "guid": info.guid,
            "unzipDirectory": str(self._unzip_dir),
            "modelIdentifier": info.model_identifier,
            "instanceName": self.name,
        }
        if info.is_fmi3:
            fmu3 = FMU3Slave(**kwargs)

            def log3(_env: Any, status: int, _category: Any, message: bytes) -> None:
                self._on_log(int(status), message.decode("utf-8", "replace"))

            fmu3.instantiate(loggingOn=debug_logging, logMessage=log3)
            return fmu3
        fmu2 = FMU2Slave(**kwargs)
        # The scenario's substructure names are unique; the newest instance of a name gets its messages.
        _FMI2_INSTANCES[self.name] = self
        self._callbacks = _fmi2_callbacks()
        fmu2.instantiate(callbacks=self._callbacks, loggingOn=debug_logging)
        # The raw ctypes functions for the per-step calls: fmpy's wrappers build argument arrays and go
        # through a logging shim on every call, which costs as much as the FMU's own work. Status codes
        # are checked here instead (``_check``).
        functions = getattr(fmu2, "_functions", {})
        self._raw = {name: functions[name] for name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal",
                                                          "fmi2GetFMUstate") if name in functions}
        return fmu2

    def initialize(self, start_values: Mapping[str, Any], start_time_s: float = 0.0) -> None:
        """Set start values and parameters, then run the FMU's initialization mode."""
        self.enter_initialization(start_values, start_time_s)
        self.exit_initialization()

    def enter_initialization(self, start_values: Mapping[str, Any], start_time_s: float = 0.0) -> None:
        """Set start values and parameters and enter initialization mode (where connected inputs are set)."""
        self._time_s = start_time_s
        try:
            if self.info.is_fmi3:
                self._set_many(start_values, "start value")
                self._fmu.enterInitializationMode(startTime=start_time_s)
            else:
                self._fmu.setupExperiment(startTime=start_time_s)
                self._set_many(start_values, "start value")
                self._fmu.enterInitializationMode()
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def exit_initialization(self) -> None:
        try:
            self._fmu.exitInitializationMode()
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def close(self) -> None:
        """Terminate and free the instance; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        # An FMU already in error cannot terminate; free it anyway.
        with contextlib.suppress(Exception):
            self._fmu.terminate()
        try:
            self._fmu.freeInstance()
        finally:
            if _FMI2_INSTANCES.get(self.name) is self:
                del _FMI2_INSTANCES[self.name]
            shutil.rmtree(self._unzip_dir, ignore_errors=True)

    @property
    def time_s(self) -> float:
        """The simulated time of the last call that the master made (s)."""
        return self._time_s

    # -- variables --------------------------------------------------------------------------------------
    def variable(self, name: str) -> VariableInfo:
        var = self._vars.get(name)
        if var is None:
            raise FmuError(f"FMU '{self.name}' ({self.info.path}) has no variable '{name}'.")
        return var

    def value_references(self, names: Sequence[str]) -> list[int]:
        return [self.variable(n).value_reference for n in names]

    def _set_many(self, values: Mapping[str, Any], what: str) -> None:
        """Start values as a scenario gives them: checked and converted for each variable's type; a
        whole array as a list, one element as ``"name[i]"`` (the rest of that array keeps its start)."""
        arrays: dict[str, list[Typed]] = {}
        elements = []
        for name, value in values.items():
            element = self.info.element(name) if name not in self._vars else Element(self._vars[name], None)
            if element is None:
                raise FmuError(f"FMU '{self.name}' ({self.info.path}) has no variable '{name}'.")
            try:
                typed = coerce_start(element, value)
            except ValueError as exc:
                raise FmuError(f"FMU '{self.name}': {what} {name} = {value!r}: {exc}.") from exc
            var = element.variable
            if element.index is not None:
                elements.append((var, element.index, typed))
            elif var.shape:
                arrays[var.name] = list(typed) if isinstance(typed, list) else [typed]
            else:
                self._set_checked(var, [typed], f" while setting {what} {name} = {value!r}")
        for var, index, typed in elements:
            arrays.setdefault(var.name, declared_start(var))[index] = typed  # type: ignore[assignment]
        for name, array in arrays.items():
            self._set_checked(self._vars[name], array, f" while setting {what} {name}")

    def _set_checked(self, var: VariableInfo, values: list[Any], context: str) -> None:
        try:
            self.set_values(var.type, [var.value_reference], values)
        except FMICallException as exc:
            raise self._call_error(exc, context) from exc

    def _accessor(self, verb: str, fmi_type: str) -> Any:
        """fmpy's ``get``/``set`` method for an FMI type (FMI 3.0 Enumerations are Int64)."""
        if self.info.is_fmi3:
            name = {"Enumeration": "Int64", "Real": "Float64"}.get(fmi_type, fmi_type)
        else:
            name = {"Enumeration": "Integer", "Float64": "Real"}.get(fmi_type, fmi_type)
        method = getattr(self._fmu, verb + name, None)
        if method is None:
            raise FmuError(f"FMU '{self.name}': FMI {self.info.fmi_version} has no {verb} call for {fmi_type}.")
        return method

    def set_values(self, fmi_type: str, value_references: Sequence[int], values: Sequence[Any]) -> None:
        """Set variables of one FMI type; ``values`` holds every element of arrays, in order."""
        if type_kind(fmi_type) == "real" and fmi_type != "Float32" and len(values) == len(value_references):
            self.set_reals(value_references, [float(v) for v in values])
            return
        convert = _CONVERT.get(type_kind(fmi_type))
        converted = [convert(v) for v in values] if convert is not None else list(values)
        try:
            self._accessor("set", fmi_type)(list(value_references), converted)
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def get_values(self, fmi_type: str, value_references: Sequence[int], n_values: int) -> list[Any]:
        """Read variables of one FMI type: ``n_values`` elements in all (more than the references for arrays)."""
        getter = self._accessor("get", fmi_type)
        try:
            if self.info.is_fmi3:
                return list(getter(list(value_references), n_values))
            return list(getter(list(value_references)))
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def set_reals(self, value_references: Sequence[int], values: Sequence[float]) -> None:
        """Set Real (FMI 3.0: Float64) variables by value reference.

        Values equal (bit for bit, so 0.0 and -0.0 differ) to the last ones written are not written
        again: an FMU input holds its value between steps.
        """
        last = self._last_reals
        vrs: list[int] = []
        vals: list[float] = []
        for vr, value in zip(value_references, values, strict=True):
            old = last.get(vr)
            if old is not None and old == value and math.copysign(1.0, old) == math.copysign(1.0, value):
                continue
            vrs.append(vr)
            vals.append(float(value))
        if not vrs:
            return
        try:
            raw = self._raw.get("fmi2SetReal")
            if raw is not None:
                n = len(vrs)
                self._check("fmi2SetReal", raw(self._fmu.component, (ctypes.c_uint * n)(*vrs), n,
                                              (ctypes.c_double * n)(*vals)))
            elif self.info.is_fmi3:
                self._fmu.setFloat64(vrs, vals)
            else:
                self._fmu.setReal(vrs, vals)
        except FMICallException as exc:
            self._last_reals.clear()
            raise self._call_error(exc) from exc
        last.update(zip(vrs, vals, strict=True))

    def set_real_input_derivatives(self, value_references: Sequence[int], rates: Sequence[float]) -> None:
        """fmi2SetRealInputDerivatives of order 1: the inputs change at these rates over the next step."""
        if not self.info.can_interpolate_inputs:
            raise FmuError(f"FMU '{self.name}': cannot interpolate its inputs (canInterpolateInputs = false).")
        inputs = {v.value_reference: v for v in self.info.variables if v.causality == "input"}
        for vr in value_references:
            if vr not in inputs:
                raise FmuError(f"FMU '{self.name}': value reference {vr} is not an input; only inputs take "
                               "derivatives (fmi2SetRealInputDerivatives).")
        try:
            self._fmu.setRealInputDerivatives(list(value_references), [1] * len(value_references),
                                              [float(r) for r in rates])
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def get_reals(self, value_references: Sequence[int]) -> list[float]:
        """Read Real (FMI 3.0: Float64) variables by value reference."""
        try:
            raw = self._raw.get("fmi2GetReal")
            if raw is not None:
                # One pair of ctypes buffers per set of value references, kept: no per-step allocation.
                key = tuple(value_references)
                buffers = self._readers.get(key)
                if buffers is None:
                    n = len(key)
                    buffers = ((ctypes.c_uint * n)(*key), (ctypes.c_double * n)(), n)
                    self._readers[key] = buffers
                vr_array, out, n = buffers
                self._check("fmi2GetReal", raw(self._fmu.component, vr_array, n, out))
                return out[:]
            if self.info.is_fmi3:
                return list(self._fmu.getFloat64(list(value_references)))
            return list(self._fmu.getReal(list(value_references)))
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    @staticmethod
    def _check(function: str, status: int) -> None:
        """fmpy's status rule for the raw calls: above warning is a failure."""
        if status > 1:
            raise FMICallException(function=function, status=status)

    # -- stepping ---------------------------------------------------------------------------------------
    def do_step(self, current_time_s: float, step_s: float) -> StepOutcome:
        """Advance the FMU from ``current_time_s`` by ``step_s``."""
        self._time_s = current_time_s
        try:
            raw = self._raw.get("fmi2DoStep")
            if raw is not None:
                status = raw(self._fmu.component, current_time_s, step_s, 1)
                if status > 1:
                    raise self._fmi2_step_error(status)
            elif self.info.is_fmi3:
                _event, terminate, early, last = self._fmu.doStep(current_time_s, step_s)
                return StepOutcome(bool(early), float(last), bool(terminate))
            else:
                self._fmu.doStep(current_time_s, step_s)
        except FMICallException as exc:
            raise self._call_error(exc) from exc
        return StepOutcome(False, current_time_s + step_s, False)

    def _fmi2_step_error(self, status: int) -> FmuError:
        """A failed fmi2DoStep. After fmi2Discard the FMU may say it wants to end (fmi2Terminated): the step
        was still not completed, so the run ends as an error, and the message says so."""
        context = ""
        if status == _DISCARD:
            with contextlib.suppress(Exception):  # the status call is optional for an FMU to support
                if self._fmu.getBooleanStatus(_FMI2_TERMINATED):
                    context = " and asked to end the simulation (fmi2Terminated)"
        return self._call_error(FMICallException(function="fmi2DoStep", status=status), context)

    def step(self, current_time_s: float, step_s: float) -> bool:
        """``do_step`` for the master's per-step path: True if the FMU returned early (FMI 3.0).

        Builds no ``StepOutcome``: for an FMI 2.0 FMU that object costs as much as the step itself. After an
        FMI 3.0 step that asked to end the simulation, the next call raises ``FmuTerminated``.
        """
        raw = self._raw.get("fmi2DoStep")
        if raw is not None:
            self._time_s = current_time_s
            status = raw(self._fmu.component, current_time_s, step_s, 1)
            if status <= 1:
                return False
            raise self._fmi2_step_error(status)
        if self._terminate_at is not None:
            raise FmuTerminated(
                f"FMU '{self.name}' ({self.info.path.name}) asked to end the simulation (terminateSimulation) at "
                f"t = {self._terminate_at:.9g} s; the run ends there.{self._log_tail()}")
        outcome = self.do_step(current_time_s, step_s)
        if outcome.terminate_requested:
            # The step itself succeeded: its outputs are read and recorded, and the next step call ends the run
            # (as FMPy keeps the last sample before it stops).
            self._terminate_at = outcome.last_successful_time_s
        return outcome.early_return

    # -- state ------------------------------------------------------------------------------------------
    def get_state(self) -> Any:
        """An opaque FMU state (needs canGetAndSetFMUstate); free it with ``free_state``."""
        self._require_state("get the FMU state")
        try:
            return self._state_call("get")
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def get_state_into(self, state: Any) -> Any:
        """Save the FMU state, overwriting ``state`` (one from ``get_state``) where the FMU allows it.

        FMI 2.0 lets the environment hand back a state to overwrite, which saves an allocation per
        save; a rollback saves before every long step. Returns the state to use (``state`` or a new one).
        """
        raw = self._raw.get("fmi2GetFMUstate")
        if raw is None or state is None:
            if state is not None:
                self.free_state(state)
            return self.get_state()
        try:
            self._check("fmi2GetFMUstate", raw(self._fmu.component, ctypes.byref(state)))
        except FMICallException as exc:
            raise self._call_error(exc) from exc
        return state

    def set_state(self, state: Any) -> None:
        self._last_reals.clear()
        self._terminate_at = None  # a request from a step that the restore takes back
        try:
            self._state_call("set", state)
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def free_state(self, state: Any) -> None:
        try:
            self._state_call("free", state)
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def serialize_state(self) -> bytes:
        """The FMU's whole state as bytes (needs canSerializeFMUstate)."""
        if not self.info.can_serialize_state:
            raise FmuError(
                f"FMU '{self.name}' ({self.info.path}) cannot serialize its state (canSerializeFMUstate is "
                "false), so checkpoints are not possible with it."
            )
        state = self.get_state()
        try:
            return bytes(self._state_call("serialize", state))
        except FMICallException as exc:
            raise self._call_error(exc) from exc
        finally:
            self.free_state(state)

    def deserialize_state(self, data: bytes) -> None:
        """Restore a state written by ``serialize_state``."""
        self._last_reals.clear()
        try:
            state = self._state_call("deserialize", data)
            self.set_state(state)
            self.free_state(state)
        except FMICallException as exc:
            raise self._call_error(exc) from exc

    def _state_call(self, op: str, *args: Any) -> Any:
        """fmpy's FMU-state method for ``op`` in this FMU's FMI version (the names differ in case only)."""
        return getattr(self._fmu, _STATE_METHODS[op][self.info.is_fmi3])(*args)

    def _require_state(self, what: str) -> None:
        if not self.info.can_get_and_set_state:
            raise FmuError(f"FMU '{self.name}' ({self.info.path}) cannot {what} (canGetAndSetFMUstate is false).")

    # -- errors -----------------------------------------------------------------------------------------
    def _log_tail(self) -> str:
        if not self._recent_log:
            return ""
        return " The FMU said: " + " | ".join(self._recent_log)

    def _call_error(self, exc: FMICallException, context: str = "") -> FmuError:
        status = _STATUS[exc.status] if 0 <= exc.status < len(_STATUS) else str(exc.status)
        return FmuError(
            f"FMU '{self.name}' ({self.info.path.name}): {exc.function} returned {status} at simulated time "
            f"t = {self._time_s:.9g} s{context}.{self._log_tail()}"
        )
