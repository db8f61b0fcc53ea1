"""The interface energy monitor: how much energy the coupling itself puts into the contact.

A pseudostep measures the wrench W_i on body B at the relative pose x_i and the master then applies some
wrench over the step to x_{i+1} (held: W_i, eq. (3) of the paper; or predicted). Through the power bond at
the interface the applied wrench does the work

    A_i = 1/2 (W_i + W_applied,end) . dq_i          (the applied wrench is linear over the step)

along the step's relative displacement dq_i (B's motion relative to A in B's frame at x_i: translation and
rotation vector). The best estimate of what the specimen really did over that path, without measuring it
again, is the trapezoid between the measurements at both ends,

    M_i = 1/2 (W_i + W_{i+1}) . dq_i .

A_i - M_i is the energy the coupling adds in the step: for the hold it is -1/2 (W_{i+1} - W_i) . dq_i, which
is +1/2 k dq^2 for a spring (the hold's delay injects energy: negative damping). The monitor keeps the sum
(interface_energy_error_j) and its ratio to the energy the interface exchanged so far, sum |M_i|
(interface_energy_error_rel). This is the energy error monitor of hybrid testing (Mosqueda, Stojadinovic and
Mahin 2007) and the power-bond residual of co-simulation (Sadjina et al. 2017) applied to a pseudostep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpsdt_cosim.spatial import Pose


def rotation_vector(quat_wxyz: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of a unit quaternion, the short way round."""
    w, v = float(quat_wxyz[0]), np.asarray(quat_wxyz[1:], dtype=float)
    if w < 0.0:
        w, v = -w, -v
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return 2.0 * v  # the first-order term; exact to O(angle^3)
    return v * (2.0 * math.atan2(s, w) / s)


def displacement(pose_from: Pose, pose_to: Pose) -> np.ndarray:
    """B's displacement from ``pose_from`` to ``pose_to`` (both B in A) in B's frame at the start:
    translation (m) and rotation vector (rad), the 6 coordinates a wrench (force, torque) does work along."""
    step = pose_from.inverse() @ pose_to
    return np.concatenate([step.position_m, rotation_vector(step.quat_wxyz)])


@dataclass
class StepEnergy:
    """One closed step: the applied work, the measured-path work and the monitor's totals after it."""

    applied_j: float
    measured_j: float
    error_j: float
    exchanged_j: float
    #: Standard deviation of applied_j - measured_j that the measurements' scatter explains (master/noise.py).
    noise_j: float = 0.0

    @property
    def error_rel(self) -> float:
        return self.error_j / self.exchanged_j if self.exchanged_j > 0.0 else 0.0


@dataclass
class EnergyMonitor:
    """Sums the interface energy error over the run (see the module docstring)."""

    error_j: float = 0.0
    exchanged_j: float = 0.0
    n_steps: int = 0

    def close(self, applied: tuple[np.ndarray, np.ndarray], measured: tuple[np.ndarray, np.ndarray],
              dq: np.ndarray, noise_j: float = 0.0) -> StepEnergy:
        """Close one step: the applied wrench at its start and end, the measured one at its start and end
        (zero at the end when the bodies separated), the relative displacement over it, and the scatter
        of its error (for the h_c controller; not booked)."""
        work_applied = 0.5 * float(np.dot(applied[0] + applied[1], dq))
        work_measured = 0.5 * float(np.dot(measured[0] + measured[1], dq))
        return self.add(work_applied, work_measured, noise_j)

    def add(self, applied: float, measured: float, noise_j: float = 0.0) -> StepEnergy:
        """Add one step's applied and measured-path work (J)."""
        self.error_j += applied - measured
        self.exchanged_j += abs(measured)
        self.n_steps += 1
        return StepEnergy(applied, measured, self.error_j, self.exchanged_j, noise_j)

    @property
    def error_rel(self) -> float:
        return self.error_j / self.exchanged_j if self.exchanged_j > 0.0 else 0.0

    def snapshot(self) -> dict[str, float]:
        return {"error_j": self.error_j, "exchanged_j": self.exchanged_j, "n_steps": self.n_steps}

    def restore(self, snap: dict[str, float]) -> None:
        self.error_j = float(snap["error_j"])
        self.exchanged_j = float(snap["exchanged_j"])
        self.n_steps = int(snap["n_steps"])
