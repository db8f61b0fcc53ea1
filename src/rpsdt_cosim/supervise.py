"""A run as a supervised child: whatever the FMUs do, the run ends with its outputs and a named cause.

An FMU is native code in the master's process: a segfault or ``abort()`` in it kills the master before
it can write anything, ``exit(0)`` in it ends the process "successfully" without a summary, and a call
that never returns ignores SIGINT and SIGTERM (Python's handlers run only between bytecodes).  So the
command-line run is two processes: this thin parent, which imports almost nothing, and the run itself in
a child (its own process group, so that the reference worker it forks goes with it).

The child writes a beacon (a 56-byte shared file): its state (0 set-up, 1 running, 2 outputs written),
the wall time and simulated time of its last progress report (every pseudostep, every 2000 free steps)
and the pseudostep count; and for each FMI call (:class:`CallWatch`: doStep, get/set of values,
initialisation, FMU state) which call of which FMU is under way, since when and at what simulated
time (the names in ``calls.txt`` beside it, written once each).  ``faulthandler`` writes its Python stack
on a fatal signal or on SIGUSR1.  The parent waits; if the child ends in state 1 (died, or exited
mid-run), or one FMI call does not return for ``--watchdog`` seconds, or the run makes neither progress
nor an FMI call for that long (it is then sent SIGUSR1 for its stack, and SIGKILL), the parent ends the
unfinished log with status ``error``, writes ``summary.json`` (status ``error``, the cause, the simulated
time), prints one paragraph and exits 3 (an FMU frame on the stack, or no stack) or 1.  SIGINT, SIGTERM
and SIGHUP are passed on to the child; one that does not end within ``GRACE_S`` is killed, and its run
ends ``interrupted``.  A child that ends otherwise is passed through: its own exit code and outputs.
"""

from __future__ import annotations

import contextlib
import faulthandler
import math
import mmap
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ENV = "RPSDT_COSIM_SUPERVISED"
WATCH_ENV = "RPSDT_COSIM_WATCH_CALLS"
DEFAULT_WATCHDOG_S = 300.0
GRACE_S = 5.0
_BEACON = struct.Struct("<BxxxxxxxddQ")  # state, wall (CLOCK_MONOTONIC, shared by processes), sim time, steps
#: The FMI call under way: its label's number (0: none), the wall time it (or, with 0, the last one) began,
#: the simulated time it was made at.  A call that returns clears only the number.
_CALL = struct.Struct("<Ixxxxdd")
_CALL_NUMBER = struct.Struct("<I")
BEACON_BYTES = _BEACON.size + _CALL.size
#: FmuInstance methods the watch times, and the FMI 2 and 3 functions each one calls ({} the value type).
WATCHED = {"do_step": ("DoStep", "DoStep"), "step": ("DoStep", "DoStep"), "get_reals": ("GetReal", "GetFloat64"),
           "set_reals": ("SetReal", "SetFloat64"), "get_values": ("Get{}", "Get{}"), "set_values": ("Set{}", "Set{}"),
           "set_real_input_derivatives": ("SetRealInputDerivatives", "SetInputDerivatives"),
           "enter_initialization": ("EnterInitializationMode", "EnterInitializationMode"),
           "exit_initialization": ("ExitInitializationMode", "ExitInitializationMode"),
           "get_state": ("GetFMUstate", "GetFMUState"), "get_state_into": ("GetFMUstate", "GetFMUState"),
           "set_state": ("SetFMUstate", "SetFMUState"), "serialize_state": ("SerializeFMUstate", "SerializeFMUState"),
           "deserialize_state": ("DeSerializeFMUstate", "DeserializeFMUState")}
SETUP, RUNNING, DONE = 0, 1, 2
FMU_FRAME = "fmu/instance.py"


