"""The tennis ball of the drop test: hysteretic, creeping and (optionally) viscous law on its compression.

The compression ``delta`` (m) is the approach of the two plates that squeeze the ball, 0 at first touch,
positive compressed. The force (N, >= 0) is the compressive force between ball and plates.

Rate-independent part (what a quasi-static RPsDT test sees)
-----------------------------------------------------------
*Loading (skeleton) branch*::

    F_L(d) = k1 d + (k0 - k1) d_b (1 - exp(-d / d_b)) + k3 <d - d_lin>^3

a stiff initial flattening (tangent ``k0``) that gives way, over ``d_b``, to the linear stage of the
buckled shell (tangent ``k1``, constant within 10 % from 0.015 m to ``d_lin`` = 0.035 m, paper Sec.
III-B), then the stiffening of the compressed gas and of the walls coming together (cubic beyond
``d_lin``).

The knee is what reconciles the published figures. The ITF forward deformation (0.56-0.74 cm at 80 N,
ITF rules) needs a secant stiffness of 11-14 kN/m; the first impact of the paper's 6.5 kg plate
from z0 = 0.205 m must be absorbed by ``m g (z0 - D + d_max)`` = 12.6 J at ``d_max`` ~ 0.06 m (90 % of
D). A branch that kept 12.3 kN/m up to 0.035 m would already store 7.5 J there at 430 N, and every
stiffening continuation would stop the plate near 0.045 m. Hollow rubber spheres pressed between
plates do show this knee: the flattened cap snaps through into an inverted dimple after a deflection
of a few wall thicknesses (3.3 mm here) and the slope drops to the gas-pressure-dominated value.

*Unloading* from the point ``(d_a, F_a)`` where the compression last turned back::

    F_U(d) = F_a (F_L(d) / F_L(d_a))^q        (q > 1; no permanent set: F_U(0) = 0)

*Reloading* from ``(d_s, F_s)`` toward the last reversal from the skeleton ``(d_r, F_r)``::

    F_R(d) = F_s + (F_r - F_s) s,  s = (F_L(d) - F_L(d_s)) / (F_L(d_r) - F_L(d_s))

and the skeleton again beyond ``d_r``. ``F_R`` is a weighted mean of two points on or below the
skeleton, so it never exceeds ``F_L``; ``F_U`` is convex in ``F_L``, so every reloading curve stays above
the unloading curve it started from, and an unloading curve begun on a reloading one stays above the
outer one: the loops nest between the branches. Full unloading (``d <= 0``) wipes the memory.

Creep (lab-time dependent)
--------------------------
A chain of Kelvin units with creep coefficients ``phi_i`` (creep deformation per elastic deformation,
as in the effective-modulus method for concrete). Under the imposed compression of a PsD test the
force is the rate-independent force divided by ``1 + sum(phi_i)``, so at a held compression the force
relaxes, and later contacts are softer (paper Fig. 7c). Each unit moves toward ``phi_inf_i * w`` with
``w = F / (F + F_ref)`` (small loads creep little) with time constant ``tau_i`` while creeping and the
ten times longer ``tau_recovery_i`` while recovering, over the lab time the caller says has passed.

Rate-dependent part (reference experiment only)
-----------------------------------------------
Hunt-Crossley damping, ``F_v = chi F_ri ddelta/dt``, with ``chi`` = 0.0577 s/m: the ball dropped alone
from 254 cm (7.06 m/s) onto a rigid floor then rebounds with e = 0.745, the middle of the ITF 0.73-0.76
(:func:`restitution_coefficient`). The hysteresis alone returns e = 0.94 at that impact; Hunt-Crossley's
``chi = 3 (1 - e_v) / (2 v)`` for the remaining ``e_v = 0.745 / 0.94`` gives a first guess of 0.044 s/m
(e = 0.78: the formula assumes a Hertzian law without hysteresis), refined with the same ODE.

Calibrated values (tests/transfer/test_tennis_ball.py measures them): forward deformation 0.65 cm
(secant 12.3 kN/m) and return deformation after 2.54 cm 0.95 cm (8.4 kN/m) at 80.07 N; drop-energy
balance on the skeleton ``d_max`` = 0.060 m (90 % of D) at 661 N. Creep: ``phi_inf`` 0.08 and 0.30 at
60 s and 900 s (recovery 600 s and 9000 s), ``F_ref`` = 100 N. A first contact of 250 + 250 pseudosteps
of 3 s to 0.060 m (25 min of lab time) leaves the ball 15 % softer than new (force at a given
compression), the paper's visibly softer later contacts; the creep during a 10 s ITF-like load changes
the force by under 1 %. The quasi-static loop from 0.060 m returns 70 % of the work (e = 0.84): the
damped successive contacts of the RPsDT drop test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.kernels.tennis_ball import force_path as compiled_force_path

# [transfer.specimen.params] of a tennis ball, declared with units and bounds in the scenario layer
from rpsdt_cosim.scenario.specimen_tables import CreepUnit as CreepUnit
from rpsdt_cosim.scenario.specimen_tables import TennisBallParams as TennisBallParams


class Branch(IntEnum):
    """Which curve of the hysteresis law the ball is on."""

    SKELETON = 0
    UNLOADING = 1
    RELOADING = 2


@dataclass(frozen=True)
class TennisBallState:
    """Everything the law remembers; plain floats, so it is cheap to copy and to serialise.

    Attributes
    ----------
    branch
        The curve the ball is on.
    delta_m, force_ri_n
        Compression and rate-independent, creep-free force at the last call.
    reversal_delta_m, reversal_force_n
        Last point where loading on the skeleton turned to unloading (``d_r``, ``F_r``).
    anchor_delta_m, anchor_force_n
        Start of the current unloading or reloading curve (``d_a``, ``F_a`` or ``d_s``, ``F_s``).
    creep_phi
        Creep coefficient of each Kelvin unit.
    lab_time_s
        Lab time the law has been advanced through.
    """

    branch: Branch = Branch.SKELETON
    delta_m: float = 0.0
    force_ri_n: float = 0.0
    reversal_delta_m: float = 0.0
    reversal_force_n: float = 0.0
    anchor_delta_m: float = 0.0
    anchor_force_n: float = 0.0
    creep_phi: tuple[float, ...] = field(default_factory=tuple)
    lab_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values, for checkpoints (the fields read directly: ``asdict`` deep-copies, and
        the emulator saves this memory before every motion)."""
        return {"branch": int(self.branch), "delta_m": self.delta_m, "force_ri_n": self.force_ri_n,
                "reversal_delta_m": self.reversal_delta_m, "reversal_force_n": self.reversal_force_n,
                "anchor_delta_m": self.anchor_delta_m, "anchor_force_n": self.anchor_force_n,
                "creep_phi": list(self.creep_phi), "lab_time_s": self.lab_time_s}

    @staticmethod
    def from_dict(data: dict[str, Any]) -> TennisBallState:
        """The state :meth:`to_dict` wrote."""
        return TennisBallState(**{**data, "branch": Branch(data["branch"]), "creep_phi": tuple(data["creep_phi"])})

    @property
    def creep_total(self) -> float:
        """Sum of the creep coefficients: the force at a given compression is divided by 1 + this."""
        return math.fsum(self.creep_phi)


