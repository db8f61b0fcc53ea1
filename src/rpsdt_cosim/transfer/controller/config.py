"""The RSI controller's configuration, what it needs of a joint plan, and what a motion returns.

Shared by :mod:`.emulator` (the per-cycle emulator), :mod:`.batch` (its
whole-motion path) and :mod:`.stability` (the compensation loop's poles); import these names
from :mod:`rpsdt_cosim.transfer.controller`, which re-exports them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.scenario.settings import check_bounds
from rpsdt_cosim.scenario.transfer_tables import CONTROLLER_DEFAULTS as _D
from rpsdt_cosim.scenario.transfer_tables import ControllerSettings, dead_time_problem

Vector = NDArray[np.float64]
Joints = tuple[float, ...]
OnCycle = Callable[[int, float, Vector], bool]
"""``on_cycle(k, t_lab_s, q_meas_rad) -> keep_going``, called after each cycle (see ``execute``)."""
OnCycles = Callable[[int, Vector], "int | None"]
"""``on_cycles(first_cycle, q_meas_rad) -> stop_index``, called once for a whole motion (see ``execute_batch``)."""

_KR5_V_MAX_DEG_S = (375.0, 300.0, 375.0, 410.0, 410.0, 660.0)  # KUKA KR 5 sixx R650 (ARTE toolbox parameters)
#: Relative velocity error per joint of the emulated KR 5 (+0.3 %, ...); repeated per robot for more joints.
KR5_VELOCITY_GAIN_ERROR = (0.003, -0.002, 0.0025, -0.003, 0.002, -0.0015)


class JointPlanLike(Protocol):
    """What the controller needs of a joint motion plan (``transfer.robot.command.JointMotionPlan``).

    ``times_s`` (K + 1,) in s from the start of the motion; ``q_ref`` (K + 1, n) joint references in rad;
    ``v_ff`` (K, n) feed-forward joint velocities in rad/s; ``cycle_s`` the cycle it was made for, in s.
    """

    @property
    def times_s(self) -> Vector: ...
    @property
    def q_ref(self) -> Vector: ...
    @property
    def v_ff(self) -> Vector: ...
    @property
    def cycle_s(self) -> float: ...


@dataclass(frozen=True)
class ControllerConfig:
    """Timing, limits and execution errors of the RSI controller and the PC's compensation loop.

    The scenario's keys, with their units, bounds, meaning and defaults, are declared once in
    :class:`rpsdt_cosim.scenario.transfer_tables.ControllerSettings` (``[transfer.controller]``).  This
    runtime form adds ``v_max_rad_s``, the joint speed limits (rad/s) of the robots, which define the
    number of joints, and has ``velocity_gain_error`` (one per joint) and ``encoder_resolution_rad``
    (0: an ideal encoder) resolved; :meth:`from_settings` builds it from a scenario's table.
    """

    cycle_s: float = _D.cycle_s
    dead_time_s: float = _D.dead_time_s
    v_max_rad_s: tuple[float, ...] = tuple(math.radians(v) for v in _KR5_V_MAX_DEG_S)
    tracking_time_constant_s: float = _D.tracking_time_constant_s
    velocity_gain_error: tuple[float, ...] = KR5_VELOCITY_GAIN_ERROR
    command_quantum_rad_s: float = _D.command_quantum_rad_s
    settle_gain_k: float = _D.settle_gain_k
    compensation_time_constant_s: float = _D.compensation_time_constant_s
    stop_time_constant_s: float = _D.stop_time_constant_s
    plan_start_tolerance_rad: float = _D.plan_start_tolerance_rad
    encoder_resolution_rad: float = 0.0

    def __post_init__(self) -> None:
        if dead_time_problem(self.cycle_s, self.dead_time_s):
            raise TransferError(
                f"controller dead_time_s = {self.dead_time_s} s is not a whole number of cycles of "
                f"{self.cycle_s} s: choose a positive cycle and a multiple of it"
            )
        n = len(self.v_max_rad_s)
        if n == 0 or len(self.velocity_gain_error) != n or min(self.v_max_rad_s) <= 0.0:
            raise TransferError(
                f"controller expected positive v_max_rad_s and one velocity_gain_error per joint, got "
                f"{self.v_max_rad_s} and {self.velocity_gain_error}"
            )
        check_bounds(self, "controller", ControllerSettings)  # the scenario keys' bounds, declared once

    @staticmethod
    def from_settings(settings: ControllerSettings, v_max_rad_s: tuple[float, ...],
                      encoder_resolution_rad: float = 0.0) -> ControllerConfig:
        """The runtime configuration of ``[transfer.controller]`` for joints with these speed limits.

        Without ``velocity_gain_error`` in the table, the KR 5's six values repeat over all joints; without
        ``encoder_resolution_rad``, ``encoder_resolution_rad`` (the error budget's, or 0) is taken.
        """
        gain = settings.velocity_gain_error
        if gain is None:
            gain = tuple(KR5_VELOCITY_GAIN_ERROR[i % len(KR5_VELOCITY_GAIN_ERROR)] for i in range(len(v_max_rad_s)))
        enc = settings.encoder_resolution_rad
        values = {f.name: getattr(settings, f.name) for f in fields(ControllerSettings)}
        values.update(v_max_rad_s=v_max_rad_s, velocity_gain_error=gain,
                      encoder_resolution_rad=encoder_resolution_rad if enc is None else enc)
        return ControllerConfig(**values)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.v_max_rad_s)

    @property
    def dead_time_cycles(self) -> int:
        """Dead time as a whole number of cycles (10 by default)."""
        return round(self.dead_time_s / self.cycle_s)

    def cycles_for(self, duration_s: float) -> int:
        """Whole cycles needed to cover ``duration_s`` (s), rounded up; float noise is not a cycle."""
        if duration_s < 0.0:
            raise TransferError(f"a duration must not be negative, got {duration_s} s")
        return math.ceil(duration_s / self.cycle_s - 1e-9)


@dataclass(frozen=True, eq=False)
class MotionResult:
    """What one ``execute`` or ``hold`` did, cycle by cycle.

    Attributes
    ----------
    start_cycle : int
        Controller cycle counter at the start (lab time ``start_cycle * cycle_s``).
    cycle_s : float
        Controller cycle (s).
    q_history_rad : ndarray, shape (n_cycles + 1, n)
        Measured joint positions at the start of each cycle and at the end (rad).
    v_cmd_history_rad_s : ndarray, shape (n_cycles, n)
        Velocity command the PC issued at each cycle, as transmitted (rad/s).
    q_target_rad : ndarray, shape (n,)
        The reference the motion aimed at (the plan's last ``q_ref``) (rad).
    stop_cycle : int or None
        Cycle counter at which ``on_cycle`` asked to stop, or None if it never did.
    """

    start_cycle: int
    cycle_s: float
    q_history_rad: Vector
    v_cmd_history_rad_s: Vector
    q_target_rad: Vector
    stop_cycle: int | None

    @property
    def q_final_rad(self) -> Vector:
        """Joint positions at the end (rad)."""
        final: Vector = self.q_history_rad[-1]
        return final

    @property
    def tracking_error_rad(self) -> Vector:
        """``q_target - q_final`` per joint (rad)."""
        return self.q_target_rad - self.q_final_rad

    @property
    def n_cycles(self) -> int:
        """Cycles spent, braking included."""
        return int(self.v_cmd_history_rad_s.shape[0])

    @property
    def lab_time_s(self) -> float:
        """Lab time spent (s), rebuilt from the cycle count."""
        return self.n_cycles * self.cycle_s

    @property
    def stopped_early(self) -> bool:
        """Whether ``on_cycle`` stopped the motion."""
        return self.stop_cycle is not None


class _Recorder:
    """Collects positions and commands as tuples; arrays are built once at the end."""

    def __init__(self, q: Sequence[float]) -> None:
        self.q: list[Joints] = [tuple(q)]
        self.cmd: list[Joints] = []

    def result(self, start_cycle: int, config: ControllerConfig, target: Joints, stop: int | None) -> MotionResult:
        n = config.n_joints
        return MotionResult(
            start_cycle=start_cycle,
            cycle_s=config.cycle_s,
            q_history_rad=np.array(self.q, dtype=float).reshape(-1, n),
            v_cmd_history_rad_s=np.array(self.cmd, dtype=float).reshape(-1, n),
            q_target_rad=np.array(target, dtype=float),
            stop_cycle=stop,
        )
