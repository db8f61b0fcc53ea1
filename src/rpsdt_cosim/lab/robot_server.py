"""The robot-controller emulator process: KUKA RSI and ABB EGM over UDP, with the specimen and the F/T sensor.

One thread runs the controllers' cycle (``RsiLoop``): every cycle it sends each robot's datagram of the
joints measured over that robot's channel (:mod:`channels`: RSI to the supervisor's RSI port for the
KUKA, EGM to its EGM port for the ABB), waits for every channel's reply to the same cycle, executes the
commands through ``RsiControllerEmulator.step`` (the in-process emulator's 120 ms dead time FIFO and
tracking lag), loads the specimen at the pose reached and streams that cycle's F/T samples to the
supervisor's sensor port.  The F/T sensor is a part of this loop, not a process of its own, because the
emulated sensor needs the pose the robot reached: its samples leave as one datagram each, right after
the cycle they belong to (a burst of 12 per 12 ms cycle at 1 kHz, not spaced 1 ms apart in wall time).

Clocks: ``paced`` runs a cycle every ``cycle_s * time_scale`` of wall time whatever the supervisor does,
as the real controller does (a reply after the cycle boundary is late); ``stepped`` runs the next cycle
as soon as the reply is in (at most ``reply_timeout_s`` later, else late) and, while the supervisor
answers ``Hold``, does not advance the clock: lab time then passes only while the supervisor commands,
as in the in-process emulation.  A late or missing reply executes a zero correction and counts; the
``watchdog_late_cycles``-th late reply in a row stops the robot (RSI off), as does ``Stop``.

The control port (:mod:`robot_control`) configures the loop: it then seals its datagrams under the
session's keys and accepts, on each channel, replies only from the supervisor's address of that channel
and only with a valid seal.
"""

from __future__ import annotations

import math
import random
import select
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rpsdt_cosim.lab import parts as lab_parts
from rpsdt_cosim.lab.auth import AuthError, DatagramOpener, DatagramSealer, udp_key
from rpsdt_cosim.lab.channels import ChannelSpec, Codec, ParseErrors, codec, layout
from rpsdt_cosim.lab.sensor_stream import FtSample
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.sensor import FtSensorState

#: In the stepped clock, a ``Hold`` promise lapses (the reply counts late) if not renewed within this (s):
#: 20 of the supervisor's refreshes (every 0.1 s), so a loaded machine does not lapse it.
HOLD_TIMEOUT_S = 2.0
#: Control connections served at once (each is a thread); more are closed at accept.
MAX_CONNECTIONS = 8
#: A control connection must authenticate within this (s).
HANDSHAKE_TIMEOUT_S = 5.0
#: What an observer (an authenticated link that is not the master) may ask.
OBSERVER_REQUESTS = frozenset({"hello", "status"})


@dataclass
class RsiOptions:
    """Clock and watchdog of the emulated controller."""

    clock: str = "stepped"
    time_scale: float = 1.0
    watchdog_late_cycles: int = 5
    reply_timeout_s: float = 0.012


@dataclass
class SensorFaults:
    """Faults injected into the sensor stream (probabilities per sample), from a seeded generator."""

    loss: float = 0.0
    reorder: float = 0.0
    seed: int = 0
    rng: random.Random = field(default_factory=random.Random)


@dataclass
class RobotEnd:
    """The robot's end of one channel: its socket, the supervisor's address it answers from, its keys."""

    spec: ChannelSpec
    codec: Codec
    sock: socket.socket
    peer: tuple[str, int]
    seal: DatagramSealer | None
    opener: DatagramOpener | None


