"""A hostile-input corpus against the lab's links, during a real drop test: forged, altered, replayed,
oversized and deeply nested input, slow and non-reading peers, floods and takeover attempts, from off
the path (any local socket) and on it (a relay between the robot emulator and the supervisor that sees
and injects every datagram).  Every hostile input must be refused (0 accepted), no process may die,
and the pseudosteps must be bit-identical to a clean run's."""

from __future__ import annotations

import select
import socket
import threading
from collections import Counter
from pathlib import Path
from typing import Any

from test_egm import MALFORMED_ROBOT

from conftest import AAR_SCENARIO, SCENARIO, MakeLab, run_trials
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab import links, robot_server
from rpsdt_cosim.lab.auth import auth_mac, new_nonce
from rpsdt_cosim.lab.client import LabTransfer
from rpsdt_cosim.lab.egm import EgmFeedback
from rpsdt_cosim.lab.framing import Channel, MasterBusy, encode
from rpsdt_cosim.lab.parts import build_parts
from rpsdt_cosim.lab.rsi import RobotDatagram, SensorReply
from rpsdt_cosim.lab.sensor_stream import FtSample
from rpsdt_cosim.lab.supervisor import Supervisor
from rpsdt_cosim.lab.wire import daq_to_dict
from rpsdt_cosim.scenario import load_scenario

HOST = "127.0.0.1"


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind((HOST, 0))
    return s


class Relay(threading.Thread):
    """The on-path attacker: forwards every datagram and, when ``inject`` is set, adds forged, altered
    and replayed ones from the very addresses the peers are pinned to (counted in ``sent``)."""

    def __init__(self, sup_rsi: tuple[str, int], sup_ft: tuple[str, int]) -> None:
        super().__init__(daemon=True)
        self.sup_rsi, self.sup_ft = sup_rsi, sup_ft
        self.robot_side, self.sup_side, self.ft_in, self.ft_out = (_udp() for _ in range(4))
        self.robot: tuple[str, int] | None = None
        self.inject = False
        self.sent: Counter[str] = Counter()
        self.seen: dict[str, list[bytes]] = {"up": [], "down": [], "ft": []}
        self.quit = threading.Event()

    def run(self) -> None:
        for s in (self.robot_side, self.sup_side, self.ft_in):
            s.setblocking(False)
        # The F/T socket first and drained: a cycle's samples must still reach the supervisor before
        # the next cycle's RSI datagram, as they do without the relay.
        socks = [self.ft_in, self.robot_side, self.sup_side]
        while not self.quit.is_set():
            for s in select.select(socks, [], [], 0.05)[0]:
                while True:
                    try:
                        data, addr = s.recvfrom(8192)
                    except BlockingIOError:
                        break
                    if s is self.robot_side:
                        self.robot = addr
                        self._up(data)
                    elif s is self.sup_side and self.robot is not None:
                        self._down(data)
                    elif s is self.ft_in:
                        self._ft(data)

    def _send(self, kind: str, sock: socket.socket, data: bytes, to: tuple[str, int]) -> None:
        sock.sendto(data, to)
        self.sent[kind] += 1

    def _up(self, data: bytes) -> None:  # robot -> supervisor, RSI
        seen = self.seen["up"]
        if self.inject and len(seen) % 10 == 5:
            self._send("rsi_replayed", self.sup_side, seen[-3], self.sup_rsi)
            forged = RobotDatagram(10**9, (0.0,) * 6, (0.0,) * 6, 0).encode()
            self._send("rsi_forged", self.sup_side, forged, self.sup_rsi)
            self._send("rsi_altered", self.sup_side, data[:40] + bytes([data[40] ^ 1]) + data[41:], self.sup_rsi)
        seen.append(data)
        self.sup_side.sendto(data, self.sup_rsi)

    def _down(self, data: bytes) -> None:  # supervisor -> robot, RSI replies
        assert self.robot is not None
        seen = self.seen["down"]
        if self.inject and len(seen) % 10 == 5:
            self._send("reply_replayed", self.robot_side, seen[-3], self.robot)
            stop = SensorReply(0, (0.0,) * 6, stop=True).encode()  # a forged stop (and IPOC 0)
            self._send("reply_forged", self.robot_side, stop, self.robot)
        seen.append(data)
        self.robot_side.sendto(data, self.robot)

    def _ft(self, data: bytes) -> None:  # robot -> supervisor, F/T samples
        seen = self.seen["ft"]
        if self.inject and len(seen) % 40 == 20:
            forged = FtSample(len(seen) + 1, 0, 0, 0.0, (0.0, 0.0, 700.0, 0.0, 0.0, 0.0)).encode()  # S1's 700 N
            self._send("ft_forged", self.ft_out, forged, self.sup_ft)
            self._send("ft_replayed", self.ft_out, seen[-20], self.sup_ft)
            self._send("ft_altered", self.ft_out, data[:48] + bytes([data[48] ^ 0x40]) + data[49:], self.sup_ft)
        seen.append(data)
        self.ft_out.sendto(data, self.sup_ft)

    def close(self) -> None:
        self.quit.set()
        self.join(2.0)
        for s in (self.robot_side, self.sup_side, self.ft_in, self.ft_out):
            s.close()


