"""The safety and supervisory logic controller (SSLC): an explicit state machine with force, torque and
workspace limits (paper, Sec. II-B and Fig. 4a).

One pseudostep walks the machine ``IDLE/HOLDING -> MOVING -> SETTLING -> MEASURING -> HOLDING``::

    IDLE ──begin_pseudostep──► MOVING ──motion_done──► SETTLING ──settled──► MEASURING
      ▲                          ▲                                               │ measured
      └────end_contact_phase── HOLDING ◄─────────────────────────────────────────┘
    any of the above ──limit violated──► SAFE_STOP ──reset(acknowledged_by)──► IDLE
    any state but FAULT ──fault──► FAULT (terminal: restart, or restore a checkpoint)

Every sensor sample goes through :meth:`Sslc.check_sample` (or :meth:`Sslc.check_samples` for the
samples of one controller cycle).  A violation moves the machine to SAFE_STOP at that sample's lab time
and returns a :class:`SafetyVerdict` that is not ``ok``; the caller stops the robot and raises
``SafetyStop`` with :meth:`SafetyVerdict.raise_if_stopped`.  The SSLC knows no physics: it is given
wrenches in the sensor frame and TCP poses in the lab frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from enum import Enum
from typing import Any

import numpy as np

from rpsdt_cosim.errors import SafetyStop, TransferError
from rpsdt_cosim.scenario.transfer_tables import SslcLimits as SslcLimits  # [transfer.sslc], re-exported
from rpsdt_cosim.spatial import Pose, Wrench

Vec3 = tuple[float, float, float]
_STATE_FORMAT = "rpsdt-sslc/1"
_TICK_EPS = 1e-6  # in sample periods: a sample exactly on an interval's end belongs to it


class SslcState(Enum):
    """States of the SSLC."""

    IDLE = "idle"
    """At rest, no pseudostep under way (free phase, start, after an acknowledged stop)."""
    MOVING = "moving"
    """Executing a P2P motion (``t_exc``); compensation gain K = 0."""
    SETTLING = "settling"
    """Settling time ``t_s`` after the motion; K = 1."""
    MEASURING = "measuring"
    """Acquiring the wrench at static equilibrium."""
    HOLDING = "holding"
    """At rest at the measured pose, waiting for the simulation's next demand."""
    SAFE_STOP = "safe_stop"
    """A limit was violated; the robot is stopped until an operator acknowledges."""
    FAULT = "fault"
    """The transfer system failed (e.g. lost link); terminal."""


_S = SslcState
LEGAL_TRANSITIONS: Mapping[SslcState, frozenset[SslcState]] = {
    _S.IDLE: frozenset({_S.MOVING, _S.SAFE_STOP, _S.FAULT}),
    _S.MOVING: frozenset({_S.SETTLING, _S.SAFE_STOP, _S.FAULT}),
    _S.SETTLING: frozenset({_S.MEASURING, _S.SAFE_STOP, _S.FAULT}),
    _S.MEASURING: frozenset({_S.HOLDING, _S.SAFE_STOP, _S.FAULT}),
    _S.HOLDING: frozenset({_S.MOVING, _S.IDLE, _S.SAFE_STOP, _S.FAULT}),
    _S.SAFE_STOP: frozenset({_S.IDLE, _S.FAULT}),
    _S.FAULT: frozenset(),
}
"""Legal transitions, from -> {to}.  SAFE_STOP -> IDLE is taken only by :meth:`Sslc.reset`."""

_STOPPED = frozenset({_S.SAFE_STOP, _S.FAULT})


#: What a safe stop tells its user to do next (a command-line user: no call into this module).
SAFE_STOP_ADVICE = ("check the specimen and the demanded pose, then rerun the test (or resume it from its last "
                    "checkpoint)")


def safe_stop_message(t_lab_s: float, reason: str, context: str = "") -> str:
    """The one text of a safe stop, wherever it is raised (in-process lab, lab mode, real-time test).

    The prefix and the lab time appear once: callers raise the SSLC's verdict text as it is.
    """
    where = f" ({context})" if context else ""
    return f"SSLC safe stop at lab time {t_lab_s:.4f} s{where}: {reason}; {SAFE_STOP_ADVICE}"


