"""The tennis ball's hysteresis-and-creep law along a path of compressions, one compiled loop.

The loop of :meth:`rpsdt_cosim.transfer.specimen.tennis_ball.TennisBallLaw.force_path` (its reference)
statement for statement; ``math.exp`` and ``**`` reach the same C library in both, so the forces agree
to the bit. The memory goes in and out as floats: the branch, last compression and force, the reversal
and anchor points, the creep coefficients and the lab time.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit

SKELETON, UNLOADING, RELOADING = 0, 1, 2  # TennisBallLaw's Branch values


@njit
def _skeleton(d: float, k1: float, k_knee: float, knee: float, d_lin: float, k3: float) -> float:
    if d <= 0.0:
        return 0.0
    f = k1 * d + k_knee * (1.0 - math.exp(-d / knee))
    excess = d - d_lin
    if excess > 0.0:
        f += k3 * excess * excess * excess
    return f


@njit
def force_path(deltas: np.ndarray, law: np.ndarray, creeping: bool, phi_inf: np.ndarray, decay: np.ndarray,
               decay_recovery: np.ndarray, memory: np.ndarray, phi: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces (m,) along the finite compressions ``deltas`` (m,), and the memory and creep after them.

    ``law`` = (k1, knee, d_lin, k3, q, k_knee, f_ref); ``memory`` = (branch, d_prev, f_prev, rev_d, rev_f,
    anc_d, anc_f, lab_time, lab_dt).
    """
    k1, knee, d_lin, k3, q, k_knee, f_ref = law[0], law[1], law[2], law[3], law[4], law[5], law[6]
    branch = int(memory[0])
    d_prev, f_prev, rev_d, rev_f, anc_d, anc_f = memory[1], memory[2], memory[3], memory[4], memory[5], memory[6]
    lab_time, lab_dt = memory[7], memory[8]
    phi = phi.copy()
    at_anc, f_anc, at_rev, f_rev = math.nan, 0.0, math.nan, 0.0
    softening = 0.0
    for x in phi:  # summed in order from 0.0, as the reference's _creep_sum
        softening += x
    softening = 1.0 + softening
    out = np.empty(deltas.shape[0])
    for n in range(deltas.shape[0]):
        d = deltas[n]
        if d <= 0.0:  # out of contact: the memory is wiped
            branch, f, rev_d, rev_f, anc_d, anc_f = SKELETON, 0.0, 0.0, 0.0, 0.0, 0.0
        else:
            if d < d_prev and branch != UNLOADING:
                if branch == SKELETON:
                    rev_d, rev_f = d_prev, f_prev
                branch, anc_d, anc_f = UNLOADING, d_prev, f_prev
            elif d > d_prev and branch == UNLOADING:
                branch, anc_d, anc_f = RELOADING, d_prev, f_prev
            if branch == RELOADING and d >= rev_d:
                branch = SKELETON
            if branch == SKELETON:
                f = _skeleton(d, k1, k_knee, knee, d_lin, k3)
            else:
                if anc_d != at_anc:
                    at_anc, f_anc = anc_d, _skeleton(anc_d, k1, k_knee, knee, d_lin, k3)
                if branch == UNLOADING:
                    f = anc_f * (_skeleton(d, k1, k_knee, knee, d_lin, k3) / f_anc) ** q if f_anc > 0.0 else 0.0
                else:
                    if rev_d != at_rev:
                        at_rev, f_rev = rev_d, _skeleton(rev_d, k1, k_knee, knee, d_lin, k3)
                    w = ((_skeleton(d, k1, k_knee, knee, d_lin, k3) - f_anc) / (f_rev - f_anc)
                         if f_rev > f_anc else 1.0)
                    f = anc_f + (rev_f - anc_f) * w
        if creeping:
            w, total = f / (f + f_ref), 0.0
            for i in range(phi.shape[0]):
                x, target = phi[i], phi_inf[i] * w
                x = target + (x - target) * (decay[i] if target > x else decay_recovery[i])
                phi[i] = x
                total += x
            softening = 1.0 + total
        out[n] = f / softening
        d_prev, f_prev = d, f
        lab_time += lab_dt
    state = np.array([float(branch), d_prev, f_prev, rev_d, rev_f, anc_d, anc_f, lab_time, lab_dt])
    return out, state, phi
