"""One motion channel per robot: KUKA RSI for the KR 5, ABB EGM for the IRB 120, on the lab's one clock.

Each robot of the scenario talks over the protocol of its maker (:func:`layout`): a KUKA model over RSI
(:mod:`rsi`, XML), an ABB model over EGM (:mod:`egm`, protobuf), each on its own UDP socket pair, port and
keys.  Both controllers are emulated on one cycle (the in-process emulation moves them in lockstep), so
every cycle the robot emulator sends one datagram per channel and the supervisor answers once it has all
of that cycle's datagrams (:class:`CycleAssembler`).  A :class:`Codec` turns the joints and the command
into each protocol's datagrams and back, with the same arithmetic on both ends so that RSI's results
stay those of the single-channel lab to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab import egm, rsi
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer

PROTOCOLS = ("rsi", "egm")
#: The parse errors of every channel: counted and dropped, never fatal.
ParseErrors = (rsi.RsiParseError, egm.EgmParseError)


@dataclass(frozen=True)
class ChannelSpec:
    """A robot's channel: its protocol, the robot (station) name and its joints in the stacked vector."""

    protocol: str
    robot: str
    joints: slice


def protocol_of(model_name: str) -> str:
    """EGM for an ABB model (``abb_...``), RSI for every other (the KUKA)."""
    return "egm" if model_name.lower().startswith("abb") else "rsi"


def layout(parts: EmulatedTransfer) -> list[ChannelSpec]:
    """The channels of the scenario's robots, in their order; one robot per protocol."""
    specs = [ChannelSpec(protocol_of(r.model.name), r.name, r.joints) for r in parts.robots]
    seen = [s.protocol for s in specs]
    for p in PROTOCOLS:
        if seen.count(p) > 1:
            raise TransferError(f"lab mode has one {p.upper()} channel, but robots "
                                f"{[s.robot for s in specs if s.protocol == p]} would all need it: at most one "
                                "KUKA (RSI) and one ABB (EGM) robot")
    return specs


@dataclass(frozen=True)
class Feedback:
    """A robot datagram, decoded: the cycle's time stamp (ms), the channel's joints (deg), its late count."""

    ipoc: int
    axes_deg: tuple[float, ...]
    late: int


@dataclass(frozen=True)
class Answer:
    """A PC datagram, decoded: the time stamp answered, the velocity command (rad/s), the two flags."""

    ipoc: int
    v_rad_s: tuple[float, ...]
    stop: bool
    hold: bool


class Codec(Protocol):
    def feedback(self, ipoc: int, q_deg: tuple[float, ...], tcp: Pose, late: int) -> bytes: ...

    def read_feedback(self, data: bytes, n: int) -> Feedback: ...

    def answer(self, ipoc: int, q_deg: tuple[float, ...], v_rad_s: tuple[float, ...], h: float, stop: bool,
               hold: bool) -> bytes: ...

    def read_answer(self, data: bytes, n: int, h: float) -> Answer: ...


class RsiCodec:
    """KUKA RSI: axis corrections in degrees per cycle (``AK``), the IPOC echoed."""

    def feedback(self, ipoc: int, q_deg: tuple[float, ...], tcp: Pose, late: int) -> bytes:
        return rsi.RobotDatagram(ipoc, q_deg, rsi.pose_to_kuka(tcp), late).encode()

    def read_feedback(self, data: bytes, n: int) -> Feedback:
        dg = rsi.parse_robot(data, n)
        return Feedback(dg.ipoc, dg.axes_deg, dg.delay)

    def answer(self, ipoc: int, q_deg: tuple[float, ...], v_rad_s: tuple[float, ...], h: float, stop: bool,
               hold: bool) -> bytes:
        return rsi.SensorReply(ipoc, tuple(math.degrees(u * h) for u in v_rad_s), stop, hold).encode()

    def read_answer(self, data: bytes, n: int, h: float) -> Answer:
        r = rsi.parse_reply(data, n)
        return Answer(r.ipoc, tuple(math.radians(c) / h for c in r.corrections_deg), r.stop, r.hold)


class EgmCodec:
    """ABB EGM joint guidance: planned joints and the speed reference; ``tm`` is the cycle's IPOC."""

    def __init__(self) -> None:
        self.seqno = 0

    def feedback(self, ipoc: int, q_deg: tuple[float, ...], tcp: Pose, late: int) -> bytes:
        self.seqno += 1
        pos, quat = egm.pose_to_egm(tcp)
        return egm.EgmFeedback(self.seqno, ipoc, q_deg, pos, quat, late).encode()

    def read_feedback(self, data: bytes, n: int) -> Feedback:
        fb = egm.parse_robot(data, n)
        return Feedback(fb.tm, fb.joints_deg, fb.late)

    def answer(self, ipoc: int, q_deg: tuple[float, ...], v_rad_s: tuple[float, ...], h: float, stop: bool,
               hold: bool) -> bytes:
        self.seqno += 1
        planned = tuple(q + math.degrees(u * h) for q, u in zip(q_deg, v_rad_s, strict=True))
        return egm.EgmCommand(self.seqno, ipoc, planned, tuple(math.degrees(u) for u in v_rad_s), stop, hold).encode()

    def read_answer(self, data: bytes, n: int, h: float) -> Answer:
        c = egm.parse_sensor(data, n)
        return Answer(c.answers_tm, tuple(math.radians(s) for s in c.speed_deg_s), c.stop, c.hold)


def codec(protocol: str) -> Codec:
    return EgmCodec() if protocol == "egm" else RsiCodec()


@dataclass(frozen=True)
class CycleFrame:
    """One controller cycle as the supervisor sees it: every channel's joints stacked (deg)."""

    ipoc: int
    axes_deg: tuple[float, ...]
    delay: int


class CycleAssembler:
    """Collects one cycle's datagrams from every channel; the frame is complete when all are in.

    Only one cycle is assembled at a time: a datagram of another cycle starts it afresh (the partial
    one is dropped and counted in ``dropped``), so a lost or reordered datagram never mixes two cycles'
    joints.  Cycles are matched by equality, not order, because a restored controller counts again
    from an earlier cycle.
    """

    def __init__(self, specs: list[ChannelSpec], n_joints: int) -> None:
        self.specs, self.n = specs, n_joints
        self.ipoc = -1
        self.got: dict[str, Feedback] = {}
        self.dropped = 0

    def add(self, protocol: str, fb: Feedback) -> CycleFrame | None:
        if fb.ipoc != self.ipoc:
            self.dropped += bool(self.got)
            self.ipoc, self.got = fb.ipoc, {}
        self.got[protocol] = fb
        if len(self.got) < len(self.specs):
            return None
        axes = [0.0] * self.n
        for s in self.specs:
            axes[s.joints] = self.got[s.protocol].axes_deg
        delay = max(f.late for f in self.got.values())
        self.ipoc, self.got = -1, {}
        return CycleFrame(fb.ipoc, tuple(axes), delay)
