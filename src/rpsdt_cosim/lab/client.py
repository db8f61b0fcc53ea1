"""``LabTransfer``: the ``TransferSystem`` of lab mode, the master's end of the networked architecture.

The master talks to the supervisory process only, over one event-based TCP link: a trial pose goes out,
the measurement comes back when the robot has moved, settled and measured.  If the link drops while a
pseudostep is under way, the robot goes on and then holds; the master reconnects (for up to
``reconnect_timeout_s``) and asks to ``resume`` the trial by id: it gets the stored result, or the
result when the motion is done, or (if the supervisor never saw it) sends the trial again.  So a
pseudostep is neither lost nor run twice.  A supervisor that does not come back is a ``TransferError``
that says where it was and what the robot did (its RSI watchdog stops it).

With ``autostart`` (the default) the processes are started here, with a fresh secret, and stopped by
``close``; without it, ``LabTransfer`` connects to a session started by ``rpsdt-cosim lab up`` and takes
the secret (and any port the scenario leaves 0) from its session file ``session`` (or to a real cell:
then ``robot_emulator = false``, the supervisor's RSI port is the one the controller's RSI configuration
names, and ``robot_rsi_addr`` / ``sensor_addr`` pin where the controller's and the sensor's datagrams
come from).  Every ``configure`` carries a new random epoch, the root of that test's UDP keys.
"""

from __future__ import annotations

import random
import socket
import time
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import SafetyStop, TransferError
from rpsdt_cosim.lab.auth import new_nonce
from rpsdt_cosim.lab.framing import Channel, LinkClosed, Message
from rpsdt_cosim.lab.parts import scenario_digest
from rpsdt_cosim.lab.processes import LabAddresses, LabProcesses, read_session
from rpsdt_cosim.lab.wire import daq_from_dict
from rpsdt_cosim.scenario.model import Scenario
from rpsdt_cosim.scenario.transfer_tables import LabOptions as LabOptions  # [transfer.lab], read at load
from rpsdt_cosim.transfer.protocol import DaqReading, TrialDemand

#: Wall time the stepped robot emulator waits for an RSI reply before counting it late (s): the stepped
#: clock is not wall time, so this is only the watchdog's reach, with a margin for a loaded machine
#: (a scheduler delay of 100 ms must not become a late cycle and change the results).
STEPPED_REPLY_TIMEOUT_S = 1.0


