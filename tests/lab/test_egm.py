"""ABB EGM for the IRB 120: the schema and its hardened parser, the emulator's EGM channel against a test
socket playing the PC, and the two-robot lab (KUKA on RSI, ABB on EGM) against the in-process emulation,
also with an on-path attacker injecting forged, altered and replayed EGM datagrams."""

from __future__ import annotations

import math
import select
import socket
import threading
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import AAR_SCENARIO, MakeLab, emulated
from rpsdt_cosim.lab import egm
from rpsdt_cosim.lab.client import LabTransfer
from rpsdt_cosim.lab.egm import EgmCommand, EgmFeedback, EgmParseError, parse_robot, parse_sensor
from rpsdt_cosim.lab.protoschema import ProtoSchemaError, load_messages
from rpsdt_cosim.lab.robot_server import RsiLoop, start_loop
from rpsdt_cosim.lab.rsi import SensorReply
from rpsdt_cosim.lab.rsi import parse_robot as parse_rsi
from rpsdt_cosim.lab.wire import daq_to_dict
from rpsdt_cosim.spatial import Pose, quat_from_axis_angle
from rpsdt_cosim.transfer.controller import RsiControllerEmulator
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.protocol import DaqReading, TrialDemand

HOST = "127.0.0.1"
#: Relative poses (sim, m) from the AAR's start: two free moves of both robots, then a 2 mm contact.
OFFSETS = ([0.0, 0.0, 0.05], [0.05, 0.0, 0.05], [0.0, -0.05, 0.1])


# -- the schema ------------------------------------------------------------------------------------------
def test_egm_proto_has_egms_field_numbers() -> None:
    """The numbers on the wire are EGM's (ABB's application manual), so a real IRB 120 reads ours."""
    robot, sensor = egm.EgmRobotMessage.DESCRIPTOR, egm.EgmSensorMessage.DESCRIPTOR
    assert {f.name: f.number for f in robot.fields} == {
        "header": 1, "feedBack": 2, "planned": 3, "motorState": 4, "mciState": 5, "mciConvergenceMet": 6,
        "rapidExecState": 8, "rpsdt": 100}
    assert {f.name: f.number for f in sensor.fields} == {"header": 1, "planned": 2, "speedRef": 3, "rpsdt": 100}
    header = robot.fields_by_name["header"].message_type
    assert {f.name: f.number for f in header.fields} == {"seqno": 1, "tm": 2, "mtype": 3}
    assert header.enum_types_by_name["MessageType"].values_by_name["MSGTYPE_CORRECTION"].number == 3
    # Repeated doubles unpacked, as EGM sends them: tag 0x09 (field 1, 64-bit) before each value.
    joints = load_messages(Path(egm.__file__).with_name("egm.proto"))["EgmJoints"](joints=[1.0, 2.0])
    assert joints.SerializeToString() == bytes.fromhex("09" "000000000000f03f" "09" "0000000000000040")


def test_a_proto_outside_the_subset_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.proto"
    bad.write_text('syntax = "proto2"; message A { oneof x { double y = 1; } }')
    with pytest.raises(ProtoSchemaError, match="'oneof' in message A"):
        load_messages(bad)
    bad.write_text('syntax = "proto3"; message A { }')
    with pytest.raises(ProtoSchemaError, match="only proto2"):
        load_messages(bad)
    bad.write_text('syntax = "proto2"; message A { optional B b = 1; }')
    with pytest.raises(ProtoSchemaError, match="type 'B'"):
        load_messages(bad)


def test_egm_datagrams_round_trip_exactly() -> None:
    pose = Pose(np.array([0.3, -0.1, 0.2]), quat_from_axis_angle([1.0, 2.0, 0.5], 0.7))
    pos, quat = egm.pose_to_egm(pose)
    fb = EgmFeedback(7, 123456, (1.0 / 3.0, -25.8923, 136.1849, 1e-17, -20.2926, 359.0), pos, quat, late=2)
    assert parse_robot(fb.encode(), 6) == fb
    d_m, d_rad = egm.egm_to_pose(pos, quat).distance_to(pose)
    assert d_m < 1e-15 and d_rad < 1e-12
    cmd = EgmCommand(9, 123456, tuple(math.pi * k for k in range(6)), (0.5,) * 6, stop=True)
    assert parse_sensor(cmd.encode(), 6) == cmd


