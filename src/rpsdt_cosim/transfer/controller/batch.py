"""The emulator's vectorised path: ``execute_batch`` computes a whole motion at a time.

The open-loop feed-forward part is the tracking lag's closed form over blocks of cycles
(:class:`_LagResponse`); the settling time advances a dead time at a time.  :class:`_BatchExecution` is a
mixin of :class:`rpsdt_cosim.transfer.controller.RsiControllerEmulator`, which owns the state it uses.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.kernels.controller import motion_cycles
from rpsdt_cosim.transfer.controller.config import (
    ControllerConfig,
    JointPlanLike,
    Joints,
    MotionResult,
    OnCycles,
    Vector,
    _Recorder,
)

_LAG_BLOCK_CYCLES = 64  # cycles per closed-form block of execute_batch's open-loop part


class _LagResponse:
    """The tracking lag over a block of cycles in closed form, for ``execute_batch``.

    Per joint and cycle ``_advance`` does ``v' = a v + (1 - a) u`` and ``q' = q + c v + (h - c) u`` with the
    demand ``u`` (the delayed command, gain error and speed clamp applied).  After ``k`` cycles::

        v_k = a^k v_0 + sum_{i<k} (1 - a) a^(k-1-i) u_i
        q_k = q_0 + c (1 - a^k) / (1 - a) v_0 + sum_{i<k} (h - c a^(k-1-i)) u_i

    so a block of ``b`` cycles is one matrix product ``[q_1..q_b; v_1..v_b] = M_b [q_0; v_0; u_0..u_b-1]``.
    The sums are the recursion's, re-associated: they agree with it to rounding (~1e-16 rad per cycle).
    """

    def __init__(self, a: float, c: float, h: float) -> None:
        self._a, self._c, self._h = a, c, h
        self._matrices: dict[int, Vector] = {}

    def matrix(self, b: int) -> Vector:
        """``M_b`` (2 b, b + 2), built once per block length."""
        M = self._matrices.get(b)
        if M is None:
            a, c, h = self._a, self._c, self._h
            lag = np.subtract.outer(np.arange(b), np.arange(b))  # k - 1 - i for row k - 1, column i
            power = np.where(lag >= 0, a ** np.maximum(lag, 0), 0.0)  # 0.0 ** 0 == 1: ideal tracking too
            a_k = a ** np.arange(1, b + 1)
            M = np.zeros((2 * b, b + 2))
            M[:b, 0] = 1.0
            M[:b, 1] = c * (1.0 - a_k) / (1.0 - a)  # a = exp(-T / tau) < 1
            M[:b, 2:] = np.where(lag >= 0, h - c * power, 0.0)
            M[b:, 1] = a_k
            M[b:, 2:] = (1.0 - a) * power
            self._matrices[b] = M
        return M


class _BatchExecution:
    """``execute_batch`` and its helpers, mixed into ``RsiControllerEmulator`` (which sets these attributes)."""

    _config: ControllerConfig
    _cycle: int
    _q: list[float]
    _v: list[float]
    _fifo: deque[Joints]
    _target: Joints
    _lag: _LagResponse
    _a: float
    _c: float
    _gain_rows: Vector
    _v_min_rows: Vector
    _v_max_rows: Vector

    if TYPE_CHECKING:  # defined by RsiControllerEmulator

        def _check_plan_arrays(self, plan: JointPlanLike) -> tuple[Vector, Joints]: ...
        def _brake(self, rec: _Recorder) -> None: ...

    def execute_batch(self, plan: JointPlanLike, t_settle_s: float, on_cycles: OnCycles | None = None) -> MotionResult:
        """``execute``, computed a whole motion at a time; the same cycles to rounding (~1e-15 rad).

        The feed-forward part is open loop, so it is the lag's closed form over the known commands; during
        the settling time each command depends on the joints measured when it is issued, but is executed
        only ``dead_time_cycles`` later, so the cycles still advance a dead time at a time.  Then
        ``on_cycles`` sees all of them at once, and a stop it asks for is applied exactly where ``execute``
        would have applied it: the joints are taken back to that cycle and brake from there.

        Parameters
        ----------
        plan, t_settle_s
            As for ``execute``.
        on_cycles : callable, optional
            ``on_cycles(first_cycle, q_meas_rad) -> stop_index or None``: ``q_meas_rad`` (m, n) are the joints
            measured after cycles ``first_cycle .. first_cycle + m - 1`` (rad), lab time ``k * cycle_s``.
            Returning ``i`` stops the robot after cycle ``first_cycle + i``, as ``on_cycle`` returning False
            there would; the commands never depend on it otherwise, so the cycles before are unchanged.

        Returns
        -------
        MotionResult
            As ``execute`` returns.
        """
        sent, target = self._check_plan_arrays(plan)
        cfg, start = self._config, self._cycle
        self._target = target
        q_hist, v_hist, issued = self._simulate(sent, np.array(target), cfg.cycles_for(t_settle_s))
        n_total = issued.shape[0]
        stop = on_cycles(start + 1, q_hist[1:]) if on_cycles is not None and n_total else None
        if stop is None:
            self._jump_to(q_hist[-1], v_hist[-1], issued)
            return MotionResult(start, cfg.cycle_s, q_hist, issued, np.array(target, dtype=float), None)
        if not 0 <= stop < n_total:
            raise TransferError(f"on_cycles asked to stop at index {stop} of a motion of {n_total} cycles")
        n_run = stop + 1
        self._jump_to(q_hist[n_run], v_hist[n_run], issued[:n_run])
        rec = _Recorder(q_hist[0].tolist())
        rec.q += [tuple(row) for row in q_hist[1 : n_run + 1].tolist()]
        rec.cmd += [tuple(row) for row in issued[:n_run].tolist()]
        self._brake(rec)
        return rec.result(start, cfg, target, start + n_run)

    def _simulate(self, sent: Vector, target: Vector, n_settle: int) -> tuple[Vector, Vector, Vector]:
        """Joints and velocities (N + 1, n) and issued commands (N, n) of a motion and its settling, unstopped.

        Changes no state.  Mirrors ``_run`` with ``_advance``: the command issued at cycle ``k`` is
        executed at ``k + d``; a settling command is ``quantise(K / tau_c (q_ref_end - q_k))``. With the
        kernels on, that recursion compiled (:func:`.kernels.controller.motion_cycles`); else the lag's
        closed form over blocks of cycles below (its numpy reference, equal to rounding).
        """
        cfg = self._config
        d, n = cfg.dead_time_cycles, cfg.n_joints
        gain, step = cfg.settle_gain_k / cfg.compensation_time_constant_s, cfg.command_quantum_rad_s
        res = cfg.encoder_resolution_rad
        if kernels.enabled():  # the cycle-by-cycle recursion itself, compiled: ``execute``'s bits
            out: tuple[Vector, Vector, Vector] = motion_cycles(
                np.array(self._q), np.array(self._v), np.array(self._fifo, dtype=float).reshape(d, n),
                np.ascontiguousarray(sent, dtype=float), target, n_settle, self._gain_rows, self._v_max_rows,
                cfg.cycle_s, self._a, self._c, gain, step, res)
            return out
        n_motion, total = sent.shape[0], sent.shape[0] + n_settle
        # Every command in the order it is executed: the pending ones, then those issued from now on.
        queue = np.empty((d + total, n))
        queue[:d] = np.array(self._fifo, dtype=float).reshape(d, n)
        queue[d : d + n_motion] = sent
        q = np.empty((total + 1, n))
        v = np.empty_like(q)
        q[0], v[0] = self._q, self._v
        self._lag_fill(q, v, 0, queue[:n_motion])

        def seen(rows: Vector) -> Vector:  # the joints as the encoders count them, as in ``execute``
            out: Vector = np.round(rows / res) * res if res else rows
            return out

        k = n_motion
        while k < total:
            # A dead time's worth of cycles runs on commands already queued; the commands issued meanwhile
            # need only the joints measured in those cycles.  Without dead time, one cycle at a time.
            block = min(max(d, 1), total - k)
            if d == 0:
                queue[k] = self._quantise_rows(gain * (target - seen(q[k])), step)
            self._lag_fill(q, v, k, queue[k : k + block])
            if d:
                queue[d + k : d + k + block] = self._quantise_rows(gain * (target - seen(q[k : k + block])), step)
            k += block
        return q, v, queue[d:]

    @staticmethod
    def _quantise_rows(cmd: Vector, step: float) -> Vector:
        # np.round and round() both round half to even, and the products are the same: ``_quantise`` exactly.
        out: Vector = np.round(cmd / step) * step if step else cmd
        return out

    def _lag_fill(self, q: Vector, v: Vector, row: int, executed: Vector) -> None:
        """Rows ``row + 1 ..`` of ``q``, ``v`` after executing ``executed`` (B, n) from row ``row``."""
        demand = np.minimum(np.maximum(self._gain_rows * executed, self._v_min_rows), self._v_max_rows)  # as _advance
        for first in range(0, demand.shape[0], _LAG_BLOCK_CYCLES):
            chunk = demand[first : first + _LAG_BLOCK_CYCLES]
            r, b = row + first, chunk.shape[0]
            out = self._lag.matrix(b) @ np.vstack((q[r], v[r], chunk))
            q[r + 1 : r + 1 + b], v[r + 1 : r + 1 + b] = out[:b], out[b:]

    def _jump_to(self, q: Vector, v: Vector, issued: Vector) -> None:
        """The state after ``issued`` (m, n) were issued and ``m`` cycles run, ending at joints ``q``, ``v``."""
        d = self._config.dead_time_cycles
        if d:
            recent = [tuple(row) for row in issued[-d:].tolist()]
            self._fifo = deque((list(self._fifo) + recent)[-d:])
        self._q, self._v = q.tolist(), v.tolist()
        self._cycle += issued.shape[0]