class Beacon:
    """The child's end: the beacon and the fault handler (see module docstring)."""

    def __init__(self, folder: Path) -> None:
        _end_with_parent()
        self._fault = open(folder / "stack.txt", "w")  # noqa: SIM115 - open for the life of the process
        faulthandler.enable(self._fault)
        faulthandler.register(signal.SIGUSR1, self._fault, all_threads=False)
        fd = os.open(folder / "beacon", os.O_RDWR)
        self._map = mmap.mmap(fd, BEACON_BYTES)
        os.close(fd)
        self.state = SETUP
        self.beat(0.0, 0)
        # Only when a watchdog reads it: each call costs about 2 us more (two writes, one clock read).
        self.calls = CallWatch(self._map, folder / "calls.txt") if os.environ.get(WATCH_ENV) == "1" else None

    def beat(self, sim_time_s: float, n_pseudo_steps: int) -> None:
        _BEACON.pack_into(self._map, 0, self.state, time.monotonic(), sim_time_s, n_pseudo_steps)

    def start(self) -> None:
        """The run proper begins (the scenario loaded): from here a death is the parent's to report."""
        self.state = RUNNING
        self.beat(0.0, 0)

    def progress(self, st: Any) -> None:
        """The master's ``on_progress``: a live, running run."""
        self.state = RUNNING
        self.beat(float(st.time_s), int(st.n_pseudo_steps))

    def done(self) -> None:
        self.state = DONE
        _BEACON.pack_into(self._map, 0, DONE, time.monotonic(), *_BEACON.unpack_from(self._map)[2:])


class CallWatch:
    """Times every FMI call of the child (see module docstring): ``FmuInstance``'s methods are wrapped, once,
    so that each writes its call's number, start and simulated time into the beacon, and clears them when
    it returns.  Nested calls (``set_values`` calling ``set_reals``) count as the outer one; a forked child
    (the reference worker) writes nothing.
    """

    def __init__(self, beacon: mmap.mmap, labels: Path) -> None:
        from rpsdt_cosim.fmu.instance import FmuInstance

        self._map, self._labels_path = beacon, labels
        self._numbers: dict[tuple[str, str], int] = {}  # (FMU, FMI function) -> its number in calls.txt
        self._keys: dict[tuple[str, str, str], int] = {}  # (FMU, method, value type) -> the same number
        self.depth = 0
        self.enabled = True
        self.reached: dict[Any, float] = {}
        os.register_at_fork(after_in_child=self._disable)
        for method in WATCHED:
            original = getattr(FmuInstance, method, None)
            if original is not None:
                setattr(FmuInstance, method, self._wrap(method, getattr(original, "__wrapped_fmi__", original)))

    def _disable(self) -> None:
        self.enabled = False

    def label(self, fmu: str, call: str) -> int:
        """The number of ``call`` of ``fmu`` (written to ``calls.txt`` the first time)."""
        number = self._numbers.get((fmu, call))
        if number is None:
            number = self._numbers[fmu, call] = len(self._numbers) + 1
            with self._labels_path.open("a") as f:
                f.write(f"{number}\t{fmu}\t{call}\n")
        return number

    def _wrap(self, method: str, fn: Any) -> Any:
        names = WATCHED[method]
        pack, clear, mm, at, clock = _CALL.pack_into, _CALL_NUMBER.pack_into, self._map, _BEACON.size, time.monotonic
        typed, stepping = method in ("get_values", "set_values"), method in ("do_step", "step")
        numbers: dict[Any, int] = {}  # per instance (untyped) or (instance, value type): the call's number
        reached = self.reached  # per instance: the simulated time its last step ended at

        def number_of(inst: Any, key: Any, fmi_type: str) -> int:
            call = f"fmi{3 if inst.info.is_fmi3 else 2}" + names[bool(inst.info.is_fmi3)].format(fmi_type)
            numbers[key] = self.label(inst.name, call)
            return numbers[key]

        def watched(inst: Any, *args: Any, **kwargs: Any) -> Any:
            if self.depth or not self.enabled:
                return fn(inst, *args, **kwargs)
            key = (inst, args[0]) if typed else inst
            number = numbers.get(key) or number_of(inst, key, str(args[0]) if typed else "")
            pack(mm, at, number, clock(), reached.get(inst, inst._time_s))
            self.depth = 1
            try:
                return fn(inst, *args, **kwargs)
            finally:
                self.depth = 0
                clear(mm, at, 0)

        def watched_step(inst: Any, current_time_s: float, step_s: float) -> Any:  # the hot one, unrolled
            if self.depth or not self.enabled:
                return fn(inst, current_time_s, step_s)
            pack(mm, at, numbers.get(inst) or number_of(inst, inst, ""), clock(), current_time_s)
            self.depth = 1
            try:
                outcome = fn(inst, current_time_s, step_s)
                reached[inst] = current_time_s + step_s
                return outcome
            finally:
                self.depth = 0
                clear(mm, at, 0)

        if stepping:
            watched = watched_step
        watched.__wrapped_fmi__ = fn  # type: ignore[attr-defined]  # a second watch wraps the original
        watched.__name__ = method
        return watched


