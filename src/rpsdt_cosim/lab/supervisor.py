"""The supervisory process: SSLC and joint-space command generator in one soft-real-time loop.

One thread, one ``selectors`` loop over four sockets, all bound to the configured host (127.0.0.1 by
default):

* the master's TCP port (authenticated framed JSON, :mod:`framing`, one master at a time, :mod:`links`):
  ``configure``, ``pin``, ``trial``, ``end_contact_phase``, ``resume``, ``status``, ``sslc_reset``,
  ``inject``, ``state``, ``restore``, ``shutdown``;
* the RSI port (UDP, the KUKA) and the EGM port (UDP, the ABB): one robot datagram per robot each
  controller cycle; once every robot's datagram of the cycle is in, each is answered with its robot's
  share of the cycle's command and the echoed time stamp (:mod:`channels`, :mod:`rsi`, :mod:`egm`);
* the sensor port (UDP): F/T samples as they come (:mod:`sensor_stream`), each checked by the SSLC the
  moment it is read; a violation puts ``Stop`` into the reply to the very cycle the sample belongs to,
  before the robot runs another cycle.

The UDP peers are pinned to the addresses the master names (``pin``, or ``configure`` for a real
cell); with the emulator every datagram is also sealed under the session's keys (:mod:`auth`).  A
datagram from elsewhere, with a bad seal or a replayed counter is counted and dropped.

The master only starts jobs and collects their results, so the robot's cycle never waits for the
simulation.  A result is kept by trial id: after a dropped master link, ``resume`` returns it (or sends
it when the motion under way is done), so a pseudostep is never run twice nor lost.
"""

from __future__ import annotations

import selectors
import socket
import time
from typing import Any

import numpy as np

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab import parts as lab_parts
from rpsdt_cosim.lab.auth import AuthError, DatagramOpener, DatagramSealer, udp_key
from rpsdt_cosim.lab.channels import ChannelSpec, Codec, CycleAssembler, CycleFrame, ParseErrors, codec, layout
from rpsdt_cosim.lab.commands import Job, Motion, MotionOutcome, PseudostepState
from rpsdt_cosim.lab.framing import Message
from rpsdt_cosim.lab.links import Links, Peer
from rpsdt_cosim.lab.sensor_stream import SampleDecodeError, SampleTracker, decode_sample
from rpsdt_cosim.spatial import Pose, Wrench
from rpsdt_cosim.transfer.emulated import EmulatedTransfer

HOLD_REFRESH_S = 0.1
_KEEP_RESULTS = 32


