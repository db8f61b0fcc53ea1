"""The transfer system's configuration tables as frozen dataclasses: one declaration per key (SI units).

``[transfer.controller]`` (:class:`ControllerSettings`), ``[transfer.sslc]`` (:class:`SslcLimits`),
``[transfer.sensor]`` (:class:`FtSensorParams`), ``[transfer.errors]`` (:class:`ErrorBudget`),
``[transfer.realtime]`` (:class:`RealtimeSettings`) and ``[transfer.lab]`` (:class:`LabOptions`); the
specimens' ``params`` are in :mod:`.specimen_tables`.  The transfer system uses these objects as they are
(re-exported where it always had them: ``transfer.sslc.SslcLimits``, ``transfer.sensor.FtSensorParams``,
``transfer.imperfections.ErrorBudget``, ``lab.client.LabOptions``); the controller's runtime
configuration (``transfer.controller.ControllerConfig``) adds the robots' joints and takes its defaults
from :data:`CONTROLLER_DEFAULTS`.  The sources of the numbers are in the docstrings of the modules that
model them (transfer/controller, transfer/sensor.py, transfer/imperfections).
"""

from __future__ import annotations

import ipaddress
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from rpsdt_cosim.scenario.settings import SettingError, check_bounds, setting
from rpsdt_cosim.spatial import Pose

Vec3 = tuple[float, float, float]
_COUNTS = 2**16  # the F/T sensor's 16-bit converter


def dead_time_problem(cycle_s: float, dead_time_s: float) -> str:
    """Why a dead time is not a whole number of controller cycles, or ""."""
    ratio = dead_time_s / cycle_s if cycle_s > 0.0 else math.nan
    if dead_time_s >= 0.0 and abs(ratio - round(ratio)) < 1e-9:
        return ""
    return (f"the dead time ({dead_time_s:g} s) must be a whole number of controller cycles ({cycle_s:g} s): "
            f"{ratio:.4g} cycles")


@dataclass(frozen=True)
class ControllerSettings:
    """``[transfer.controller]``: the RSI controller and the lab PC's compensation loop (paper, Sec. II)."""

    cycle_s: float = setting(0.012, "s", positive=True, doc="RSI cycle (paper: 12 ms)")
    dead_time_s: float = setting(0.120, "s", min=0.0,
                                 doc="command to execution delay, a whole number of cycles (paper: 120 ms)")
    tracking_time_constant_s: float = setting(0.024, "s", min=0.0,
                                              doc="first-order lag of the inner velocity loop; 0: ideal tracking")
    velocity_gain_error: tuple[float, ...] | None = setting(
        None, "1", kind="floats", doc="relative error of the executed velocity, one per joint of all robots "
                                      "(default: the KR 5's six values, repeated per robot)")
    command_quantum_rad_s: float = setting(1e-5, "rad/s", min=0.0,
                                           doc="resolution of the velocity command; 0: no quantisation")
    settle_gain_k: float = setting(1.0, "1", min=0.0, doc="the paper's K while settling; 0: no compensation")
    compensation_time_constant_s: float = setting(0.40, "s", positive=True,
                                                  doc="tau_c of the compensation loop, command K error / tau_c")
    stop_time_constant_s: float = setting(0.05, "s", positive=True, doc="velocity decay after a safe stop")
    plan_start_tolerance_rad: float = setting(1e-3, "rad", positive=True,
                                              doc="largest gap between a plan's start and the joints at rest")
    encoder_resolution_rad: float | None = setting(
        None, "rad", kind="float", min=0.0,
        doc="one encoder count at the joint (default: the error budget's encoder source when on, else 0)")

    REFUSED: ClassVar[dict[str, str]] = {
        "v_max_rad_s": "comes from the robot models; it cannot be set here."}

    def __post_init__(self) -> None:
        check_bounds(self, "controller")
        problem = dead_time_problem(self.cycle_s, self.dead_time_s)
        if problem:
            raise SettingError("dead_time_s", problem + ".")