@dataclass(frozen=True, slots=True)
class SafetyVerdict:
    """Whether the robot may go on; if not, which limit stopped it, with the value and lab time.

    Attributes
    ----------
    ok : bool
        True if the robot may go on.
    t_lab_s : float
        Lab time of the sample or check (s).
    limit : str
        The limit violated (e.g. ``"force magnitude"``), or the stop reason; empty if ``ok``.
    value, threshold : float
        The offending value and its limit, in ``unit``.
    unit : str
        ``"N"``, ``"N m"`` or ``"m"``.
    """

    ok: bool
    t_lab_s: float
    limit: str = ""
    value: float = 0.0
    threshold: float = 0.0
    unit: str = ""

    @property
    def reason(self) -> str:
        """What was violated, with the value and its limit (``limit`` alone for a stop without a value)."""
        if not self.unit:
            return self.limit
        return f"{self.limit} {self.value:.6g} {self.unit} is beyond its limit {self.threshold:.6g} {self.unit}"

    @property
    def message(self) -> str:
        if self.ok:
            return f"within SSLC limits at lab time {self.t_lab_s:.4f} s"
        return self.stop_message()

    def stop_message(self, context: str = "") -> str:
        """:attr:`message` of a stop, with where it happened if ``context`` says (``"before the motion
        started"``)."""
        if not self.unit:  # a stop asked for or a fault: no limit, no advice about the specimen
            where = f" ({context})" if context else ""
            return f"SSLC stopped the test at lab time {self.t_lab_s:.4f} s{where}: {self.limit}"
        return safe_stop_message(self.t_lab_s, self.reason, context)

    def raise_if_stopped(self) -> None:
        """Raise ``SafetyStop`` with :attr:`message` unless ``ok``."""
        if not self.ok:
            raise SafetyStop(self.message)


@dataclass(frozen=True)
class TransitionRecord:
    """One state change, for the ``/sslc`` log."""

    t_lab_s: float
    from_state: SslcState
    to_state: SslcState
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "t_lab_s": self.t_lab_s,
            "from": self.from_state.value,
            "to": self.to_state.value,
            "reason": self.reason,
        }