class Supervisor:
    """The loop of the supervisory process (see module docstring)."""

    def __init__(self, secret: bytes, host: str = "127.0.0.1", port: int = 0, rsi_port: int = 0,
                 sensor_port: int = 0, egm_port: int = 0) -> None:
        self.host, self._secret = host, secret
        self.listener = socket.create_server((host, port))
        self.rsi = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rsi.bind((host, rsi_port))
        self.egm = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.egm.bind((host, egm_port))
        self.udp = {"rsi": self.rsi, "egm": self.egm}
        self.sensor = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sensor.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sensor.bind((host, sensor_port))
        self.sel = selectors.DefaultSelector()
        for sock in (self.listener, self.rsi, self.egm, self.sensor):
            sock.setblocking(False)
            self.sel.register(sock, selectors.EVENT_READ, None)
        self.current: Peer | None = None  # the peer whose request is being answered
        self.done = False
        self.parts: EmulatedTransfer | None = None
        self.ps: PseudostepState | None = None
        self.clock = "stepped"
        self.silence_s = 0.5
        self.specs: list[ChannelSpec] = []
        self.codecs: dict[str, Codec] = {}
        self.assembler = CycleAssembler([], 0)
        self.peers: dict[str, tuple[str, int] | None] = {}  # per channel: the pinned robot address
        self.sensor_addr: tuple[str, int] | None = None
        self.openers: dict[str, DatagramOpener | None] = {}
        self.sealers: dict[str, DatagramSealer | None] = {}
        self.ft_open: DatagramOpener | None = None
        self.held: CycleFrame | None = None
        self.last_hold = 0.0
        self.last_rsi = time.monotonic()
        self.job: Job | None = None
        self.job_id: int | None = None
        self.job_kind = ""
        self.motion: Motion | None = None
        self.stop_message = ""
        self.results: dict[int, Message] = {}
        self.undelivered: set[int] = set()
        self.tracker = SampleTracker()
        self.stats: dict[str, Any] = {"rsi_received": 0, "rsi_malformed": 0, "rsi_foreign": 0, "rsi_forged": 0,
                                      "egm_received": 0, "egm_malformed": 0, "egm_foreign": 0, "egm_forged": 0,
                                      "cycles_dropped": 0, "robot_late": 0, "sensor_foreign": 0, "sensor_forged": 0,
                                      "link_drops": 0,
                                      "stop_sample_seq": -1, "stop_ipoc": -1}
        self.links = Links(self.listener, self.sel, secret, self.stats)
        self.faults: dict[str, Any] = {"reply_delay_s": 0.0, "delay_cycles": 0, "drop_link_after_trials": 0}
        self.delayed: list[tuple[float, bytes, tuple[str, int], socket.socket]] = []

    @property
    def ports(self) -> dict[str, int]:
        return {"port": self.listener.getsockname()[1], "rsi_port": self.rsi.getsockname()[1],
                "sensor_port": self.sensor.getsockname()[1], "egm_port": self.egm.getsockname()[1]}

    # -- the loop ---------------------------------------------------------------------------------------
    def serve_forever(self) -> None:
        """Run until a ``shutdown`` request; then close every socket."""
        while not self.done:
            timeout = 0.02
            if self.delayed:
                timeout = max(0.0, min(timeout, min(d[0] for d in self.delayed) - time.monotonic()))
            for key, events in self.sel.select(timeout):
                sock = key.fileobj
                if isinstance(key.data, Peer):
                    if events & selectors.EVENT_WRITE:
                        self.links.writable(key.data)
                    if events & selectors.EVENT_READ:
                        self._on_peer(key.data)
                elif sock is self.rsi:
                    self._on_udp("rsi")
                elif sock is self.egm:
                    self._on_udp("egm")
                elif sock is self.sensor:
                    self._drain_sensor()
                elif sock is self.listener:
                    self.links.accept()
            self._housekeeping()
        self.close()

    def close(self) -> None:
        self.links.close()
        for sock in (self.rsi, self.egm, self.sensor):
            sock.close()
        self.sel.close()

    def _housekeeping(self) -> None:
        now = time.monotonic()
        self.links.housekeeping(now)
        due = [d for d in self.delayed if d[0] <= now]
        for d in due:
            self.delayed.remove(d)
            d[3].sendto(d[1], d[2])
        if self.held is not None and self._pinned() and now - self.last_hold > HOLD_REFRESH_S:
            self._reply(self.held, self._zeros(), hold=True, delayable=False)
        if self.job is not None and now - self.last_rsi > self.silence_s and self.ps is not None:
            message = (f"RSI link lost: no datagram from the robot for {now - self.last_rsi:.2f} s (watchdog stop "
                       "or controller down); the robot is stopped, the SSLC is in FAULT")
            if self.ps.parts.sslc.current.value not in ("fault", "safe_stop"):
                self.ps.parts.sslc.fault(message, self.ps.lab_time_s)
            self._finish_job({"type": "error", "kind": "transfer", "message": message})

    def _zeros(self) -> tuple[float, ...]:
        assert self.parts is not None
        return (0.0,) * self.parts.cfg.n_joints

    def _pinned(self) -> bool:
        return bool(self.specs) and all(self.peers.get(c.protocol) for c in self.specs)

    def _reply(self, frame: CycleFrame, v_rad_s: tuple[float, ...], stop: bool = False, hold: bool = False,
               delayable: bool = True) -> None:
        """Answer the cycle on every channel: each robot its joints' share of the command."""
        assert self.parts is not None
        h = self.parts.cfg.cycle_s
        f = self.faults
        delay = delayable and f["delay_cycles"] > 0
        if delay:
            f["delay_cycles"] -= 1
        if hold:
            self.last_hold = time.monotonic()
        for c in self.specs:
            addr = self.peers.get(c.protocol)
            if addr is None:
                continue
            data = self.codecs[c.protocol].answer(frame.ipoc, frame.axes_deg[c.joints], v_rad_s[c.joints], h, stop,
                                                  hold)
            sealer = self.sealers.get(c.protocol)
            if sealer is not None:
                data = sealer.seal(data)
            if delay:
                self.delayed.append((time.monotonic() + f["reply_delay_s"], data, addr, self.udp[c.protocol]))
            else:
                self.udp[c.protocol].sendto(data, addr)

    # -- RSI and EGM ------------------------------------------------------------------------------------
    def _on_udp(self, protocol: str) -> None:
        sock, st = self.udp[protocol], self.stats
        while True:
            try:
                data, addr = sock.recvfrom(8192)
            except (BlockingIOError, InterruptedError):
                return
            if self.parts is None or addr != self.peers.get(protocol):  # not configured and pinned, or not the robot
                st[f"{protocol}_foreign"] += 1
                continue
            try:
                opener = self.openers.get(protocol)
                if opener is not None:
                    data = opener.open(data)
            except AuthError:
                st[f"{protocol}_forged"] += 1
                continue
            spec = next(c for c in self.specs if c.protocol == protocol)
            try:
                fb = self.codecs[protocol].read_feedback(data, spec.joints.stop - spec.joints.start)
            except ParseErrors:
                st[f"{protocol}_malformed"] += 1
                continue
            st[f"{protocol}_received"] += 1
            self.last_rsi = time.monotonic()
            frame = self.assembler.add(protocol, fb)
            st["cycles_dropped"] = self.assembler.dropped
            if frame is None:
                continue
            st["robot_late"] = frame.delay
            self._drain_sensor()  # the samples of the cycle this datagram closes are in by now
            self._tick(frame)

    def _tick(self, dg: CycleFrame) -> None:
        """Answer one robot cycle: advance the motion and the job, send the command."""
        assert self.parts is not None and self.ps is not None
        h, cycle_ms = self.parts.cfg.cycle_s, round(self.parts.cfg.cycle_s * 1e3)
        robot_cycle = dg.ipoc // cycle_ms
        q = np.radians(dg.axes_deg)
        self.ps.q_meas = q
        self.held = None
        if self.stop_message:
            self._reply(dg, self._zeros(), stop=True, delayable=False)
            self.stats["stop_ipoc"] = dg.ipoc
            self._complete_motion(robot_cycle, q)
            return
        m = self.motion
        if m is not None:
            if m.start_cycle < 0:
                m.start_cycle = robot_cycle
            run = m.cycles_run(robot_cycle)
            if run >= m.n_motion and not m.motion_done_sent:
                self.parts.sslc.motion_done(m.t0_lab_s + m.n_motion * h)
                m.motion_done_sent = True
            if run >= m.total and not m.want_more():
                self._complete_motion(robot_cycle, q)
        m = self.motion
        if m is not None and m.start_cycle < 0:
            m.start_cycle = robot_cycle
        if m is None:
            if self.clock == "stepped":
                self.held = dg
                self._reply(dg, self._zeros(), hold=True, delayable=False)
            else:
                self._reply(dg, self._zeros())
            return
        self._reply(dg, tuple(m.command(q)))

    def _complete_motion(self, robot_cycle: int, q: np.ndarray) -> None:
        m = self.motion
        if m is None or self.job is None:
            return
        self.motion = None
        outcome = MotionOutcome(m.cycles_run(robot_cycle), q, m.settle_array(), m.penetration_m, self.stop_message)
        self._advance_job(outcome)

    def _advance_job(self, outcome: MotionOutcome | None) -> None:
        assert self.job is not None
        try:
            self.motion = self.job.send(outcome) if outcome is not None else next(self.job)
        except StopIteration as done:
            self._finish_job({"type": "result", **done.value})
        except TransferError as exc:
            kind = "safety_stop" if type(exc).__name__ == "SafetyStop" else "transfer"
            self._finish_job({"type": "error", "kind": kind, "message": str(exc)})

    def _finish_job(self, result: Message) -> None:
        job_id = self.job_id
        self.job, self.job_id, self.motion = None, None, None
        if job_id is None:
            return
        result = {**result, "id": job_id, "job": self.job_kind}
        self.results[job_id] = result
        for old in sorted(self.results)[:-_KEEP_RESULTS]:
            del self.results[old]
        self.undelivered.add(job_id)
        self._deliver(job_id)

    def _deliver(self, job_id: int) -> None:
        master = self.links.master
        if master is not None and job_id in self.undelivered:
            msg = dict(self.results[job_id])
            if self.links.send(master, msg.pop("type"), **msg):
                self.undelivered.discard(job_id)

    # -- sensor -----------------------------------------------------------------------------------------
    def _drain_sensor(self) -> None:
        while True:
            try:
                data, addr = self.sensor.recvfrom(512)
            except (BlockingIOError, InterruptedError):
                return
            if addr != self.sensor_addr:
                self.stats["sensor_foreign"] += 1
                continue
            try:
                if self.ft_open is not None:
                    data = self.ft_open.open(data)
            except AuthError:
                self.stats["sensor_forged"] += 1
                continue
            try:
                s = decode_sample(data)
            except SampleDecodeError:
                self.tracker.malformed += 1
                continue
            if not self.tracker.accept(s) or self.ps is None:
                continue
            m, sslc = self.motion, self.ps.parts.sslc
            h, rate = self.ps.parts.cfg.cycle_s, self.ps.parts.sensor.params.sample_rate_hz
            t = self.ps.lab_time_s
            if m is not None and m.start_cycle >= 0:
                t = m.t0_lab_s + (s.cycle - m.start_cycle - 1) * h + (s.index + 1) / rate
            if not self.stop_message:
                verdict = sslc.check_sample(Wrench.from_array(s.wrench), t)
                if not verdict.ok:
                    self.stop_message = verdict.message
                    self.stats["stop_sample_seq"] = s.seq
                    if self.held is not None:  # an idle robot: answer its pending cycle with the stop now
                        self._tick(self.held)
            if m is not None:
                m.add_sample(s.cycle, s.seq, list(s.wrench), s.penetration_m)

    # -- master link ------------------------------------------------------------------------------------
    @property
    def conn(self) -> Peer | None:
        """The master's link, if one is connected."""
        return self.links.master

    def _drop_link(self) -> None:
        if self.links.master is not None:
            self.links.drop(self.links.master)

    def _send(self, kind: str, /, **payload: Any) -> bool:
        """Answer the peer being served (the master otherwise); never blocks."""
        peer = self.current or self.links.master
        return peer is not None and self.links.send(peer, kind, **payload)

    def _on_peer(self, peer: Peer) -> None:
        for msg in self.links.readable(peer):
            self.current = peer
            try:
                self._handle(msg)
            except Exception as exc:  # a bad request is answered, never fatal to the loop
                self._send("error", re=msg.get("seq"), message=f"{type(exc).__name__}: {str(exc)[:300]}")
            finally:
                self.current = None
            if peer not in self.links.peers:
                return

    def _handle(self, msg: Message) -> None:
        from rpsdt_cosim.lab import supervisor_requests

        supervisor_requests.handle(self, msg)

    def start_job(self, job_id: int, kind: str, job: Job) -> None:
        """Begin a job; its first motion starts on the next robot datagram (or the held one, now)."""
        self.job, self.job_id, self.job_kind = job, job_id, kind
        self.last_rsi = time.monotonic()
        self._advance_job(None)
        if self.motion is not None and self.held is not None:
            self._tick(self.held)

    def configure(self, parts: EmulatedTransfer, clock: str, silence_s: float, epoch: bytes | None) -> None:
        """A new test: its parts and clock, and (``epoch``) the UDP keys; the peers are pinned next."""
        self.parts, self.ps, self.clock, self.silence_s = parts, PseudostepState(parts), clock, silence_s
        self.specs = layout(parts)
        self.codecs = {c.protocol: codec(c.protocol) for c in self.specs}
        self.assembler = CycleAssembler(self.specs, parts.cfg.n_joints)
        self.peers, self.sensor_addr = {}, None
        self.held, self.stop_message = None, ""
        self.tracker = SampleTracker()
        sec = self._secret
        self.openers = {c.protocol: DatagramOpener(udp_key(sec, epoch, f"{c.protocol}-robot")) if epoch else None
                        for c in self.specs}
        self.sealers = {c.protocol: DatagramSealer(udp_key(sec, epoch, f"{c.protocol}-pc")) if epoch else None
                        for c in self.specs}
        self.ft_open = DatagramOpener(udp_key(sec, epoch, "ft")) if epoch is not None else None

    def pin(self, robot: tuple[str, int] | None, sensor: tuple[str, int], egm: tuple[str, int] | None = None) -> None:
        """Accept RSI datagrams from ``robot``, EGM ones from ``egm`` and F/T samples from ``sensor`` only."""
        used = {c.protocol for c in self.specs}  # a channel this test has no robot for stays unpinned
        self.peers = {p: a for p, a in (("rsi", robot), ("egm", egm)) if p in used}
        self.sensor_addr = sensor
        missing = [c.protocol.upper() for c in self.specs if self.peers.get(c.protocol) is None]
        if missing:
            raise ValueError(f"pin: no address for the {', '.join(missing)} channel this scenario's robots need")

    def status(self) -> dict[str, Any]:
        ps = self.ps
        return {"sslc_state": ps.parts.sslc.current.value if ps else "unconfigured", "stop_message": self.stop_message,
                "lab_time_s": ps.lab_time_s if ps else 0.0, "job": self.job_id, "sensor": self.tracker.stats(),
                "summary": lab_parts.summary(ps.parts) if ps else {}, **self.stats, **self.ports}


def pose_from(values: list[float]) -> Pose:
    """A pose from ``[x, y, z, qw, qx, qy, qz]``."""
    return Pose.from_list(values)