class LabTransfer:
    """The lab over the network behind the ``TransferSystem`` protocol (see module docstring)."""

    def __init__(self, sc: Scenario, options: LabOptions | None = None) -> None:
        self.sc = sc
        self.options = options or LabOptions.from_scenario(sc)
        self.processes: LabProcesses | None = None
        self.addresses = self.options.addresses
        self.sup: Channel | None = None
        self.robot: Channel | None = None
        self._daq: DaqReading | None = None
        self._lab_time_s = 0.0
        self._next_id = random.SystemRandom().randrange(1 << 30) << 16  # ids unique across master runs
        self.secret = b""
        self._epoch = b""
        self.step_wall_s: list[float] = []

    # -- links ------------------------------------------------------------------------------------------
    def _connect_supervisor(self) -> Channel:
        a = self.addresses
        return Channel.connect(a.host, a.supervisor_port, self.secret)

    def _configure_message(self) -> dict[str, Any]:
        path = self.sc.path.resolve()
        return {"scenario": str(path), "scenario_sha256": scenario_digest(path), "overrides": list(self.sc.overrides),
                "epoch": self._epoch.hex()}

    def _find_session(self) -> None:
        o = self.options
        sess = read_session(Path(o.session))
        self.secret = sess.secret
        mine, theirs = self.addresses, sess.addresses
        self.addresses = LabAddresses(mine.host, *(getattr(mine, f) or getattr(theirs, f) for f in
                                                   ("supervisor_port", "rsi_port", "sensor_port", "robot_port",
                                                    "egm_port")))

    def setup(self) -> None:
        """Start (or find) the processes, configure both, pin the UDP peers, then start the robot's cycle."""
        o = self.options
        if o.autostart:
            self.processes = LabProcesses(o.addresses, allow_remote=o.allow_remote)
            self.addresses, self.secret = self.processes.addresses, self.processes.secret
        else:
            self._find_session()
        a = self.addresses
        self._epoch = new_nonce()
        self.sup = self._connect_supervisor()
        msg = self._configure_message()
        if not o.robot_emulator:  # a real cell: no seal on RSI or the sensor stream, only the pinned addresses
            msg.pop("epoch")
            rsi, egm, sensor = (_split_addr(v) for v in (o.robot_rsi_addr, o.robot_egm_addr, o.sensor_addr))
            if (rsi is None and egm is None) or sensor is None:
                raise TransferError("transfer.lab.robot_emulator = false needs transfer.lab.sensor_addr and "
                                    "robot_rsi_addr (the KUKA) and/or robot_egm_addr (the ABB): 'host:port' the "
                                    "controllers' and the sensor's datagrams come from")
            msg.update(rsi_peer=list(rsi) if rsi else None, egm_peer=list(egm) if egm else None,
                       sensor_peer=list(sensor))
        reply = self.sup.request("configure", timeout_s=60.0, clock=o.clock, silence_s=self._silence_s(), **msg)
        if o.robot_emulator:
            reply_timeout_s = o.reply_timeout_s or self._default_reply_timeout(float(reply["cycle_s"]))
            self.robot = Channel.connect(a.host, a.robot_port, self.secret)
            to_rsi, to_sensor = self._udp_route([a.host, int(reply["rsi_port"])], [a.host, int(reply["sensor_port"])])
            to_egm = self._egm_route([a.host, int(reply["egm_port"])])
            sources = self.robot.request("configure", timeout_s=60.0, rsi_addr=to_rsi, sensor_addr=to_sensor,
                                         egm_addr=to_egm,
                                         clock=o.clock, time_scale=o.time_scale,
                                         watchdog_late_cycles=o.watchdog_late_cycles,
                                         reply_timeout_s=reply_timeout_s, start=False, **msg)
            rsi_peer, sensor_peer = self._udp_sources(sources["rsi_peer"], sources["sensor_peer"])
            self.sup.request("pin", rsi_peer=rsi_peer, sensor_peer=sensor_peer,
                             egm_peer=self._egm_source(sources["egm_peer"]))
            self.robot.request("start")

    def _udp_route(self, rsi: list[Any], sensor: list[Any]) -> tuple[list[Any], list[Any]]:
        """Where the robot emulator sends its RSI and F/T datagrams: the supervisor's ports (a test's
        on-path relay overrides this and :meth:`_udp_sources`)."""
        return rsi, sensor

    def _udp_sources(self, rsi: list[Any], sensor: list[Any]) -> tuple[list[Any], list[Any]]:
        """The addresses the supervisor pins: where the robot's datagrams come from."""
        return rsi, sensor

    def _egm_route(self, egm: list[Any]) -> list[Any]:
        """Where the robot emulator sends its EGM datagrams (a test's relay overrides this and the next)."""
        return egm

    def _egm_source(self, egm: list[Any]) -> list[Any]:
        """The address the supervisor pins for EGM."""
        return egm

    def _silence_s(self) -> float:
        # The supervisor's RSI-silence fault must not fire while the robot is only waiting out a late
        # reply: a stepped robot sends at least once per reply timeout.
        o = self.options
        if o.silence_s > 0.0:
            return o.silence_s
        return 0.5 if o.clock == "paced" else 5.0 * (o.reply_timeout_s or STEPPED_REPLY_TIMEOUT_S)

    def _default_reply_timeout(self, cycle_s: float) -> float:
        # A paced robot needs its reply within the cycle. A stepped one's cycle is not wall time, so a
        # busy machine (a scheduler delay of a few 10 ms) must not count as a late RSI reply.
        return cycle_s if self.options.clock == "paced" else STEPPED_REPLY_TIMEOUT_S

    def close(self) -> None:
        for ch in (self.sup, self.robot):
            if ch is not None:
                ch.close()
        self.sup = self.robot = None
        if self.processes is not None:
            self.processes.stop()
            self.processes = None

    def _reconnect(self, why: str) -> Channel:
        if self.sup is not None:
            self.sup.close()
        self.sup = None
        deadline = time.monotonic() + self.options.reconnect_timeout_s
        last = why
        while time.monotonic() < deadline:
            proc = self.processes.supervisor if self.processes is not None else None
            if proc is not None and proc.poll() is not None:
                last = f"the supervisory process (pid {proc.pid}) exited with code {proc.returncode}"
                break
            try:
                self.sup = self._connect_supervisor()
                return self.sup
            except LinkClosed as exc:
                last = str(exc)
                time.sleep(0.05)
        a = self.addresses
        raise TransferError(
            f"supervisory process at {a.host}:{a.supervisor_port} is gone ({last}; retried for "
            f"{self.options.reconnect_timeout_s} s after: {why}). The robot's RSI watchdog stops it; check "
            "'rpsdt-cosim lab down' / 'lab up' and resume the run from its last checkpoint.")

    def _job(self, kind: str, **payload: Any) -> Message:
        """Run one job on the supervisor to its result, across dropped links; raise on its error."""
        self._next_id += 1
        job_id = self._next_id
        t0 = time.monotonic()
        deadline = t0 + self.options.step_timeout_s
        ch = self.sup or self._reconnect("no link")
        ch.send(kind, id=job_id, **payload)
        while True:
            try:
                msg = ch.recv(max(deadline - time.monotonic(), 1e-3))
            except TimeoutError as exc:
                raise TransferError(f"'{kind}' {job_id} got no result within {self.options.step_timeout_s} s "
                                    "(transfer.lab.step_timeout_s)") from exc
            except LinkClosed as exc:
                ch = self._reconnect(str(exc))
                ch.send("resume", id=job_id)
                continue
            if msg.get("id") != job_id:
                continue
            if msg["type"] == "unknown":  # the supervisor never saw it: repeat the pseudostep
                ch.send(kind, id=job_id, **payload)
            elif msg["type"] == "result":
                self.step_wall_s.append(time.monotonic() - t0)
                return msg
            elif msg["type"] == "error":
                error = SafetyStop if msg.get("kind") == "safety_stop" else TransferError
                raise error(str(msg.get("message")))

    # -- protocol ---------------------------------------------------------------------------------------
    def set_trial(self, demand: TrialDemand) -> None:
        result = self._job("trial", pose=demand.pose_a_b_sim.to_list(), index=demand.index,
                           sim_time_s=demand.sim_time_s)
        self._daq = daq_from_dict(result)
        self._lab_time_s += self._daq.lab_time_s

    def get_daq(self) -> DaqReading:
        if self._daq is None:
            raise TransferError("get_daq() before any set_trial()")
        return self._daq

    def end_contact_phase(self) -> float:
        lab = float(self._job("end_contact_phase")["lab_time_s"])
        self._lab_time_s += lab
        return lab

    @property
    def lab_time_s(self) -> float:
        return self._lab_time_s

    def status(self) -> dict[str, Any]:
        """Both processes' status: SSLC state, counters of every link."""
        out: dict[str, Any] = {}
        if self.sup is not None:
            out["supervisor"] = self.sup.request("status")
        if self.robot is not None:
            out["robot"] = self.robot.request("status")
        return out

    def state(self) -> dict[str, Any]:
        ch = self.sup or self._reconnect("state()")
        snap: dict[str, Any] = {"lab_time_s": self._lab_time_s, "supervisor": ch.request("state")["state"]}
        if self.robot is not None:
            snap["robot"] = self.robot.request("state")["state"]
        return snap

    def restore(self, state: dict[str, Any]) -> None:
        ch = self.sup or self._reconnect("restore()")
        ch.request("restore", state=state["supervisor"])
        if self.robot is not None and "robot" in state:
            self.robot.request("restore", state=state["robot"])
        self._lab_time_s = float(state["lab_time_s"])


def _split_addr(text: str) -> tuple[str, int] | None:
    """``host:port`` as a numeric address (the form a datagram's source takes), or None."""
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        return None
    try:
        return socket.gethostbyname(host), int(port)
    except OSError:
        return None