class RelayedLab(LabTransfer):
    """Lab mode with :class:`Relay` on the UDP path: the robot sends to it, the supervisor pins it."""

    relay: Relay

    def _udp_route(self, rsi: list[Any], sensor: list[Any]) -> tuple[list[Any], list[Any]]:
        self.relay = Relay((rsi[0], int(rsi[1])), (sensor[0], int(sensor[1])))
        self.relay.start()
        return list(self.relay.robot_side.getsockname()), list(self.relay.ft_in.getsockname())

    def _udp_sources(self, rsi: list[Any], sensor: list[Any]) -> tuple[list[Any], list[Any]]:
        return list(self.relay.sup_side.getsockname()), list(self.relay.ft_out.getsockname())


def _closed_by_server(sock: socket.socket, timeout_s: float = 20.0) -> bool:
    """True once the server closes ``sock`` (whatever it sent before: a challenge, a refusal)."""
    sock.settimeout(timeout_s)
    try:
        while sock.recv(65536):
            pass
    except ConnectionResetError:
        pass
    except TimeoutError:
        return False
    finally:
        sock.close()
    return True


def _frame(body: bytes) -> bytes:
    return len(body).to_bytes(4, "big") + body


#: Frames an unauthenticated client sends instead of (or as) its handshake.
PLAIN_CORPUS: dict[str, bytes] = {
    "command_without_handshake": encode(1, "shutdown"),
    "auth_wrong_mac": encode(0, "auth", nonce="00" * 16, role="master", mac="00" * 32),
    "oversized_announce": b"\xff\xff\xff\xff",
    "deep_nesting_200000": _frame(b"[" * 200_000),
    "integer_5000_digits": _frame(b'{"v":1,"seq":0,"type":"auth","n":' + b"9" * 5000 + b"}"),
    "not_utf8": _frame(b"\xff\xfe" * 10),
    "not_an_object": _frame(b"[1,2]"),
    "other_version": _frame(b'{"v":2,"seq":0,"type":"auth"}'),
}