class TennisBallLaw:
    """The ball's force on its compression, with hysteresis and creep memory.

    Parameters
    ----------
    params
        The calibrated ball (defaults: see the module docstring).
    """

    def __init__(self, params: TennisBallParams | None = None) -> None:
        self.params = params if params is not None else TennisBallParams()
        self._state = TennisBallState(creep_phi=tuple(0.0 for _ in self.params.creep))

    # ---------------------------------------------------------------- public API
    def force(self, delta_m: float, lab_dt_s: float = 0.0, delta_rate_mps: float = 0.0,
              include_viscous: bool = False) -> float:
        """Advance the ball to compression ``delta_m`` and return its compressive force (N, >= 0).

        Parameters
        ----------
        delta_m
            Compression (m), 0 at first touch; <= 0 means out of contact.
        lab_dt_s
            Lab time (s) since the previous call; the ball is taken to have sat at ``delta_m`` over it
            (this is what drives creep and its recovery).
        delta_rate_mps
            Compression rate (m/s), used only with ``include_viscous``.
        include_viscous
            Add the Hunt-Crossley term (for the monolithic reference experiment, never for a PsD test).
        """
        f = self.force_path((delta_m,), lab_dt_s)[0]
        return self._with_viscous(f, delta_rate_mps) if include_viscous else f

    def peek(self, delta_m: float, lab_dt_s: float = 0.0, delta_rate_mps: float = 0.0,
             include_viscous: bool = False) -> float:
        """The force :meth:`force` would return, without changing the ball's memory."""
        state = self._state
        try:
            return self.force(delta_m, lab_dt_s, delta_rate_mps, include_viscous)
        finally:
            self._state = state

    def force_path(self, deltas_m: Sequence[float], lab_dt_s: float = 0.0) -> list[float]:
        """Advance the ball through each compression in turn, ``lab_dt_s`` apart; the forces (N, >= 0).

        The law itself (the module docstring's rules); :meth:`force` is one step of it. The emulator loads
        the ball once per 12 ms cycle, 251 times a pseudostep, so the memory is held in local floats along
        the path and the frozen state is built once, at the end.
        """
        if not (lab_dt_s >= 0.0 and math.isfinite(lab_dt_s)):
            raise TransferError(f"tennis ball needs lab_dt_s >= 0, got lab_dt_s={lab_dt_s}")
        p, s = self.params, self._state
        k1, knee, d_lin, k3, q = (p.k_linear_n_per_m, p.knee_m, p.linear_limit_m, p.k_stiffening_n_per_m3,
                                  p.unloading_exponent)
        k_knee = (p.k_initial_n_per_m - p.k_linear_n_per_m) * p.knee_m
        exp, isfinite = math.exp, math.isfinite
        if kernels.enabled() and len(deltas_m):
            path = np.asarray(deltas_m, dtype=float)
            if bool(np.all(np.isfinite(path))):  # else the reference below names the bad compression
                return self._force_path_compiled(path, lab_dt_s)

        def skeleton(d: float) -> float:  # skeleton_force_n, term for term, on local floats
            if d <= 0.0:
                return 0.0
            f = k1 * d + k_knee * (1.0 - exp(-d / knee))
            excess = d - d_lin
            if excess > 0.0:
                f += k3 * excess * excess * excess
            return f

        creeping = lab_dt_s != 0.0 and bool(p.creep)
        phi_inf = [u.phi_inf for u in p.creep]
        decay = [exp(-lab_dt_s / u.tau_s) for u in p.creep]
        decay_recovery = [exp(-lab_dt_s / u.tau_recovery_s) for u in p.creep]
        units = range(len(p.creep))
        f_ref = p.creep_reference_force_n
        skel_, unl_, rel_ = int(Branch.SKELETON), int(Branch.UNLOADING), int(Branch.RELOADING)
        branch, d_prev, f_prev = int(s.branch), s.delta_m, s.force_ri_n
        rev_d, rev_f, anc_d, anc_f = s.reversal_delta_m, s.reversal_force_n, s.anchor_delta_m, s.anchor_force_n
        phi, lab_time = list(s.creep_phi), s.lab_time_s
        at_anc, f_anc, at_rev, f_rev = math.nan, 0.0, math.nan, 0.0  # nan: nothing cached yet
        softening = 1.0 + _creep_sum(phi)
        out: list[float] = []
        for d in deltas_m:
            if not isfinite(d):
                where = f" (call {len(out)} of a path)" if len(deltas_m) > 1 else ""
                raise TransferError(f"tennis ball needs a finite compression, got delta_m={d}{where}")
            if d <= 0.0:  # out of contact: the memory is wiped
                branch, f, rev_d, rev_f, anc_d, anc_f = skel_, 0.0, 0.0, 0.0, 0.0, 0.0
            else:
                if d < d_prev and branch != unl_:
                    if branch == skel_:
                        rev_d, rev_f = d_prev, f_prev
                    branch, anc_d, anc_f = unl_, d_prev, f_prev
                elif d > d_prev and branch == unl_:
                    branch, anc_d, anc_f = rel_, d_prev, f_prev
                if branch == rel_ and d >= rev_d:
                    branch = skel_
                if branch == skel_:
                    f = skeleton(d)
                else:
                    if anc_d != at_anc:  # the skeleton at the curve's start, computed once per curve
                        at_anc, f_anc = anc_d, skeleton(anc_d)
                    if branch == unl_:
                        f = anc_f * (skeleton(d) / f_anc) ** q if f_anc > 0.0 else 0.0
                    else:
                        if rev_d != at_rev:
                            at_rev, f_rev = rev_d, skeleton(rev_d)
                        w = (skeleton(d) - f_anc) / (f_rev - f_anc) if f_rev > f_anc else 1.0
                        f = anc_f + (rev_f - anc_f) * w
            if creeping:
                w, total = f / (f + f_ref), 0.0
                for i in units:
                    x, target = phi[i], phi_inf[i] * w
                    x = target + (x - target) * (decay[i] if target > x else decay_recovery[i])
                    phi[i] = x
                    total += x
                softening = 1.0 + total
            out.append(f / softening)
            d_prev, f_prev = d, f
            lab_time += lab_dt_s
        if out:
            self._state = TennisBallState(Branch(branch), d_prev, f_prev, rev_d, rev_f, anc_d, anc_f, tuple(phi),
                                          lab_time)
        return out

    def _force_path_compiled(self, path: np.ndarray, lab_dt_s: float) -> list[float]:
        """:meth:`force_path` through :func:`rpsdt_cosim.kernels.tennis_ball.force_path` (the same bits)."""
        forces, m, phi = compiled_force_path(path, *self.kernel_inputs(lab_dt_s))
        self.set_kernel_state(m, phi)
        out: list[float] = forces.tolist()
        return out

    def kernel_inputs(self, lab_dt_s: float) -> tuple[np.ndarray, bool, np.ndarray, np.ndarray, np.ndarray,
                                                       np.ndarray, np.ndarray]:
        """The law and its memory as the kernels of :mod:`rpsdt_cosim.kernels.tennis_ball` take them:
        (law, creeping, phi_inf, decay, decay_recovery, memory, phi) for steps ``lab_dt_s`` apart."""
        p, s = self.params, self._state
        k_knee = (p.k_initial_n_per_m - p.k_linear_n_per_m) * p.knee_m
        law = np.array([p.k_linear_n_per_m, p.knee_m, p.linear_limit_m, p.k_stiffening_n_per_m3,
                        p.unloading_exponent, k_knee, p.creep_reference_force_n])
        memory = np.array([float(int(s.branch)), s.delta_m, s.force_ri_n, s.reversal_delta_m, s.reversal_force_n,
                           s.anchor_delta_m, s.anchor_force_n, s.lab_time_s, lab_dt_s])
        exp = math.exp
        return (law, lab_dt_s != 0.0 and bool(p.creep), np.array([u.phi_inf for u in p.creep], dtype=float),
                np.array([exp(-lab_dt_s / u.tau_s) for u in p.creep], dtype=float),
                np.array([exp(-lab_dt_s / u.tau_recovery_s) for u in p.creep], dtype=float), memory,
                np.array(s.creep_phi, dtype=float))

    def set_kernel_state(self, memory: np.ndarray, phi: np.ndarray) -> None:
        """Continue from a kernel's memory (the first 9 slots of ``kernel_inputs``'s layout) and creep."""
        v = memory.tolist()
        self._state = TennisBallState(Branch(int(v[0])), v[1], v[2], v[3], v[4], v[5], v[6], tuple(phi.tolist()),
                                      v[7])

    def state(self) -> TennisBallState:
        """The ball's memory (immutable; give it back to :meth:`restore`)."""
        return self._state

    def restore(self, state: TennisBallState | dict[str, Any]) -> None:
        """Continue from ``state`` (or its :meth:`TennisBallState.to_dict`)."""
        if isinstance(state, dict):
            state = TennisBallState.from_dict(state)
        if len(state.creep_phi) != len(self.params.creep):
            raise TransferError(f"tennis ball state has {len(state.creep_phi)} creep units, "
                                f"the law has {len(self.params.creep)}")
        self._state = state

    def skeleton_force_n(self, delta_m: float) -> float:
        """The loading (skeleton) branch ``F_L`` (N) at compression ``delta_m`` (m); 0 for delta <= 0."""
        p = self.params
        if delta_m <= 0.0:
            return 0.0
        f = p.k_linear_n_per_m * delta_m + (p.k_initial_n_per_m - p.k_linear_n_per_m) * p.knee_m * (
            1.0 - math.exp(-delta_m / p.knee_m))
        excess = delta_m - p.linear_limit_m
        if excess > 0.0:
            f += p.k_stiffening_n_per_m3 * excess * excess * excess
        return f

    def skeleton_energy_j(self, delta_m: float) -> float:
        """Work (J) done on the ball loading it along the skeleton from 0 to ``delta_m`` (closed form)."""
        p = self.params
        if delta_m <= 0.0:
            return 0.0
        e = 0.5 * p.k_linear_n_per_m * delta_m**2 + (p.k_initial_n_per_m - p.k_linear_n_per_m) * p.knee_m * (
            delta_m - p.knee_m * (1.0 - math.exp(-delta_m / p.knee_m)))
        excess = delta_m - p.linear_limit_m
        if excess > 0.0:
            e += 0.25 * p.k_stiffening_n_per_m3 * excess**4
        return e

    # ---------------------------------------------------------------- internals
    def _with_viscous(self, f: float, delta_rate_mps: float) -> float:
        # Hunt-Crossley: damping proportional to the elastic force, so it vanishes at first touch.
        return max(0.0, f * (1.0 + self.params.viscous_chi_s_per_m * delta_rate_mps))


