"""A motion's sensor stream, SSLC sample test and joint loads in one compiled call
(:func:`rpsdt_cosim.kernels.motion_tail.sensor_and_loads`).

``_BatchMonitor`` (``transfer.emulated_monitors``) has the contact wrench of every cycle of a motion and
the poses of B; what follows is the same for every specimen: the wrench into the sensor frame, the error
budget's sensor terms, the digitised stream, which samples the SSLC must look at one by one, and the
motor torques with the first beyond its stop limit. Its numpy path stays the reference (kernels off).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rpsdt_cosim.kernels.motion_tail import sensor_and_loads
from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer.imperfections.lab_model import weight_at_tcp

if TYPE_CHECKING:
    from rpsdt_cosim.transfer.emulated import EmulatedTransfer

Vector = np.ndarray


@dataclass(frozen=True)
class SensedMotion:
    """The sensor's samples (n, 6), the motor torques (m, N), the samples the SSLC must test one by one
    (their indices, in order) and the first torque beyond its stop limit ((row, column) or None)."""

    samples: Vector
    tau: Vector
    suspect: Vector
    over: tuple[int, int] | None


def _rt(pose: Pose) -> Vector:
    out = np.empty((4, 3))
    out[:3], out[3] = pose.rotation, pose.position_m
    return out


class TailConstants:
    """What the kernel takes that no motion changes, for one emulated lab (built on its first motion)."""

    def __init__(self, o: EmulatedTransfer) -> None:
        imp = o._imp
        self.sensor_rt = _rt(o._pose_sensor_b)
        payload = imp.payload_sensor
        self.payload_on = payload is not None
        self.R_b_sensor = np.ascontiguousarray(imp.pose_b_sensor.rotation)
        self.payload_mc = np.zeros(4)
        self.tare_row = np.zeros(6)
        if payload is not None:
            self.payload_mc[0], self.payload_mc[1:] = payload.mass_kg, payload.cg_sensor_m
            self.tare_row = payload.wrench_rows(imp._R_tare_true)[0]
        self.ft_matrix = np.ascontiguousarray(imp.ft.matrix)
        self.ft_rate = np.ascontiguousarray(imp.ft.rate_per_s)
        self.carries_a = np.array([r.station.carries == "a" for r in imp.robots])
        self.stop_nm = o._loads.stop_fraction * o._loads.ratings_nm
        self._limits: tuple[object, Vector] | None = None

    def limits(self, o: EmulatedTransfer) -> Vector:
        """The SSLC's wrench limits as the kernel tests them (kept while the limits object stays)."""
        lim = o.sslc.limits
        if self._limits is None or self._limits[0] is not lim:
            axis_f = lim.max_force_axis_n if lim.max_force_axis_n is not None else (np.inf,) * 3
            axis_m = lim.max_torque_axis_nm if lim.max_torque_axis_nm is not None else (np.inf,) * 3
            self._limits = (lim, np.array([o._clear_force2, o._clear_torque2, *axis_f, *axis_m], dtype=float))
        return self._limits[1]


def applies(o: EmulatedTransfer) -> bool:
    """Whether the kernel covers this lab: its robots have the same number of joints (stacked arrays)."""
    return len({r.station.model.n_joints for r in o._imp.robots}) <= 1


def sensed_motion(o: EmulatedTransfer, wrench_b: Vector, poses_b: PoseBatch, first_cycle: int) -> SensedMotion:
    """The stream, the SSLC's suspects and the joint loads of the contact wrenches ``wrench_b`` (m, 6)."""
    consts = o._tail_constants
    if consts is None:
        consts = o._tail_constants = TailConstants(o)
    imp = o._imp
    m, per_row = wrench_b.shape[0], o._samples_per_cycle
    noise, stream = o.sensor.stream_inputs(m * per_row)
    robots = imp.robots
    n_joints = robots[0].station.model.n_joints if robots else 0
    R_tcp = np.array([r.R_base_tcp for r in robots]).reshape(-1, 3, 3)
    jacobian = np.array([r.jacobian for r in robots]).reshape(-1, 6, n_joints)
    gravity = np.array([r.gravity_nm for r in robots]).reshape(-1, n_joints)
    weight = np.array([weight_at_tcp(r)[0] if r.payload_tcp is not None else np.zeros(6) for r in robots])
    R_b_rows = (np.ascontiguousarray(poses_b.rotation, dtype=float) if consts.payload_on and o._imp_sensor
                else np.zeros((0, 3, 3)))
    samples, n_saturated, last, tau, suspect, over_row, over_col = sensor_and_loads(
        np.ascontiguousarray(wrench_b, dtype=float), consts.sensor_rt, o._imp_sensor, consts.payload_on, R_b_rows,
        consts.R_b_sensor, consts.payload_mc, consts.tare_row, consts.ft_matrix, consts.ft_rate, o._t0_lab,
        first_cycle, o.cfg.cycle_s, per_row, noise, stream, consts.carries_a, R_tcp, jacobian, gravity,
        weight.reshape(-1, 6), _rt(o._rel_target), consts.stop_nm, consts.limits(o))
    o.sensor.count_samples(samples.shape[0], n_saturated, last)
    return SensedMotion(samples, tau, suspect, None if over_row < 0 else (int(over_row), int(over_col)))