#: The controller's defaults (the paper's 12 ms cycle and 120 ms dead time): the one source of them.
CONTROLLER_DEFAULTS = ControllerSettings()


@dataclass(frozen=True)
class SslcLimits:
    """``[transfer.sslc]``: safety limits, wrench in the sensor frame, TCP workspace box in the lab frame.

    The force and torque defaults are the F/T sensor's range; the box is 2 m around the bases.  The
    joint-torque fractions supervise each joint's rating (:mod:`rpsdt_cosim.transfer.imperfections.robots`).
    """

    max_force_n: float = setting(1500.0, "N", positive=True, doc="largest force magnitude")
    max_torque_nm: float = setting(25.0, "N m", positive=True, doc="largest torque magnitude")
    workspace_min_lab_m: Vec3 = setting((-1.0, -1.0, -0.5), "m", length=3, doc="lower corner of the TCP box")
    workspace_max_lab_m: Vec3 = setting((1.0, 1.0, 1.5), "m", length=3, doc="upper corner of the TCP box")
    max_force_axis_n: Vec3 | None = setting(None, "N", kind="floats", length=3, positive=True,
                                            doc="largest absolute force per sensor axis (default: none)")
    max_torque_axis_nm: Vec3 | None = setting(None, "N m", kind="floats", length=3, positive=True,
                                              doc="largest absolute torque per sensor axis (default: none)")
    joint_torque_warn_fraction: float = setting(0.8, "1", positive=True, max=1.0,
                                                doc="warn above this fraction of a joint's torque rating")
    joint_torque_stop_fraction: float = setting(0.9, "1", positive=True, max=1.0,
                                                doc="safe stop above this fraction of a joint's torque rating")

    def __post_init__(self) -> None:
        check_bounds(self, "SSLC limit")
        if not self.joint_torque_warn_fraction <= self.joint_torque_stop_fraction:
            raise SettingError("joint_torque_warn_fraction", f"{self.joint_torque_warn_fraction} is above "
                               f"joint_torque_stop_fraction {self.joint_torque_stop_fraction}: warn <= stop.")
        lo, hi = self.workspace_min_lab_m, self.workspace_max_lab_m
        if any(a >= b for a, b in zip(lo, hi, strict=True)):
            raise SettingError("workspace_min_lab_m", f"SSLC workspace box needs min < max, got {lo} .. {hi}.")


@dataclass(frozen=True)
class FtSensorParams:
    """``[transfer.sensor]``: the F/T sensor (iCub IIT FT sensor, see :mod:`rpsdt_cosim.transfer.sensor`)."""

    sample_rate_hz: float = setting(1000.0, "Hz", positive=True, doc="samples per second of the stream")
    force_range_n: float = setting(1500.0, "N", positive=True, doc="full scale (+-) per force channel")
    torque_range_nm: float = setting(25.0, "N m", positive=True, doc="full scale (+-) per torque channel")
    force_resolution_n: float = setting(2.0 * 1500.0 / _COUNTS, "N", positive=True,
                                        doc="one count of the converter")
    torque_resolution_nm: float = setting(2.0 * 25.0 / _COUNTS, "N m", positive=True,
                                          doc="one count of the converter")
    force_noise_std_n: float = setting(0.2, "N", min=0.0, doc="white noise per channel, standard deviation")
    torque_noise_std_nm: float = setting(0.005, "N m", min=0.0, doc="white noise per channel, standard deviation")
    bias_force_n: Vec3 = setting((1.8, -0.9, 3.2), "N", length=3, doc="constant offsets before taring")
    bias_torque_nm: Vec3 = setting((0.021, 0.013, -0.008), "N m", length=3, doc="constant offsets before taring")
    pose_flange_sensor: Pose = setting(default_factory=lambda: Pose(np.array([0.0, 0.0, 0.030])), unit="m",
                                       doc="sensor frame in the flange frame (30 mm out along z)")
    window_samples: int = setting(100, "samples", min=1, doc="samples averaged by a measurement and a tare")

    def __post_init__(self) -> None:
        check_bounds(self, "sensor parameter")

    @property
    def sample_period_s(self) -> float:
        return 1.0 / self.sample_rate_hz


