"""The specimen's weight on the F/T sensor, and the lab's gravity compensation with an imperfect estimate.

What hangs beyond the sensor (the specimen and its adapter) has mass ``m`` and centre of gravity ``c`` in
the sensor frame.  In the sensor frame its weight is ``f = m R_lab_sensor^T g_lab`` with moment ``c x f``.
The sensor is tared once, at the start pose, so it reads the contact wrench plus the change of that
weight since then (the ABB tilting the drogue).

The lab compensates with an estimate ``m_hat, c_hat`` (identified by least squares over several
orientations, the static model of Bagge Carlson, arXiv:1904.06158) and the orientation its own encoders
and nominal kinematics give.  The residual is ``(G - G_hat)(now) - (G - G_hat)(tare)``: zero while the
orientation stays at the tare's, growing with the tilt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Vector = np.ndarray
GRAVITY_LAB = np.array([0.0, 0.0, -9.81])  # the lab's z is up (both robots stand on the floor)


@dataclass(frozen=True)
class Payload:
    """Mass (kg) and centre of gravity ``cg_sensor_m`` (m) of a payload: in the sensor frame for the sensor's
    models, in the TCP frame where a robot's joint loads are computed (``LabImperfections``)."""

    mass_kg: float
    cg_sensor_m: tuple[float, float, float]

    def wrench_rows(self, R_lab_sensor: Vector) -> Vector:
        """The weight's wrench (m, 6) [f; m] in the sensor frame about its origin, per rotation (m, 3, 3)."""
        R = np.asarray(R_lab_sensor, dtype=float).reshape(-1, 3, 3)
        out = np.empty((R.shape[0], 6))
        g, c = GRAVITY_LAB, self.cg_sensor_m
        # R^T g per row and c x f, written out: einsum's and np.cross's set-up cost more than their
        # arithmetic on a motion's few hundred rows (the same products and sums, so the same bits).
        f = out[:, :3]
        np.multiply(self.mass_kg, R[:, 0, :] * g[0] + R[:, 1, :] * g[1] + R[:, 2, :] * g[2], out=f)
        out[:, 3] = c[1] * f[:, 2] - c[2] * f[:, 1]
        out[:, 4] = c[2] * f[:, 0] - c[0] * f[:, 2]
        out[:, 5] = c[0] * f[:, 1] - c[1] * f[:, 0]
        return out

    def change_since_tare(self, R_lab_sensor: Vector, R_tare: Vector) -> Vector:
        """What the tared sensor reads of the weight (m, 6): now minus at the tare."""
        out: Vector = self.wrench_rows(R_lab_sensor) - self.wrench_rows(R_tare)
        return out


def estimated(payload: Payload, mass_error: float, cg_error_m: float, rng: np.random.Generator) -> Payload:
    """The lab's identified estimate: relative mass error ``N(0, mass_error)``, CG off by ``N(0, cg_error)``."""
    m_hat = payload.mass_kg * (1.0 + float(rng.normal(0.0, mass_error)))
    c_hat = np.asarray(payload.cg_sensor_m, dtype=float) + rng.normal(0.0, cg_error_m, 3)
    return Payload(m_hat, (float(c_hat[0]), float(c_hat[1]), float(c_hat[2])))