class RsiLoop(threading.Thread):
    """The controllers' cycle (see module docstring)."""

    def __init__(self, parts: EmulatedTransfer, rsi_addr: tuple[str, int], sensor_addr: tuple[str, int],
                 options: RsiOptions, bind_host: str, keys: tuple[bytes, bytes] | None = None,
                 egm_addr: tuple[str, int] | None = None) -> None:
        super().__init__(name="rsi-loop", daemon=True)
        secret_epoch = keys  # (secret, epoch): the UDP keys of this test
        self.ft_seal = DatagramSealer(udp_key(*secret_epoch, "ft")) if secret_epoch else None
        self.parts, self.options = parts, options
        self.sensor_addr = sensor_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # RSI
        self.sock.bind((bind_host, 0))
        self.egm_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.egm_sock.bind((bind_host, 0))
        self.ends: list[RobotEnd] = []
        for spec in layout(parts):
            to = rsi_addr if spec.protocol == "rsi" else egm_addr
            if to is None:
                raise ValueError(f"configure: robot '{spec.robot}' speaks {spec.protocol.upper()}, but no "
                                 f"{spec.protocol}_addr was given")
            sock = self.sock if spec.protocol == "rsi" else self.egm_sock
            sock.setblocking(False)
            # numeric, as recvfrom reports the supervisor's replies (only those are taken)
            peer = (socket.gethostbyname(to[0]), int(to[1]))
            self.ends.append(RobotEnd(
                spec, codec(spec.protocol), sock, peer,
                DatagramSealer(udp_key(*secret_epoch, f"{spec.protocol}-robot")) if secret_epoch else None,
                DatagramOpener(udp_key(*secret_epoch, f"{spec.protocol}-pc")) if secret_epoch else None))
        self._by_sock = {e.sock: e for e in self.ends}
        self._stations = {r.name: r for r in parts.robots}
        self.sensor_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sensor_sock.bind((bind_host, 0))
        self.sensor_sock.setblocking(False)
        self.faults = SensorFaults()
        self.lock = threading.Lock()
        self.active = True
        self.quit = threading.Event()
        self.stop_reason = ""
        self.stop_ipoc = -1
        self.counters = {"late_total": 0, "late_in_row": 0, "malformed": 0, "stale": 0, "cycles": 0,
                         "samples_sent": 0, "samples_dropped": 0, "send_errors": 0, "foreign": 0, "forged": 0}
        self.seq = 0
        self._cycle_ms = round(parts.cfg.cycle_s * 1e3)
        self._spc = lab_parts.samples_per_cycle(parts)
        self._pose_sensor_b = lab_parts.pose_sensor_b(parts)

    # -- the cycle --------------------------------------------------------------------------------------
    @property
    def ipoc(self) -> int:
        """The IPOC (ms) of the current cycle, rebuilt from the cycle counter."""
        return self.parts.controller.cycle * self._cycle_ms

    def run(self) -> None:
        next_tick = time.monotonic()
        period = self.parts.cfg.cycle_s * self.options.time_scale
        while not self.quit.is_set():
            if not self.active:
                self.quit.wait(0.01)
                next_tick = time.monotonic()
                continue
            next_tick += period
            with self.lock:
                self._cycle(next_tick)
            if self.options.clock == "paced":
                delay = next_tick - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_tick = time.monotonic()  # overran: do not try to catch up with a burst

    def _cycle(self, boundary: float) -> None:
        ctrl, n = self.parts.controller, self.parts.cfg.n_joints
        q = ctrl.q_rad
        ipoc = self.ipoc
        q_deg = tuple(math.degrees(v) for v in q)
        for end in self.ends:
            r = self._stations[end.spec.robot]
            out = end.codec.feedback(ipoc, q_deg[end.spec.joints], r.model.fk(q[r.joints]),
                                     self.counters["late_total"])
            try:
                end.sock.sendto(end.seal.seal(out) if end.seal else out, end.peer)
            except OSError:
                self.counters["send_errors"] += 1
        stepped = self.options.clock == "stepped"
        deadline = time.monotonic() + self.options.reply_timeout_s if stepped else boundary
        answers: dict[str, tuple[float, ...]] = {}
        while len(answers) < len(self.ends) and not self.quit.is_set():
            left = deadline - time.monotonic()
            if left <= 0.0:
                break
            for sock in select.select(list(self._by_sock), [], [], left)[0]:
                verdict = self._answer(self._by_sock[sock], ipoc, stepped)
                if verdict == "stop":
                    return
                if verdict == "hold":
                    # The supervisor is idle: no clock while it keeps promising the answer (HOLD_TIMEOUT_S).
                    deadline = time.monotonic() + HOLD_TIMEOUT_S
                elif isinstance(verdict, tuple):
                    answers[verdict[0]] = verdict[1]
        if self.quit.is_set():
            return
        if len(answers) < len(self.ends):
            self.counters["late_total"] += 1
            self.counters["late_in_row"] += 1
            if self.counters["late_in_row"] >= self.options.watchdog_late_cycles:
                self.safe_stop(f"RSI watchdog: {self.counters['late_in_row']} late replies in a row at IPOC {ipoc} "
                               f"(limit {self.options.watchdog_late_cycles})")
                return
        else:
            self.counters["late_in_row"] = 0
        v = [0.0] * n  # a missing answer moves that robot by nothing
        for end in self.ends:
            if end.spec.protocol in answers:
                v[end.spec.joints] = answers[end.spec.protocol]
        q_new = ctrl.step(v)
        self.counters["cycles"] += 1
        self._stream_samples(q_new)

    def _answer(self, end: RobotEnd, ipoc: int, stepped: bool) -> str | tuple[str, tuple[float, ...]] | None:
        """Read one datagram on ``end``: 'stop', 'hold', (protocol, command) or None (not an answer)."""
        try:
            data, addr = end.sock.recvfrom(8192)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            self.counters["send_errors"] += 1
            return None
        if addr != end.peer:  # only the supervisor's socket of this channel may answer
            self.counters["foreign"] += 1
            return None
        try:
            if end.opener is not None:
                data = end.opener.open(data)
        except AuthError:
            self.counters["forged"] += 1
            return None
        spec = end.spec
        try:
            a = end.codec.read_answer(data, spec.joints.stop - spec.joints.start, self.parts.cfg.cycle_s)
        except ParseErrors:
            self.counters["malformed"] += 1
            return None
        if a.ipoc != ipoc:
            self.counters["stale"] += 1  # a late answer to an earlier cycle: already counted late
            return None
        if a.stop:
            self.safe_stop(f"stop requested by the supervisor at IPOC {ipoc}")
            return "stop"
        if a.hold and stepped:
            return "hold"
        return spec.protocol, a.v_rad_s

    def _stream_samples(self, q: np.ndarray) -> None:
        parts, h = self.parts, self.parts.cfg.cycle_s
        pose_a, pose_b = lab_parts.specimen_poses(parts, q)
        sample = parts.specimen.evaluate(pose_a, pose_b, h)
        block = parts.sensor.sample_block(sample.wrench_b.expressed_in(self._pose_sensor_b), self._spc)
        cycle = parts.controller.cycle
        period = 1.0 / parts.sensor.params.sample_rate_hz
        held: list[bytes] = []
        out: list[bytes] = []
        f = self.faults
        for i, row in enumerate(block.tolist()):
            self.seq += 1
            packet = FtSample(self.seq, cycle, i, (cycle - 1) * h + (i + 1) * period,
                              (row[0], row[1], row[2], row[3], row[4], row[5]), sample.penetration_m).encode()
            if f.loss and f.rng.random() < f.loss:
                self.counters["samples_dropped"] += 1
                continue
            if f.reorder and not held and f.rng.random() < f.reorder:
                held.append(packet)  # overtaken by the next sample of the cycle
                continue
            out.append(packet)
            out += held
            held.clear()
        for packet in out + held:
            try:
                self.sensor_sock.sendto(self.ft_seal.seal(packet) if self.ft_seal else packet, self.sensor_addr)
                self.counters["samples_sent"] += 1
            except OSError:
                self.counters["send_errors"] += 1

    def safe_stop(self, reason: str) -> None:
        """Stop the robot at once (RSI off): pending commands discarded, velocities decay to rest."""
        ctrl = self.parts.controller
        self.stop_ipoc = self.ipoc  # the last cycle run; braking is not a commanded cycle
        snap = ctrl.state()
        cfg = ctrl.config
        a = math.exp(-cfg.cycle_s / cfg.stop_time_constant_s)
        c = cfg.stop_time_constant_s * (1.0 - a)
        q, v = list(snap["q_rad"]), list(snap["v_rad_s"])
        cycles = 0
        while max(abs(x) for x in v) > 1e-9 and cycles < 100_000:  # as the controller's own brake
            q = [qi + vi * c for qi, vi in zip(q, v, strict=True)]
            v = [vi * a for vi in v]
            cycles += 1
        snap.update(q_rad=q, v_rad_s=[0.0] * len(v), cycle=snap["cycle"] + cycles,
                    pending_commands_rad_s=[[0.0] * len(v)] * cfg.dead_time_cycles)
        ctrl.restore(snap)
        self.active = False
        self.stop_reason = reason

    # -- control ----------------------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        return {"active": self.active, "stop_reason": self.stop_reason, "stop_ipoc": self.stop_ipoc,
                "ipoc": self.ipoc, "q_deg": np.degrees(self.parts.controller.q_rad).tolist(),
                "v_rad_s": self.parts.controller.v_rad_s.tolist(), "sensor_seq": self.seq,
                "rsi_port": self.sock.getsockname()[1], "egm_port": self.egm_sock.getsockname()[1],
                "channels": [e.spec.protocol for e in self.ends], "sources": self.sources(), **self.counters}

    def sources(self) -> dict[str, list[Any]]:
        """The addresses this loop's datagrams come from, for the supervisor to pin."""
        return {"rsi_peer": list(self.sock.getsockname()), "egm_peer": list(self.egm_sock.getsockname()),
                "sensor_peer": list(self.sensor_sock.getsockname())}

    def restart(self) -> None:
        """RSI on again after a stop (an operator's decision on a real cell)."""
        with self.lock:
            self.counters["late_in_row"] = 0
            self.stop_reason, self.active = "", True

    def state(self) -> dict[str, Any]:
        with self.lock:
            p = self.parts
            return {"controller": p.controller.state(), "specimen": p.specimen.state(),
                    "sensor": p.sensor.state().to_dict(), "seq": self.seq}

    def restore(self, snap: dict[str, Any]) -> None:
        with self.lock:
            p = self.parts
            p.controller.restore(snap["controller"])
            p.specimen.restore(snap["specimen"])
            p.sensor.restore(FtSensorState.from_dict(snap["sensor"]))
            self.seq = int(snap["seq"])

    def close(self) -> None:
        self.quit.set()
        if self.ident is not None:  # started
            self.join(timeout=2.0)
        self.sock.close()
        self.egm_sock.close()
        self.sensor_sock.close()


