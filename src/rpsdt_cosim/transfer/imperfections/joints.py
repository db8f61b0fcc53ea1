"""Joint-level error sources: compliance under load, gear backlash, encoder quantisation.

The controller's joint positions are the motors' (the encoders sit on the motors, behind the gears);
the links are where these sources put them:

    q_link = backlash(q_motor) + K^-1 J^T W

* **Compliance** (flexure lumped into the joints, the usual model of 6R elastostatics): an external wrench
  ``W`` on the TCP (base axes, about the TCP) loads the joints with ``tau = J^T W`` and each joint yields
  ``tau_j / k_j``.  The TCP then moves by ``J K^-1 J^T W``, along the load.
* **Backlash**: a dead band of width ``b`` per joint (the play operator): the link stays where it is until
  the motor has taken up the play, then follows it ``b / 2`` behind.  A reversal therefore loses ``b`` of
  motor travel before the link moves.  Preload by gravity is not modelled (a stated simplification: it
  would keep A2/A3 on one flank, so this over-states their share).
* **Encoder**: the joint positions the controller and the lab PC see are the motors' quantised to the
  encoder's resolution.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.kernels.joints import play_rows

Vector = np.ndarray


def compliance_deflection(jacobian: Vector, wrench_rows: Vector, stiffness: Vector) -> Vector:
    """Joint deflections (m, n) in rad under external TCP wrenches ``wrench_rows`` (m, 6) [f; m], base axes.

    ``jacobian`` (6, n) is the TCP's geometric Jacobian in base axes, ``stiffness`` (n,) in N m/rad.
    """
    tau: Vector = np.asarray(wrench_rows, dtype=float).reshape(-1, 6) @ jacobian
    out: Vector = tau / stiffness
    return out


class Backlash:
    """The play operator per joint, with its memory (the link positions); rows are applied in order."""

    def __init__(self, width_rad: Vector, q0: Vector) -> None:
        self.half = np.asarray(width_rad, dtype=float) / 2.0
        self.link = np.array(q0, dtype=float)  # the link starts centred in the play

    def apply(self, q_motor_rows: Vector, advance: bool = True) -> Vector:
        """Link positions (m, n) for motor positions (m, n), oldest first; ``advance`` keeps the memory."""
        rows = np.asarray(q_motor_rows, dtype=float).reshape(-1, self.half.size)
        if kernels.enabled():
            out, link = play_rows(np.ascontiguousarray(rows), self.link, self.half)
            if advance:
                self.link = link
            return out
        out = np.empty_like(rows)
        link, half = self.link.copy(), self.half
        for i, q in enumerate(rows):  # the reference the kernel is tested against
            link = np.minimum(np.maximum(link, q - half), q + half)
            out[i] = link
        if advance:
            self.link = link
        return out

    def state(self) -> list[float]:
        return [float(x) for x in self.link]

    def restore(self, link: list[float]) -> None:
        self.link = np.array(link, dtype=float)


def encode(q: Vector, resolution_rad: float) -> Vector:
    """Joint positions as the encoders report them (rad): rounded to whole counts."""
    if resolution_rad <= 0.0:
        return np.asarray(q, dtype=float)
    out: Vector = np.round(np.asarray(q, dtype=float) / resolution_rad) * resolution_rad
    return out