@dataclass(frozen=True)
class ErrorBudget:
    """``[transfer.errors]``: switches and magnitudes of the lab's error sources (docs/lab_errors.md).

    ``enabled = false`` is the ideal robot: the specimens go exactly where the nominal kinematics of the
    motor positions put them, the sensor sees only the contact.  Each source has its own switch so its
    share can be measured alone.
    """

    enabled: bool = setting(True, doc="false: the ideal robot (every source off, whatever the others say)")
    seed: int = setting(15, min=0, doc="seed of the random parts (calibration, frames, cross-talk, drift, payload)")
    compliance: bool = setting(True, doc="joint stiffness under the load")
    backlash: bool = setting(True, doc="gear backlash")
    encoder: bool = setting(True, doc="encoder quantisation")
    calibration: bool = setting(True, doc="joint placement errors")
    frames: bool = setting(True, doc="base and tool frame errors")
    ft_crosstalk: bool = setting(True, doc="sensor off-diagonal calibration error")
    ft_drift: bool = setting(True, doc="drift of the tared zero")
    payload: bool = setting(True, doc="error of the lab's payload estimate")
    stiffness_scale: float = setting(1.0, "1", positive=True, doc="multiplies every joint stiffness (2: stiffer)")
    backlash_scale: float = setting(1.0, "1", min=0.0, doc="multiplies every backlash width")
    calibration_pos_m: float = setting(50e-6, "m", min=0.0, doc="joint placement error per axis, std")
    calibration_rot_rad: float = setting(0.1e-3, "rad", min=0.0, doc="joint placement error per axis, std")
    frame_pos_m: float = setting(0.2e-3, "m", min=0.0, doc="base and tool frame error per axis, std")
    frame_rot_rad: float = setting(0.1e-3, "rad", min=0.0, doc="base and tool frame error per axis, std")
    ft_crosstalk_std: float = setting(0.005, "1", min=0.0, doc="sensor off-diagonal error (relative), std")
    ft_drift_force_n_per_h: float = setting(0.5, "N/h", min=0.0, doc="drift rate of the tared force zero")
    ft_drift_torque_nm_per_h: float = setting(0.005, "N m/h", min=0.0, doc="drift rate of the tared torque zero")
    payload_mass_error: float = setting(0.03, "1", min=0.0, doc="payload mass estimate error (relative), std")
    payload_cg_error_m: float = setting(0.002, "m", min=0.0, doc="payload CG estimate error per axis, std")

    def __post_init__(self) -> None:
        check_bounds(self, "error budget")

    def on(self, source: str) -> bool:
        """Whether ``source`` (a switch's name) is active."""
        return self.enabled and bool(getattr(self, source))

    @property
    def any_on(self) -> bool:
        return self.enabled and any(getattr(self, s) for s in SOURCES)


#: The switches, in the order of the contribution table.
SOURCES = ("compliance", "backlash", "encoder", "calibration", "frames", "ft_crosstalk", "ft_drift", "payload")

IDEAL = ErrorBudget(enabled=False)