class Sslc:
    """The supervisor of one test: state machine, limit checks and the transition log.

    Parameters
    ----------
    limits : SslcLimits
        Force, torque and workspace limits.
    """

    def __init__(self, limits: SslcLimits) -> None:
        self._limits = limits
        self._current = SslcState.IDLE
        self._log: list[TransitionRecord] = []
        self._t_lab_s = 0.0
        self._n_pseudosteps = 0
        self._stop: SafetyVerdict | None = None

    @property
    def limits(self) -> SslcLimits:
        return self._limits

    @property
    def current(self) -> SslcState:
        """The state the machine is in."""
        return self._current

    @property
    def transitions(self) -> tuple[TransitionRecord, ...]:
        """Every transition so far, oldest first."""
        return tuple(self._log)

    @property
    def n_pseudosteps(self) -> int:
        """Pseudosteps begun."""
        return self._n_pseudosteps

    @property
    def motion_permitted(self) -> bool:
        """Whether the controller may issue commands (MOVING or SETTLING)."""
        return self._current in (SslcState.MOVING, SslcState.SETTLING)

    @property
    def stop_verdict(self) -> SafetyVerdict | None:
        """The verdict that put the machine in SAFE_STOP or FAULT, while it is there."""
        return self._stop

    # -- the state machine -----------------------------------------------------------------------------

    def transition(self, to: SslcState, reason: str, t_lab_s: float | None = None) -> None:
        """Move to ``to`` and record it; ``t_lab_s`` (s) defaults to the latest lab time seen.

        Raises
        ------
        TransferError
            If ``current -> to`` is not in :data:`LEGAL_TRANSITIONS`, or is SAFE_STOP -> IDLE (use
            :meth:`reset`).
        """
        if self._current is SslcState.SAFE_STOP and to is SslcState.IDLE:
            raise TransferError("SSLC leaves SAFE_STOP for IDLE only through reset(acknowledged_by=...)")
        if to in _STOPPED:  # a stop keeps its verdict, whichever way it was asked for
            self._require(to)
            self._stop = SafetyVerdict(False, self._time(t_lab_s), reason)
        self._move(to, reason, t_lab_s)

    def begin_pseudostep(self, tcp_poses_lab: Sequence[Pose], t_lab_s: float) -> SafetyVerdict:
        """IDLE or HOLDING -> MOVING if every planned TCP pose is in the workspace, else -> SAFE_STOP.

        Parameters
        ----------
        tcp_poses_lab : sequence of Pose
            The planned TCP poses of the motion (lab frame), at least start and end.
        t_lab_s : float
            Lab time (s).
        """
        self._require(SslcState.MOVING)
        verdict = self.check_motion_allowed(tcp_poses_lab, t_lab_s)
        if verdict.ok:
            self._n_pseudosteps += 1
            self._move(SslcState.MOVING, f"pseudostep {self._n_pseudosteps}", t_lab_s)
        else:
            self._safe_stop(verdict)
        return verdict

    def motion_done(self, t_lab_s: float) -> None:
        """MOVING -> SETTLING: ``t_exc`` is over; the compensation gain K becomes 1."""
        self._move(SslcState.SETTLING, "motion done", t_lab_s)

    def settled(self, t_lab_s: float) -> None:
        """SETTLING -> MEASURING: ``t_s`` is over; the robot is at static equilibrium."""
        self._move(SslcState.MEASURING, "settled", t_lab_s)

    def measured(self, t_lab_s: float) -> None:
        """MEASURING -> HOLDING: the wrench is acquired."""
        self._move(SslcState.HOLDING, "measured", t_lab_s)

    def end_contact_phase(self, t_lab_s: float) -> None:
        """HOLDING -> IDLE: no more pseudosteps for now."""
        self._move(SslcState.IDLE, "contact phase ended", t_lab_s)

    def fault(self, reason: str, t_lab_s: float | None = None) -> None:
        """Any state but FAULT -> FAULT, e.g. when the controller link is lost."""
        self.transition(SslcState.FAULT, f"fault: {reason}", t_lab_s)

    def reset(self, acknowledged_by: str, t_lab_s: float | None = None) -> None:
        """SAFE_STOP -> IDLE after an operator acknowledges the stop (``acknowledged_by`` names them).

        Raises
        ------
        TransferError
            If the machine is not in SAFE_STOP or the acknowledgement is empty.
        """
        if self._current is not SslcState.SAFE_STOP:
            raise TransferError(f"SSLC reset is only for SAFE_STOP, but the SSLC is {self._current.name}")
        if not acknowledged_by.strip():
            raise TransferError("SSLC reset needs a non-empty acknowledgement (who acknowledged the stop)")
        self._move(SslcState.IDLE, f"acknowledged by {acknowledged_by}", t_lab_s)
        self._stop = None

    # -- limit checks ----------------------------------------------------------------------------------

    def check_sample(self, wrench_sensor: Wrench, t_lab_s: float) -> SafetyVerdict:
        """Check one F/T sample (sensor frame) taken at ``t_lab_s`` (s); a violation -> SAFE_STOP.

        Returns the verdict; once stopped, the verdict that stopped the machine.
        """
        self._t_lab_s = max(self._t_lab_s, t_lab_s)
        if self._stop is not None:
            return self._stop
        lim = self._limits
        f = wrench_sensor.force_n.tolist()
        m = wrench_sensor.torque_nm.tolist()
        checks = [
            (math.hypot(*f), lim.max_force_n, "force magnitude", "N"),
            (math.hypot(*m), lim.max_torque_nm, "torque magnitude", "N m"),
        ]
        for values, axes, what, unit in (
            (f, lim.max_force_axis_n, "force", "N"),
            (m, lim.max_torque_axis_nm, "torque", "N m"),
        ):
            if axes is not None:
                checks += [(abs(v), c, f"{what} {a}", unit) for a, v, c in zip("xyz", values, axes, strict=True)]
        for value, threshold, limit, unit in checks:
            if not value <= threshold:  # written so that a NaN sample (a failed sensor) stops too
                verdict = SafetyVerdict(False, t_lab_s, limit, value, threshold, unit)
                self._safe_stop(verdict)
                return verdict
        return SafetyVerdict(True, t_lab_s)

    def check_joint_torque(self, joint: str, torque_nm: float, limit_nm: float, t_lab_s: float) -> SafetyVerdict:
        """Check one joint's motor torque (N m) against its stop limit at ``t_lab_s`` (s); beyond -> SAFE_STOP."""
        self._t_lab_s = max(self._t_lab_s, t_lab_s)
        if self._stop is not None:
            return self._stop
        if not abs(torque_nm) <= limit_nm:
            verdict = SafetyVerdict(False, t_lab_s, f"joint torque {joint}", abs(torque_nm), limit_nm, "N m")
            self._safe_stop(verdict)
            return verdict
        return SafetyVerdict(True, t_lab_s)

    def check_samples(
        self, wrench_at: Callable[[float], Wrench], t_start_s: float, t_end_s: float, rate_hz: float
    ) -> SafetyVerdict:
        """Check every sensor sample in ``(t_start_s, t_end_s]`` in order; stop at the first violation.

        Samples are taken at ``n / rate_hz`` (s) for whole ``n``, so consecutive intervals (one
        controller cycle each) check every sample exactly once.  ``wrench_at(t_lab_s)`` gives the
        sensor-frame wrench at a sample time.
        """
        if self._stop is not None:
            return self._stop
        first = math.floor(t_start_s * rate_hz + _TICK_EPS) + 1
        last = math.floor(t_end_s * rate_hz + _TICK_EPS)
        verdict = SafetyVerdict(True, t_end_s)
        for n in range(first, last + 1):
            t = n / rate_hz
            verdict = self.check_sample(wrench_at(t), t)
            if not verdict.ok:
                break
        return verdict

    def check_motion_allowed(self, tcp_poses_lab: Sequence[Pose], t_lab_s: float) -> SafetyVerdict:
        """Whether every TCP pose (lab frame) lies in the workspace box; changes no state."""
        if not tcp_poses_lab:
            raise TransferError("SSLC workspace check needs at least one planned TCP pose")
        p = np.array([pose.position_m for pose in tcp_poses_lab])
        lo, hi = np.asarray(self._limits.workspace_min_lab_m), np.asarray(self._limits.workspace_max_lab_m)
        for i, axis in enumerate("xyz"):
            below, above = float(p[:, i].min()), float(p[:, i].max())
            if not below >= lo[i]:
                return SafetyVerdict(False, t_lab_s, f"TCP {axis} (workspace minimum)", below, lo[i], "m")
            if not above <= hi[i]:
                return SafetyVerdict(False, t_lab_s, f"TCP {axis} (workspace maximum)", above, hi[i], "m")
        return SafetyVerdict(True, t_lab_s)

    # -- checkpoints -----------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """A JSON-serialisable snapshot: state, lab time, pseudostep count, log and stop verdict."""
        return {
            "format": _STATE_FORMAT,
            "current": self._current.value,
            "t_lab_s": self._t_lab_s,
            "n_pseudosteps": self._n_pseudosteps,
            "transitions": [r.to_dict() for r in self._log],
            "stop": None if self._stop is None else asdict(self._stop),
        }

    def restore(self, snapshot: Mapping[str, Any]) -> None:
        """Continue from a ``state()`` snapshot.

        Raises
        ------
        TransferError
            If the snapshot is of another format.
        """
        if snapshot.get("format") != _STATE_FORMAT:
            raise TransferError(f"SSLC snapshot format expected {_STATE_FORMAT!r} but was {snapshot.get('format')!r}")
        self._current = SslcState(snapshot["current"])
        self._t_lab_s = float(snapshot["t_lab_s"])
        self._n_pseudosteps = int(snapshot["n_pseudosteps"])
        self._log = [
            TransitionRecord(float(r["t_lab_s"]), SslcState(r["from"]), SslcState(r["to"]), str(r["reason"]))
            for r in snapshot["transitions"]
        ]
        stop = snapshot["stop"]
        self._stop = None if stop is None else SafetyVerdict(**stop)

    # -- internals -------------------------------------------------------------------------------------

    def _time(self, t_lab_s: float | None) -> float:
        if t_lab_s is not None:
            self._t_lab_s = max(self._t_lab_s, t_lab_s)
            return t_lab_s
        return self._t_lab_s

    def _require(self, to: SslcState) -> None:
        if to not in LEGAL_TRANSITIONS[self._current]:
            allowed = sorted(s.name for s in LEGAL_TRANSITIONS[self._current]) or ["none"]
            raise TransferError(
                f"SSLC transition {self._current.name} -> {to.name} is not allowed "
                f"(from {self._current.name} only to {', '.join(allowed)})"
            )

    def _move(self, to: SslcState, reason: str, t_lab_s: float | None) -> None:
        self._require(to)
        self._log.append(TransitionRecord(self._time(t_lab_s), self._current, to, reason))
        self._current = to

    def _safe_stop(self, verdict: SafetyVerdict) -> None:
        self._move(SslcState.SAFE_STOP, verdict.message, verdict.t_lab_s)
        self._stop = verdict