def _end_with_parent() -> None:
    """A child of a killed parent gets SIGTERM (Linux ``PR_SET_PDEATHSIG``) and ends ``interrupted``
    rather than running on unwatched; elsewhere the parent's own handlers are all there is."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # 1: PR_SET_PDEATHSIG
    if os.getppid() == 1:  # the parent died before the request took effect
        os.kill(os.getpid(), signal.SIGTERM)


def child_beacon() -> Beacon | None:
    """The beacon if this process is a supervised run's child."""
    folder = os.environ.get(ENV)
    return Beacon(Path(folder)) if folder else None


class _Forwarder:
    """The parent's signal handlers: each signal goes on to the child's process group."""

    def __init__(self, pgid: int) -> None:
        self.pgid, self.signum, self.at = pgid, 0, 0.0
        self._old = {s: signal.signal(s, self._on) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}

    def _on(self, signum: int, _frame: Any) -> None:
        self.signum, self.at = signum, time.monotonic()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pgid, signum)

    def restore(self) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)


def run_supervised(argv: Sequence[str], out_dir: Path, scenario: str, watchdog_s: float) -> int:
    """Run ``rpsdt-cosim *argv`` as a child and watch it; returns the exit code (see module docstring)."""
    with tempfile.TemporaryDirectory(prefix="rpsdt-run-") as tmp:
        folder = Path(tmp)
        (folder / "beacon").write_bytes(bytes(BEACON_BYTES))
        started_wall = time.time()
        child = subprocess.Popen([sys.executable, "-m", "rpsdt_cosim", *argv, "--no-supervise"],
                                 env={**os.environ, ENV: tmp, WATCH_ENV: "1" if watchdog_s > 0 else "0"},
                                 start_new_session=True)
        forwarder = _Forwarder(child.pid)
        hung: Hang | None = None
        try:
            while (rc := child.poll()) is None:
                now = time.monotonic()
                if watchdog_s > 0 and (hung := _stalled(folder, watchdog_s)) is not None:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(child.pid, signal.SIGUSR1)  # the stack, written by the child's fault handler
                    time.sleep(0.3)
                    _kill_group(child.pid)
                elif forwarder.signum and now - forwarder.at > GRACE_S:
                    _kill_group(child.pid)  # not ended by the signal: stuck in native code
                time.sleep(0.05)
        finally:
            forwarder.restore()
            _kill_group(child.pid)  # whatever it left behind (the reference worker)
        state, _beat, sim_time_s, n_steps = _read(folder)[:4]
        if state != RUNNING and hung is None and rc >= 0:
            return rc  # set-up failed (its own message) or the run wrote its outputs
        stack_file = folder / "stack.txt"
        stack = stack_file.read_text(errors="replace") if stack_file.exists() else ""
        code, status, cause = _cause(rc, hung, watchdog_s, forwarder.signum, stack)
        if hung is not None and hung.call:
            sim_time_s = hung.sim_time_s
            message = f"{cause} (pseudostep {n_steps}).{_where(stack)}"
        else:
            message = (f"{cause} at simulated time t = {sim_time_s:.9g} s (the last progress report; pseudostep "
                       f"{n_steps}).{_where(stack)}")
        from rpsdt_cosim.outputs import end_after_child

        end_after_child(out_dir, scenario, status, message, {"sim_time_s": sim_time_s, "n_pseudo_steps": n_steps,
                                                             "wall_time_s": time.time() - started_wall})
        print(f"rpsdt-cosim: {status}: {message}", file=sys.stderr)
        return code