def start_loop(msg: dict[str, Any], bind_host: str, secret: bytes | None = None, start: bool = True) -> RsiLoop:
    """Build the parts of the scenario in ``msg`` (a ``configure`` message), tare, start the cycle.

    With ``secret`` (the control port always passes it) the file must be the master's (its digest) and
    the datagrams are sealed under the epoch's keys.
    """
    if secret is not None:
        parts = lab_parts.build_parts_checked(msg)
    else:
        parts = lab_parts.build_parts(msg["scenario"], list(msg.get("overrides", [])))
    parts.setup()  # tare the sensor unloaded, as EmulatedTransfer.setup does
    opts = RsiOptions(str(msg.get("clock", "stepped")), float(msg.get("time_scale", 1.0)),
                      int(msg.get("watchdog_late_cycles", 5)), float(msg.get("reply_timeout_s", parts.cfg.cycle_s)))
    keys = (secret, bytes.fromhex(str(msg["epoch"]))) if secret is not None else None
    egm = msg.get("egm_addr")
    loop = RsiLoop(parts, (str(msg["rsi_addr"][0]), int(msg["rsi_addr"][1])),
                   (str(msg["sensor_addr"][0]), int(msg["sensor_addr"][1])), opts, bind_host, keys,
                   (str(egm[0]), int(egm[1])) if egm is not None else None)
    if start:
        loop.start()
    return loop