def _robot_msg(**edit: Any) -> bytes:
    m = egm.EgmRobotMessage()
    m.ParseFromString(EgmFeedback(1, 12, (0.0,) * 6, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0)).encode())
    for path, value in edit.items():
        obj = m
        *parents, leaf = path.split(".")
        for p in parents:
            obj = getattr(obj, p)
        if value is None:
            obj.ClearField(leaf)
        elif isinstance(value, list):
            del getattr(obj, leaf)[:]
            getattr(obj, leaf).extend(value)
        else:
            setattr(obj, leaf, value)
    data: bytes = m.SerializeToString()
    return data


#: Datagrams an EGM port must refuse: each with the reason the parser names.
MALFORMED_ROBOT: dict[str, tuple[bytes, str]] = {
    "random_bytes": (b"\xff\xfe\xfd\x00\x01" * 7, "not an EgmRobot"),
    "truncated": (_robot_msg()[:-3], "not an EgmRobot"),  # inside the last submessage
    "oversized": (b"\x00" * (egm.MAX_DATAGRAM_BYTES + 1), "limit"),
    "an_rsi_datagram": (b"<Rob><IPOC>1</IPOC></Rob>", "not an EgmRobot"),
    "no_header": (_robot_msg(header=None), "header"),
    "no_time_stamp": (_robot_msg(**{"header.tm": None}), "header"),
    "a_sensor_message": (EgmCommand(1, 12, (0.0,) * 6, (0.0,) * 6).encode(), "message type"),
    "five_joints": (_robot_msg(**{"feedBack.joints.joints": [0.0] * 5}), "expected 6"),
    "nan_joint": (_robot_msg(**{"feedBack.joints.joints": [0.0] * 5 + [math.nan]}), "finite"),
    "huge_joint": (_robot_msg(**{"feedBack.joints.joints": [0.0] * 5 + [1e300]}), "finite"),
    "inf_position": (_robot_msg(**{"feedBack.cartesian.pos.x": math.inf}), "finite"),
    "missing_required": (b"", "not an"),  # filled in below: EgmCartesian without its required z
}


def _missing_required() -> bytes:
    m = egm.EgmRobotMessage()
    m.header.tm, m.header.mtype = 12, egm.MSGTYPE_DATA
    m.feedBack.joints.joints.extend([0.0] * 6)
    m.feedBack.cartesian.pos.x = m.feedBack.cartesian.pos.y = 1.0
    data: bytes = m.SerializePartialToString()
    return data


MALFORMED_ROBOT["missing_required"] = (_missing_required(), "not an EgmRobot")


@pytest.mark.parametrize("name", sorted(MALFORMED_ROBOT))
def test_malformed_egm_robot_datagrams_are_an_egm_parse_error(name: str) -> None:
    data, why = MALFORMED_ROBOT[name]
    with pytest.raises(EgmParseError, match=why):
        parse_robot(data, 6)


def test_malformed_egm_sensor_datagrams_are_an_egm_parse_error() -> None:
    good = EgmCommand(1, 12, (0.0,) * 6, (0.0,) * 6)
    m = egm.EgmSensorMessage()
    m.ParseFromString(good.encode())
    m.rpsdt.ClearField("answers_tm")
    cases = [(m.SerializeToString(), "which EgmRobot"),
             (_robot_msg(), "message type"),
             (EgmCommand(1, 12, (0.0,) * 6, (0.0,) * 7).encode(), "speedRef joints: 7"),
             (EgmCommand(1, 12, (0.0,) * 6, (math.inf,) * 6).encode(), "finite")]
    for data, why in cases:
        with pytest.raises(EgmParseError, match=why):
            parse_sensor(data, 6)