def _read(folder: Path) -> tuple[int, float, float, int, int, float, float]:
    """State, last report (wall, sim time, pseudosteps), and the FMI call (number, wall, sim time)."""
    data = (folder / "beacon").read_bytes()[:BEACON_BYTES]
    state, beat, t, n = _BEACON.unpack_from(data)
    call, call_wall, call_t = _CALL.unpack_from(data, _BEACON.size)
    return int(state), float(beat), float(t), int(n), int(call), float(call_wall), float(call_t)


@dataclass(frozen=True)
class Hang:
    """What the watchdog found: the FMI call that did not return (empty: no progress and no call at all)."""

    call: str = ""
    fmu: str = ""
    sim_time_s: float = math.nan


def _call_name(folder: Path, number: int) -> tuple[str, str]:
    """(FMU, FMI function) of a call number, from ``calls.txt``."""
    with contextlib.suppress(OSError):
        for line in (folder / "calls.txt").read_text(errors="replace").splitlines():
            parts = line.split("\t")
            if len(parts) == 3 and parts[0] == str(number):
                return parts[1], parts[2]
    return "?", f"FMI call #{number}"


def _stalled(folder: Path, watchdog_s: float) -> Hang | None:
    """The hang, if one FMI call of the running child has lasted ``watchdog_s``, or if it has made neither a
    progress report nor an FMI call for that long; read twice alike, as the child writes the beacon
    without a lock and one read may catch half a write."""
    first = _read(folder)
    state, beat, _t, _n, call, call_wall, call_t = first
    now = time.monotonic()
    if state != RUNNING or now - max(call_wall, 0.0 if call else beat) <= watchdog_s:
        return None
    time.sleep(0.2)
    if _read(folder) != first:
        return None
    if not call:
        return Hang()
    fmu, name = _call_name(folder, call)
    return Hang(name, fmu, call_t)


def _kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


def _cause(rc: int, hung: Hang | None, watchdog_s: float, forwarded: int, stack: str) -> tuple[int, str, str]:
    """(exit code, status, cause) of a run that ended without its outputs."""
    in_fmu = FMU_FRAME in stack or not stack.strip() or bool(hung and hung.call)
    code = 3 if in_fmu else 1
    what = "an FMU call" if FMU_FRAME in stack else "the run"
    if hung is not None and hung.call:
        return 3, "error", (f"an FMU call did not return for {watchdog_s:g} s (the watchdog, --watchdog SECONDS; "
                            f"the run's process was killed): {hung.call} of FMU '{hung.fmu}' at simulated time "
                            f"t = {hung.sim_time_s:.9g} s")
    if hung is not None:
        return code, "error", (f"{what} made no progress and no FMI call for {watchdog_s:g} s (the watchdog, "
                               "--watchdog SECONDS): the run's process was killed")
    if forwarded:
        name = signal.Signals(forwarded).name
        return 128 + forwarded, "interrupted", f"interrupted by {name}; the run did not stop within {GRACE_S:g} s " \
                                               "(stuck in native code) and was killed"
    if rc < 0:
        name = signal.Signals(-rc).name
        return code, "error", f"the run's process was killed by {name} inside {what} (a crash in native code)"
    return code, "error", (f"the run's process exited with code {rc} in the middle of the run, without its "
                           f"outputs (exit() called inside {what}?)")


def _where(stack: str) -> str:
    """The innermost frames of the child's stack, one line."""
    frames = [line.strip() for line in stack.splitlines() if line.strip().startswith("File ")]
    if not frames:
        return ""
    return " Innermost Python frames: " + "; ".join(f.replace("File ", "") for f in frames[:3]) + "."