def _tcp_corpus(port: int, secret: bytes, refused: Counter[str], sent: Counter[str]) -> list[socket.socket]:
    """Every TCP attack on one lab port; returns the slow peers still to be checked."""
    for name, data in PLAIN_CORPUS.items():
        sock = socket.create_connection((HOST, port))
        sock.sendall(data)
        sent[name] += 1
        refused[name] += _closed_by_server(sock)
    # A recorded genuine handshake replayed on a new connection (the server's nonce differs).
    first = Channel(socket.create_connection((HOST, port)), "first")
    challenge = first.recv(5.0)
    nonce = new_nonce()
    auth = encode(0, "auth", nonce=nonce.hex(), role="master",
                  mac=auth_mac(secret, bytes.fromhex(challenge["nonce"]), nonce, "master"))
    first.close()
    sock = socket.create_connection((HOST, port))
    sock.sendall(auth)
    sent["auth_replayed"] += 1
    refused["auth_replayed"] += _closed_by_server(sock)
    # An observer (it holds the secret) asking for what only the master may do.
    obs = Channel.connect(HOST, port, secret, role="observer")
    for kind in ("shutdown", "sslc_reset", "inject", "restore", "trial", "configure"):
        sent[f"observer_{kind}"] += 1
        try:
            obs.request(kind, id=1, pose=[0.0] * 7, state={}, delay_cycles=99)
        except TransferError as exc:
            refused[f"observer_{kind}"] += "master's" in str(exc)
    # Frames replayed: within the connection (seq) and on another one (its keys).
    frame = obs._tx.frame("status") if obs._tx else b""
    other = Channel.connect(HOST, port, secret, role="observer")
    other.sock.sendall(frame)
    sent["frame_from_other_link"] += 1
    refused["frame_from_other_link"] += _closed_by_server(other.sock)
    obs.sock.sendall(frame + frame)
    sent["frame_replayed_in_link"] += 1
    refused["frame_replayed_in_link"] += _closed_by_server(obs.sock)
    # A second master, with the secret: refused while the master is connected.
    sent["takeover_with_secret"] += 1
    try:
        Channel.connect(HOST, port, secret, role="master").close()
    except MasterBusy:
        refused["takeover_with_secret"] += 1
    # Slow peers: connected, one byte of a frame, then silence (checked at the end).
    slow = []
    for _ in range(3):
        s = socket.create_connection((HOST, port))
        s.sendall(b"\x00")
        slow.append(s)
        sent["slow_peer"] += 1
    return slow


def _flood(port: int, n: int) -> list[socket.socket]:
    return [socket.create_connection((HOST, port)) for _ in range(n)]


