"""What a motion's contact wrenches become in the lab, in one compiled pass (``transfer.motion_tail``).

Per cycle row, as the numpy path of ``transfer.emulated_monitors._BatchMonitor`` forms it: the contact
wrench on B moved into the sensor frame, the payload's weight change since the tare and the sensor's
cross-talk and drift added (where the error budget has them), the sensor's digitised stream
(:func:`.sensor.digitised_stream`, the normal draws given), each sample's test against the SSLC's
limits, and the motor torques of every robot (gravity, payload, ``J^T W`` of the contact) with the first
one beyond its stop limit. The same products in the same order as the numpy path, except that numpy's
matrix products may use BLAS's order or fused multiply-adds: equal to ~1e-16 relative, not to the bit.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.deflected_probe import _external
from rpsdt_cosim.kernels.sensor import digitised_stream


@njit
def _rotated(w: np.ndarray, R: np.ndarray, a: int, first: int) -> float:
    """Entry ``a`` of ``w[first:first + 3] @ R.T``."""
    out: float = w[first] * R[a, 0] + w[first + 1] * R[a, 1] + w[first + 2] * R[a, 2]
    return out


@njit
def sensor_and_loads(wrench_b: np.ndarray, sensor_rt: np.ndarray, imp_sensor: bool, payload_on: bool,
                     R_b_rows: np.ndarray, R_b_sensor: np.ndarray, payload_mc: np.ndarray, tare_row: np.ndarray,
                     ft_matrix: np.ndarray, ft_rate: np.ndarray, t0_lab_s: float, first_cycle: int, cycle_s: float,
                     per_row: int, noise: np.ndarray, stream: np.ndarray, carries_a: np.ndarray, R_tcp: np.ndarray,
                     jacobian: np.ndarray, gravity: np.ndarray, weight: np.ndarray, rel_rt: np.ndarray,
                     stop_nm: np.ndarray, limits: np.ndarray
                     ) -> tuple[np.ndarray, int, bool, np.ndarray, np.ndarray, int, int]:
    """The samples, how many were saturated and whether the last was, the motor torques, the samples not
    clearly within the SSLC's limits, and the first torque over its stop limit (row, column; -1 if none)
    of a motion's contact wrenches ``wrench_b`` (m, 6) on B in B's frame.

    ``sensor_rt`` (4, 3): T_sensor_b's rotation and (row 3) position. With ``imp_sensor`` the true wrench
    gets, if ``payload_on``, the weight change since the tare (``R_b_rows`` (m, 3, 3) B's true lab
    rotations, ``R_b_sensor`` T_b_sensor's rotation, ``payload_mc`` mass and CG, ``tare_row`` the weight's
    wrench at the tare), then the cross-talk ``ft_matrix`` and the drift ``ft_rate`` per second of lab
    time, row ``i`` at ``t0_lab_s + (first_cycle + i) * cycle_s``. ``stream`` (5, 6): bias, std, full
    scale, count, tare offset of the sensor; ``noise`` its standard normal draws. Per robot ``r``:
    ``carries_a[r]`` (its specimen is A: the reaction, moved to A's origin by ``rel_rt``, T_A_B's
    rotation and position), ``R_tcp[r]``, ``jacobian[r]`` (6, n), ``gravity[r]`` (n,), ``weight[r]``
    (6,) its payload at the TCP. ``stop_nm`` (R n,) the torques the SSLC stops beyond; ``limits`` (8,):
    the squared force and torque magnitudes cleared, the per-axis force and torque limits (inf: none).
    """
    m = wrench_b.shape[0]
    R_s, t_s = sensor_rt[:3], sensor_rt[3]
    true = np.empty((m, 6))
    now = np.empty(6)
    Rs = np.empty((3, 3))
    g = (0.0, 0.0, -9.81)  # payload.GRAVITY_LAB
    mass, cg = payload_mc[0], payload_mc[1:]
    for i in range(m):
        w = wrench_b[i]
        for a in range(3):
            true[i, a] = _rotated(w, R_s, a, 0)
        for a in range(3):
            true[i, 3 + a] = _rotated(w, R_s, a, 3)
        f0, f1, f2 = true[i, 0], true[i, 1], true[i, 2]
        true[i, 3] += t_s[1] * f2 - t_s[2] * f1
        true[i, 4] += t_s[2] * f0 - t_s[0] * f2
        true[i, 5] += t_s[0] * f1 - t_s[1] * f0
        if not imp_sensor:
            continue
        if payload_on:  # Payload.change_since_tare
            for r in range(3):
                for c in range(3):
                    Rs[r, c] = (R_b_rows[i, r, 0] * R_b_sensor[0, c] + R_b_rows[i, r, 1] * R_b_sensor[1, c]
                                + R_b_rows[i, r, 2] * R_b_sensor[2, c])
            for c in range(3):
                now[c] = mass * (Rs[0, c] * g[0] + Rs[1, c] * g[1] + Rs[2, c] * g[2])
            now[3] = cg[1] * now[2] - cg[2] * now[1]
            now[4] = cg[2] * now[0] - cg[0] * now[2]
            now[5] = cg[0] * now[1] - cg[1] * now[0]
            for c in range(6):
                true[i, c] = true[i, c] + (now[c] - tare_row[c])
        t = t0_lab_s + (first_cycle + i) * cycle_s
        for c in range(6):
            now[c] = true[i, c]
        for a in range(6):  # FtErrors.apply
            acc = now[0] * ft_matrix[a, 0]
            for c in range(1, 6):
                acc += now[c] * ft_matrix[a, c]
            true[i, a] = acc + t * ft_rate[a]
    samples, n_saturated, last = digitised_stream(true, per_row, noise, stream[0], stream[1], stream[2],
                                                  stream[3], stream[4])
    n_samples = samples.shape[0]
    suspect = np.empty(n_samples, dtype=np.int64)
    n_suspect = 0
    for k in range(n_samples):  # EmulatedTransfer._clearly_within_limits
        s = samples[k]
        ok = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] <= limits[0]
              and s[3] * s[3] + s[4] * s[4] + s[5] * s[5] <= limits[1])
        for c in range(3):
            ok = ok and abs(s[c]) <= limits[2 + c] and abs(s[3 + c]) <= limits[5 + c]
        if not ok:
            suspect[n_suspect] = k
            n_suspect += 1
    n_robots, n_joints = jacobian.shape[0], jacobian.shape[2]
    tau = np.empty((m, n_robots * n_joints))
    ext = np.empty(6)
    over_row, over_col = -1, -1
    R_rel, t_rel = rel_rt[:3], rel_rt[3]
    for i in range(m):  # LabImperfections.joint_torques, JointLoadLog.stop_row
        for r in range(n_robots):
            _external(wrench_b[i], carries_a[r], R_rel, t_rel, R_tcp[r], ext)  # the load on r's specimen
            for c in range(6):
                ext[c] += weight[r, c]
            J = jacobian[r]
            for j in range(n_joints):
                acc = ext[0] * J[0, j]
                for c in range(1, 6):
                    acc += ext[c] * J[c, j]
                col = r * n_joints + j
                tau[i, col] = gravity[r, j] - acc
                if over_row < 0 and abs(tau[i, col]) > stop_nm[col]:
                    over_row, over_col = i, col
    return samples, n_saturated, last, tau, suspect[:n_suspect], over_row, over_col