# -- the emulator's EGM channel against a test socket -----------------------------------------------------
@pytest.fixture
def aar_robot() -> Iterator[tuple[RsiLoop, list[socket.socket]]]:
    """The AAR's two robots in the emulator, talking to test sockets (RSI, EGM, sensor) on loopback."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3)]
    for s in socks:
        s.bind((HOST, 0))
        s.settimeout(30.0)
    msg = {"scenario": str(AAR_SCENARIO), "overrides": [], "rsi_addr": list(socks[0].getsockname()),
           "egm_addr": list(socks[1].getsockname()), "sensor_addr": list(socks[2].getsockname()),
           "clock": "stepped", "reply_timeout_s": 60.0}  # never late here: no wall time in this test
    loop = start_loop(msg, HOST)
    yield loop, socks
    loop.close()
    for s in socks:
        s.close()


def test_egm_round_trip_on_loopback_moves_the_abb_as_commanded(aar_robot: tuple[RsiLoop, list[socket.socket]]) -> None:
    loop, (rsi_pc, egm_pc, _) = aar_robot
    assert loop.status()["channels"] == ["rsi", "egm"]
    cfg = loop.parts.cfg
    ref = RsiControllerEmulator(cfg, loop.parts.controller.q_rad)  # the same controller, stepped here
    q_start = np.array(ref.q_rad)
    speed = (1.0, -2.0, 0.5, 3.0, -1.5, 2.5)  # deg/s on the ABB's six axes
    abb = loop.parts.robots[1]
    for cycle in range(15):
        rsi_data, rsi_addr = rsi_pc.recvfrom(8192)
        egm_data, egm_addr = egm_pc.recvfrom(8192)
        dg, fb = parse_rsi(rsi_data, 6), parse_robot(egm_data, 6)
        assert dg.ipoc == fb.tm == 12 * cycle and fb.seqno == cycle + 1
        q_ref = ref.q_rad
        assert dg.axes_deg == tuple(math.degrees(v) for v in q_ref[:6])
        assert fb.joints_deg == tuple(math.degrees(v) for v in q_ref[6:])  # to the bit
        d_m, d_rad = egm.egm_to_pose(fb.pos_mm, fb.quat).distance_to(abb.model.fk(q_ref[6:]))
        assert d_m < 1e-12 and d_rad < 1e-9
        if cycle == 3:  # answers that are not this cycle's: counted stale, the cycle still waits for its own
            egm_pc.sendto(EgmCommand(0, fb.tm + 12, fb.joints_deg, speed).encode(), egm_addr)
            egm_pc.sendto(b"\x08\x01garbage", egm_addr)
        egm_pc.sendto(EgmCommand(cycle, fb.tm, fb.joints_deg, speed).encode(), egm_addr)
        rsi_pc.sendto(SensorReply(dg.ipoc, (0.0,) * 6).encode(), rsi_addr)
        ref.step([0.0] * 6 + [math.radians(s) for s in speed])
    status = loop.status()
    assert status["stale"] == 1 and status["malformed"] == 1 and status["late_total"] == 0
    # Past the 120 ms dead time (10 cycles) the ABB moves each axis the way it was told; the KUKA stays.
    q = np.array(ref.q_rad)
    assert np.array_equal(q[:6], q_start[:6])
    assert np.array_equal(np.sign(q[6:] - q_start[6:]), np.sign(speed))


# -- the two-robot lab --------------------------------------------------------------------------------------
def _aar_trials(transfer: EmulatedTransfer | LabTransfer) -> list[DaqReading]:
    out = []
    for i, off in enumerate(OFFSETS):
        transfer.set_trial(TrialDemand(i, 1e-3 * i, Pose(np.array(off))))
        out.append(transfer.get_daq())
    return out


def test_two_robot_lab_kuka_on_rsi_abb_on_egm_matches_in_process_emulation(make_lab: MakeLab) -> None:
    ref = _aar_trials(emulated(scenario=AAR_SCENARIO))
    lab = make_lab(scenario=AAR_SCENARIO)
    got = _aar_trials(lab)
    for a, b in zip(got, ref, strict=True):
        assert np.abs(a.wrench_sensor_lab.force_n - b.wrench_sensor_lab.force_n).max() < 0.1  # N, as the drop test
        assert abs(a.penetration_lab_m - b.penetration_lab_m) < 2e-6
        assert a.pose_achieved_a_b_sim.distance_to(b.pose_achieved_a_b_sim)[0] < 1e-7
        assert a.lab_time_s == pytest.approx(b.lab_time_s, abs=1e-9) and a.sslc_state == b.sslc_state
    assert ref[-1].penetration_lab_m > 1e-3  # the last trial is in contact
    st = lab.status()
    sup, robot = st["supervisor"], st["robot"]
    assert robot["channels"] == ["rsi", "egm"]
    assert sup["rsi_received"] == sup["egm_received"] == robot["cycles"] + 1 > 500
    assert sup["egm_forged"] == sup["egm_foreign"] == sup["egm_malformed"] == sup["cycles_dropped"] == 0


class EgmRelay(threading.Thread):
    """On the EGM path: forwards every datagram and injects forged, altered and replayed ones from the
    very addresses each side is pinned to."""

    def __init__(self, sup_egm: tuple[str, int]) -> None:
        super().__init__(daemon=True)
        self.sup_egm = sup_egm
        self.robot_side, self.sup_side = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
        for s in (self.robot_side, self.sup_side):
            s.bind((HOST, 0))
            s.setblocking(False)
        self.robot: tuple[str, int] | None = None
        self.sent: Counter[str] = Counter()
        self.seen: dict[str, list[bytes]] = {"up": [], "down": []}
        self.quit = threading.Event()

    def run(self) -> None:
        while not self.quit.is_set():
            for s in select.select([self.robot_side, self.sup_side], [], [], 0.05)[0]:
                try:
                    data, addr = s.recvfrom(8192)
                except BlockingIOError:
                    continue
                if s is self.robot_side:
                    self.robot = addr
                    self._pass("up", data, self.sup_side, self.sup_egm)
                elif self.robot is not None:
                    self._pass("down", data, self.robot_side, self.robot)

    def _pass(self, way: str, data: bytes, sock: socket.socket, to: tuple[str, int]) -> None:
        seen = self.seen[way]
        if len(seen) % 10 == 5:
            if way == "up":
                forged = EgmFeedback(10**6, 10**6, (0.0,) * 6, (0.0,) * 3, (1.0, 0.0, 0.0, 0.0)).encode()
            else:  # a forged stop, unsealed
                forged = EgmCommand(1, 0, (0.0,) * 6, (0.0,) * 6, stop=True).encode()
            for kind, bad in (("replayed", seen[-3]), ("forged", forged),
                              ("altered", data[:20] + bytes([data[20] ^ 1]) + data[21:]),
                              ("truncated", data[:-1]), ("junk", b"\x0a\xff\xff\xff\xff\x0f")):
                sock.sendto(bad, to)
                self.sent[f"{way}_{kind}"] += 1
        seen.append(data)
        sock.sendto(data, to)

    def close(self) -> None:
        self.quit.set()
        self.join(2.0)
        self.robot_side.close()
        self.sup_side.close()


class EgmRelayedLab(LabTransfer):
    relay: EgmRelay

    def _egm_route(self, egm_addr: list[Any]) -> list[Any]:
        self.relay = EgmRelay((egm_addr[0], int(egm_addr[1])))
        self.relay.start()
        return list(self.relay.robot_side.getsockname())

    def _egm_source(self, egm_addr: list[Any]) -> list[Any]:
        return list(self.relay.sup_side.getsockname())


def test_forged_altered_and_replayed_egm_datagrams_are_refused(make_lab: MakeLab) -> None:
    clean = [daq_to_dict(d) for d in _aar_trials(make_lab(scenario=AAR_SCENARIO))]
    lab = make_lab(scenario=AAR_SCENARIO, cls=EgmRelayedLab)
    assert isinstance(lab, EgmRelayedLab)
    try:
        attacked = [daq_to_dict(d) for d in _aar_trials(lab)]
        st = lab.status()
    finally:
        lab.relay.close()
    sent = lab.relay.sent
    up = sum(n for k, n in sent.items() if k.startswith("up_"))
    down = sum(n for k, n in sent.items() if k.startswith("down_"))
    assert up > 100 and down > 100
    print(f"\nEGM relay: {up} injected robot -> supervisor, {down} supervisor -> robot: {dict(sent)}")
    sup, robot = st["supervisor"], st["robot"]
    # Every injected datagram refused by its seal (the junk too: too short or a bad tag), none accepted.
    assert sup["egm_forged"] == up and robot["forged"] == down
    assert sup["egm_malformed"] == robot["malformed"] == 0 and robot["active"]
    assert attacked == clean  # bit for bit