def _threads(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("Threads:"):
            return int(line.split()[1])
    raise AssertionError("no Threads line")


def _non_reading_observer(port: int, secret: bytes) -> bool:
    """An observer that asks and asks but never reads: dropped, the loop going on."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connect: a small window
    sock.connect((HOST, port))
    ch = Channel(sock, "non-reading observer")
    ch._handshake(secret, "observer", 5.0)
    sock.settimeout(30.0)
    try:
        for _ in range(100_000):
            ch.sock.sendall(ch._tx.frame("status") if ch._tx else b"")
    except OSError:
        return True
    finally:
        ch.close()
    return False


def test_hostile_corpus_is_refused_and_the_test_is_unchanged(make_lab: MakeLab) -> None:
    clean = [daq_to_dict(d) for d in run_trials(make_lab())]

    lab = RelayedLab(load_scenario(SCENARIO, ["transfer.kind=lab"]))
    sent: Counter[str] = Counter()
    refused: Counter[str] = Counter()
    try:
        lab.setup()
        assert lab.processes is not None
        a, secret, procs = lab.addresses, lab.secret, lab.processes
        robot_pid = procs.robot.pid
        before = lab.status()
        threads_before = _threads(robot_pid)  # the master's connection holds one of the slots
        # Off the path: datagrams from a socket that is not the pinned peer.
        sources = before["robot"]["sources"]
        with _udp() as off:
            for _ in range(50):
                off.sendto(FtSample(1, 0, 0, 0.0, (0.0, 0.0, 700.0, 0.0, 0.0, 0.0)).encode(), (HOST, a.sensor_port))
                off.sendto(RobotDatagram(0, (0.0,) * 6, (0.0,) * 6, 0).encode(), (HOST, a.rsi_port))
                off.sendto(SensorReply(0, (0.0,) * 6, stop=True).encode(), tuple(sources["rsi_peer"]))
            sent.update({"udp_off_path_ft": 50, "udp_off_path_rsi": 50, "udp_off_path_reply": 50})
        slow = []
        for port in (a.supervisor_port, a.robot_port):
            slow += _tcp_corpus(port, secret, refused, sent)
        sent["non_reading_observer"] += 1
        refused["non_reading_observer"] += _non_reading_observer(a.supervisor_port, secret)
        # Floods: 40 connections each; the robot's threads stay bounded, the supervisor's pending too.
        flood = _flood(a.robot_port, 40) + _flood(a.supervisor_port, 40)
        threads_in_flood = _threads(robot_pid)
        # On the path, during the pseudosteps.
        lab.relay.inject = True
        got = [daq_to_dict(d) for d in run_trials(lab)]
        lab.relay.inject = False
        for s in flood:
            s.close()
        for s in slow:
            refused["slow_peer"] += _closed_by_server(s)
        after = lab.status()
        alive = procs.supervisor.poll() is None and procs.robot.poll() is None
    finally:
        lab.close()
        if hasattr(lab, "relay"):
            lab.relay.close()

    sup, robot = after["supervisor"], after["robot"]
    injected = lab.relay.sent
    # Every datagram injected on the path was refused by its seal or replay check, none parsed.
    refused["rsi_on_path"] = sup["rsi_forged"] - before["supervisor"]["rsi_forged"]
    refused["ft_on_path"] = sup["sensor_forged"] - before["supervisor"]["sensor_forged"]
    refused["reply_on_path"] = robot["forged"] - before["robot"]["forged"]
    sent["rsi_on_path"] = injected["rsi_replayed"] + injected["rsi_forged"] + injected["rsi_altered"]
    sent["ft_on_path"] = injected["ft_forged"] + injected["ft_replayed"] + injected["ft_altered"]
    sent["reply_on_path"] = injected["reply_replayed"] + injected["reply_forged"]
    refused["udp_off_path_ft"] = sup["sensor_foreign"]
    refused["udp_off_path_rsi"] = sup["rsi_foreign"]
    refused["udp_off_path_reply"] = robot["foreign"]
    accepted = {k: sent[k] - refused[k] for k in sent}
    print(f"\nhostile corpus: {sum(sent.values())} inputs in {len(sent)} kinds, "
          f"{sum(accepted.values())} accepted, supervisor and robot alive: {alive}")
    for k in sorted(sent):
        print(f"  {k:<32} sent {sent[k]:>5}  refused {refused[k]:>5}")
    assert min(sent["rsi_on_path"], sent["ft_on_path"], sent["reply_on_path"]) > 10
    assert accepted == dict.fromkeys(sent, 0), accepted
    assert alive
    assert sup["sensor"]["duplicates"] == 0 and sup["sensor"]["malformed"] == 0 and sup["rsi_malformed"] == 0
    assert robot["malformed"] == 0 and robot["active"]
    assert threads_in_flood <= threads_before + robot_server.MAX_CONNECTIONS - 1, (threads_before, threads_in_flood)
    assert sup["slow_peer_drops"] == 1, sup
    assert sup["links_refused"] >= 40 - links.MAX_PENDING, sup
    assert got == clean  # bit for bit


def test_malformed_egm_from_the_pinned_address_is_counted_and_dropped() -> None:
    """The EGM port's parser behind the pin, with the seal off (a real IRB 120 cannot seal): every datagram
    of the malformed corpus comes from the pinned address, none is accepted, the loop goes on, and a
    genuine datagram after them is still taken."""
    sup = Supervisor(b"\x00" * 32)
    robot_rsi, robot_egm, sensor = _udp(), _udp(), _udp()
    try:
        sup.configure(build_parts(str(AAR_SCENARIO), []), "stepped", 5.0, None)
        sup.pin(robot_rsi.getsockname(), sensor.getsockname(), robot_egm.getsockname())
        to = (HOST, sup.ports["egm_port"])
        for data, _why in MALFORMED_ROBOT.values():
            robot_egm.sendto(data, to)
        robot_egm.sendto(EgmFeedback(1, 0, (0.0,) * 6, (0.0,) * 3, (1.0, 0.0, 0.0, 0.0)).encode(), to)
        for _ in range(100):  # the datagrams are on loopback; read until all are in
            select.select([sup.egm], [], [], 0.1)
            sup._on_udp("egm")
            if sup.stats["egm_malformed"] + sup.stats["egm_received"] >= len(MALFORMED_ROBOT) + 1:
                break
        assert sup.stats["egm_malformed"] == len(MALFORMED_ROBOT) and sup.stats["egm_received"] == 1
        assert sup.assembler.got.keys() == {"egm"}  # the genuine one waits for its cycle's RSI datagram
    finally:
        sup.close()
        for s in (robot_rsi, robot_egm, sensor):
            s.close()
