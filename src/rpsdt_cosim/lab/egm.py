"""ABB EGM datagrams as the IRB 120's controller exchanges them, and a hardened parser for them.

Robot -> PC, once per EGM cycle: an ``EgmRobot`` (``egm.proto``) with the header (``seqno``, ``tm`` in
ms, ``mtype = MSGTYPE_DATA``), the feedback joints (deg) and TCP pose (mm, unit quaternion), the motor,
MCI and RAPID execution states and this project's extension (the late-reply count).  PC -> robot: an
``EgmSensor`` (``MSGTYPE_CORRECTION``) with the planned joints (deg: where the command takes the axes in
this cycle) and the joint speed reference (deg/s), plus the extension: the ``tm`` of the ``EgmRobot``
it answers (EGM has no echo of its own; the stepped clock needs one, as RSI's IPOC is echoed) and the
``stop`` and ``hold`` flags (see ``rsi.py`` for what they mean).

The emulated IRB 120 runs EGM joint guidance at the lab's 12 ms cycle (``\\SampleRate:=12``, a multiple
of EGM's 4 ms) in lockstep with the KUKA's RSI, as the in-process emulation moves both robots on one
clock, and executes the speed reference (``\\PosCorrGain:=0``: speed only), so it runs the very velocity
command the supervisor computed, as the KUKA runs RSI's correction.

Parsing is hardened like RSI's: at most ``MAX_DATAGRAM_BYTES``; anything that does not decode as the
message (including a missing required field), a wrong message type, a missing header or time stamp, the
wrong number of joints, or a number that is not finite or beyond ``MAX_ABS_VALUE`` is an
``EgmParseError``, which the loops count and drop.  Fields this schema does not know are skipped, as
protobuf does, so a real controller's fuller messages still parse.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab.protoschema import load_messages
from rpsdt_cosim.spatial import Pose

MAX_DATAGRAM_BYTES = 4096
#: Any joint (deg), speed (deg/s) or position (mm) past this is refused as garbage, not executed.
MAX_ABS_VALUE = 1e6
_U32 = (1 << 32) - 1

_M = load_messages(Path(__file__).with_name("egm.proto"))
EgmRobotMessage: Any = _M["EgmRobot"]
EgmSensorMessage: Any = _M["EgmSensor"]
MSGTYPE_DATA, MSGTYPE_CORRECTION = 2, 3
MOTORS_ON, MOTORS_OFF = 1, 2
MCI_STOPPED, MCI_RUNNING = 2, 3
RAPID_RUNNING = 2


class EgmParseError(TransferError):
    """A datagram that is not a well-formed, sane EGM message (counted and dropped, never fatal)."""


@dataclass(frozen=True)
class EgmFeedback:
    """What the robot sends each cycle: its counter and time stamp, joints (deg), TCP pose (mm, quaternion)."""

    seqno: int
    tm: int
    joints_deg: tuple[float, ...]
    pos_mm: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    late: int = 0
    running: bool = True

    def encode(self) -> bytes:
        m = EgmRobotMessage()
        m.header.seqno, m.header.tm, m.header.mtype = self.seqno & _U32, self.tm & _U32, MSGTYPE_DATA
        m.feedBack.joints.joints.extend(self.joints_deg)
        p, q = m.feedBack.cartesian.pos, m.feedBack.cartesian.orient
        p.x, p.y, p.z = self.pos_mm
        q.u0, q.u1, q.u2, q.u3 = self.quat
        m.motorState.state = MOTORS_ON if self.running else MOTORS_OFF
        m.mciState.state = MCI_RUNNING if self.running else MCI_STOPPED
        m.rapidExecState.state = RAPID_RUNNING
        m.rpsdt.late = self.late
        data: bytes = m.SerializeToString()
        return data


@dataclass(frozen=True)
class EgmCommand:
    """What the PC answers: planned joints (deg), speed reference (deg/s), the ``tm`` answered, the flags."""

    seqno: int
    answers_tm: int
    planned_deg: tuple[float, ...]
    speed_deg_s: tuple[float, ...]
    stop: bool = False
    hold: bool = False

    def encode(self) -> bytes:
        m = EgmSensorMessage()
        m.header.seqno, m.header.tm, m.header.mtype = self.seqno & _U32, self.answers_tm & _U32, MSGTYPE_CORRECTION
        m.planned.joints.joints.extend(self.planned_deg)
        m.speedRef.joints.joints.extend(self.speed_deg_s)
        m.rpsdt.answers_tm = self.answers_tm & _U32
        m.rpsdt.stop, m.rpsdt.hold = self.stop, self.hold
        data: bytes = m.SerializeToString()
        return data


def _decode(data: bytes, cls: Any, what: str, mtype: int) -> Any:
    if len(data) > MAX_DATAGRAM_BYTES:
        raise EgmParseError(f"datagram of {len(data)} bytes is over the {MAX_DATAGRAM_BYTES}-byte limit")
    msg = cls()
    try:
        msg.ParseFromString(data)
    except Exception as exc:  # DecodeError, or anything the runtime raises on bytes it cannot read
        raise EgmParseError(f"datagram is not an {what} message: {type(exc).__name__}") from None
    if not msg.IsInitialized():  # the runtime may parse a message that lacks a required field
        raise EgmParseError(f"datagram is not an {what} message: required fields missing")
    if not msg.HasField("header") or not msg.header.HasField("tm"):
        raise EgmParseError(f"{what} without a header time stamp")
    if msg.header.mtype != mtype:
        raise EgmParseError(f"{what} of message type {msg.header.mtype}, expected {mtype}")
    return msg


def _values(values: Sequence[float], what: str, n: int | None) -> tuple[float, ...]:
    if n is not None and len(values) != n:
        raise EgmParseError(f"{what}: {len(values)} values, expected {n}")
    out = tuple(float(v) for v in values)
    if not all(math.isfinite(v) and abs(v) <= MAX_ABS_VALUE for v in out):
        raise EgmParseError(f"{what} must be finite and within {MAX_ABS_VALUE:g}")
    return out


def parse_robot(data: bytes, n_joints: int) -> EgmFeedback:
    """Parse an ``EgmRobot`` with ``n_joints`` feedback joints; raises ``EgmParseError``."""
    m = _decode(data, EgmRobotMessage, "EgmRobot", MSGTYPE_DATA)
    fb = m.feedBack
    joints = _values(fb.joints.joints, "feedBack joints", n_joints)
    pos = _values((fb.cartesian.pos.x, fb.cartesian.pos.y, fb.cartesian.pos.z), "feedBack position", 3)
    c = fb.cartesian.orient
    quat = _values((c.u0, c.u1, c.u2, c.u3), "feedBack orientation", 4)
    running = m.motorState.state != MOTORS_OFF and m.mciState.state != MCI_STOPPED
    return EgmFeedback(int(m.header.seqno), int(m.header.tm), joints, (pos[0], pos[1], pos[2]),
                       (quat[0], quat[1], quat[2], quat[3]), int(m.rpsdt.late), running)


def parse_sensor(data: bytes, n_joints: int) -> EgmCommand:
    """Parse an ``EgmSensor`` with ``n_joints`` planned joints and speeds; raises ``EgmParseError``."""
    m = _decode(data, EgmSensorMessage, "EgmSensor", MSGTYPE_CORRECTION)
    if not m.rpsdt.HasField("answers_tm"):
        raise EgmParseError("EgmSensor does not say which EgmRobot it answers (extension field answers_tm)")
    return EgmCommand(int(m.header.seqno), int(m.rpsdt.answers_tm),
                      _values(m.planned.joints.joints, "planned joints", n_joints),
                      _values(m.speedRef.joints.joints, "speedRef joints", n_joints),
                      bool(m.rpsdt.stop), bool(m.rpsdt.hold))


def pose_to_egm(pose: Pose) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """A pose as EGM's position (mm) and quaternion (u0 = scalar)."""
    x, y, z = (float(v) * 1e3 for v in pose.position_m)
    w, qx, qy, qz = (float(v) for v in pose.quat_wxyz)
    return (x, y, z), (w, qx, qy, qz)


def egm_to_pose(pos_mm: Sequence[float], quat: Sequence[float]) -> Pose:
    """Inverse of :func:`pose_to_egm`."""
    return Pose([v * 1e-3 for v in pos_mm], list(quat))
