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


#: Slots of the law's memory array (:func:`law_step`): the state, then the per-curve caches of the skeleton.
BRANCH, D_PREV, F_PREV, REV_D, REV_F, ANC_D, ANC_F, LAB_TIME, LAB_DT = range(9)  # force_path's memory
SOFTENING, AT_ANC, F_ANC, AT_REV, F_REV = range(9, 14)
MEMORY_SIZE = 14


@njit
def law_step(d: float, law: np.ndarray, creeping: bool, phi_inf: np.ndarray, decay: np.ndarray,
             decay_recovery: np.ndarray, mem: np.ndarray, phi: np.ndarray) -> float:
    """One compression ``d`` of the path: the force, with ``mem`` (``MEMORY_SIZE``) and ``phi`` advanced in place.

    ``law`` = (k1, knee, d_lin, k3, q, k_knee, f_ref); the statements of the reference's loop body.
    """
    k1, knee, d_lin, k3, q, k_knee, f_ref = law[0], law[1], law[2], law[3], law[4], law[5], law[6]
    branch = int(mem[BRANCH])
    d_prev, f_prev = mem[D_PREV], mem[F_PREV]
    rev_d, rev_f, anc_d, anc_f = mem[REV_D], mem[REV_F], mem[ANC_D], mem[ANC_F]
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
            if anc_d != mem[AT_ANC]:  # the skeleton at the curve's start, computed once per curve
                mem[AT_ANC], mem[F_ANC] = anc_d, _skeleton(anc_d, k1, k_knee, knee, d_lin, k3)
            f_anc = mem[F_ANC]
            if branch == UNLOADING:
                f = anc_f * (_skeleton(d, k1, k_knee, knee, d_lin, k3) / f_anc) ** q if f_anc > 0.0 else 0.0
            else:
                if rev_d != mem[AT_REV]:
                    mem[AT_REV], mem[F_REV] = rev_d, _skeleton(rev_d, k1, k_knee, knee, d_lin, k3)
                f_rev = mem[F_REV]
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
        mem[SOFTENING] = 1.0 + total
    mem[BRANCH], mem[D_PREV], mem[F_PREV] = float(branch), d, f
    mem[REV_D], mem[REV_F], mem[ANC_D], mem[ANC_F] = rev_d, rev_f, anc_d, anc_f
    mem[LAB_TIME] += mem[LAB_DT]
    out: float = f / mem[SOFTENING]
    return out


@njit
def law_memory(memory: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """:func:`law_step`'s memory array from ``force_path``'s ``memory`` (9,): caches empty, softening
    1 + sum(phi) summed in order from 0.0, as the reference's ``_creep_sum``."""
    mem = np.empty(MEMORY_SIZE)
    for i in range(9):  # a loop, not a slice assignment: numba compiles those into far more code
        mem[i] = memory[i]
    total = 0.0
    for x in phi:
        total += x
    mem[SOFTENING] = 1.0 + total
    mem[AT_ANC], mem[F_ANC], mem[AT_REV], mem[F_REV] = math.nan, 0.0, math.nan, 0.0
    return mem


@njit
def force_path(deltas: np.ndarray, law: np.ndarray, creeping: bool, phi_inf: np.ndarray, decay: np.ndarray,
               decay_recovery: np.ndarray, memory: np.ndarray, phi: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces (m,) along the finite compressions ``deltas`` (m,), and the memory and creep after them.

    ``law`` = (k1, knee, d_lin, k3, q, k_knee, f_ref); ``memory`` = (branch, d_prev, f_prev, rev_d, rev_f,
    anc_d, anc_f, lab_time, lab_dt).
    """
    phi = phi.copy()
    mem = law_memory(memory, phi)
    out = np.empty(deltas.shape[0])
    for n in range(deltas.shape[0]):
        out[n] = law_step(deltas[n], law, creeping, phi_inf, decay, decay_recovery, mem, phi)
    after = np.empty(9)
    for i in range(9):
        after[i] = mem[i]
    return out, after, phi