@dataclass(frozen=True)
class RealtimeSettings:
    """``[transfer.realtime]``: the real-time hybrid test (``transfer.method = "realtime"``, docs/realtime.md)."""

    compensation: str = setting("none", choices=("none", "polynomial"),
                                doc="delay compensation of the demand (polynomial: Horiuchi extrapolation)")
    order: int = setting(3, min=0, max=5, doc="order of the extrapolating polynomial")
    horizon_s: float = setting(0.0, "s", min=0.0, doc="how far ahead to predict (0: the lab's nominal delay)")
    substeps: int = setting(1, min=1, doc="FMU communication steps per cycle")
    cycle_s: float = setting(0.012, "s", positive=True,
                             doc="cycle of the ideal transfer (the emulated one runs its controller's)")
    delay_cycles: int = setting(0, "cycles", min=0, doc="ideal transfer: transport delay")

    def __post_init__(self) -> None:
        check_bounds(self, "real-time")


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and every loopback address (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class LabAddresses:
    """Where the lab processes listen (all on ``host``; 0 = any free port)."""

    host: str = setting("127.0.0.1", doc="the host every lab process listens on")
    supervisor_port: int = setting(0, min=0, max=65535, doc="supervisor's TCP port (0: any free one)")
    rsi_port: int = setting(0, min=0, max=65535, doc="supervisor's RSI UDP port (0: any free one)")
    sensor_port: int = setting(0, min=0, max=65535, doc="supervisor's F/T UDP port (0: any free one)")
    robot_port: int = setting(0, min=0, max=65535, doc="robot emulator's TCP port (0: any free one)")
    egm_port: int = setting(0, min=0, max=65535, doc="supervisor's ABB EGM UDP port (0: any free one)")


@dataclass(frozen=True)
class LabOptions(LabAddresses):
    """``[transfer.lab]``: lab mode's addresses, clock, watchdog and link timeouts (lab/client.py)."""

    autostart: bool = setting(True, doc="start the lab processes here (false: a 'lab up' session or a real cell)")
    robot_emulator: bool = setting(True, doc="false: a real controller sends the RSI datagrams")
    clock: str = setting("stepped", choices=("stepped", "paced"), doc="stepped: as fast as it goes; paced: wall time")
    time_scale: float = setting(1.0, "1", positive=True, doc="paced clock: wall seconds per lab second")
    watchdog_late_cycles: int = setting(5, "cycles", min=1, doc="late RSI replies in a row that stop the robot")
    reply_timeout_s: float = setting(0.0, "s", min=0.0,
                                     doc="RSI reply wait (0: one cycle when paced, 1 s when stepped)")
    silence_s: float = setting(0.0, "s", min=0.0, doc="link silence before a fault (0: 0.5 s paced, 5 replies stepped)")
    reconnect_timeout_s: float = setting(3.0, "s", min=0.0, doc="how long the master tries to reconnect")
    step_timeout_s: float = setting(300.0, "s", positive=True, doc="longest wait for one pseudostep's result")
    session: str = setting(".rpsdt-lab.json", doc="autostart = false: the 'lab up' session file (secret, ports)")
    allow_remote: bool = setting(False, doc="listen on a host that is not loopback")
    robot_rsi_addr: str = setting("", doc="robot_emulator = false: 'host:port' the RSI datagrams come from")
    robot_egm_addr: str = setting("", doc="robot_emulator = false: 'host:port' the ABB's EGM datagrams come from")
    sensor_addr: str = setting("", doc="robot_emulator = false: 'host:port' the F/T datagrams come from")

    def __post_init__(self) -> None:
        check_bounds(self, "lab")
        if not (is_loopback(self.host) or self.allow_remote):
            raise SettingError("host", f"{self.host!r} is not a loopback address: the lab's ports would be reachable "
                               "from the network. Set allow_remote = true if that is meant (the links are "
                               "authenticated with the session's secret either way).")
        for key in ("robot_rsi_addr", "robot_egm_addr", "sensor_addr"):
            host, sep, port = getattr(self, key).rpartition(":")
            if getattr(self, key) and not (sep and host and port.isdigit() and 0 < int(port) < 65536):
                raise SettingError(key, f"expected 'host:port', got {getattr(self, key)!r}.")

    @property
    def addresses(self) -> LabAddresses:
        return LabAddresses(self.host, self.supervisor_port, self.rsi_port, self.sensor_port, self.robot_port,
                            self.egm_port)

    @staticmethod
    def from_scenario(sc: Any) -> LabOptions:
        """The ``[transfer.lab]`` of a :class:`rpsdt_cosim.scenario.Scenario`, checked at load like every table
        (``Any``: the scenario model imports this module)."""
        lab = sc.transfer.lab
        assert isinstance(lab, LabOptions)
        return lab