def _creep_sum(phi: Sequence[float]) -> float:
    """Sum of the creep coefficients in order from 0.0: the one sum both force paths use, to the bit."""
    total = 0.0
    for x in phi:
        total += x
    return total


def restitution_coefficient(params: TennisBallParams | None = None, impact_speed_mps: float = 7.06,
                            time_step_s: float = 2e-6) -> float:
    """Coefficient of restitution of the ball alone dropped onto a rigid floor (rate terms included).

    The ball is a point mass ``params.mass_kg`` on the law, its compression against the floor taken
    as ``delta`` (an approximation: the law is calibrated between two plates). Semi-implicit Euler at
    ``time_step_s`` until the ball leaves the floor. 7.06 m/s is the speed after the ITF drop of 254 cm.
    """
    p = params if params is not None else TennisBallParams()
    law = TennisBallLaw(p)
    delta, rate, t = 0.0, impact_speed_mps, 0.0
    while delta >= 0.0 and t < 1.0:
        f = law.force(delta, lab_dt_s=time_step_s, delta_rate_mps=rate, include_viscous=True)
        rate -= f / p.mass_kg * time_step_s
        delta += rate * time_step_s
        t += time_step_s
    if t >= 1.0:
        raise TransferError(f"the ball did not rebound within 1 s at {impact_speed_mps} m/s")
    return -rate / impact_speed_mps
