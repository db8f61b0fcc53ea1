"""Starting and stopping the lab processes, and their entry points.

``python -m rpsdt_cosim.lab.processes supervisor --host H --port P --rsi-port R --sensor-port S``
and ``... robot --host H --port C`` read the session's secret (hex, one line) from stdin, then serve until
a ``shutdown`` request; each prints one line ``READY {"port": ..}`` with the ports it bound (0 asks the
system for free ones) and nothing after.  A host other than loopback is refused unless
``--allow-remote`` is given (the links are authenticated either way).  :class:`LabProcesses` starts
the pair as child processes and stops them (a ``shutdown`` request first, then terminate, then kill,
each bounded in time, only ever by the child's own pid).  ``lab up`` writes a session file (mode 0600:
it holds the secret) with the addresses and, for each process, its pid, start time and command line;
``lab down`` signals a pid only if the process still has that start time and command line, so a
reused pid is never hit.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab.auth import check_private, new_secret, secret_from_hex, write_private
from rpsdt_cosim.scenario.transfer_tables import LabAddresses as LabAddresses
from rpsdt_cosim.scenario.transfer_tables import is_loopback as is_loopback

MODULE = "rpsdt_cosim.lab.processes"
START_TIMEOUT_S = 30.0


def _spawn(args: list[str], detach: bool, secret: bytes) -> tuple[subprocess.Popen[bytes], dict[str, Any]]:
    proc = subprocess.Popen([sys.executable, "-m", MODULE, *args], stdout=subprocess.PIPE,
                            stdin=subprocess.PIPE, start_new_session=detach)
    assert proc.stdout is not None and proc.stdin is not None
    with contextlib.suppress(OSError):  # the secret by pipe: never on a command line
        proc.stdin.write(secret.hex().encode() + b"\n")
        proc.stdin.close()
    deadline, line = time.monotonic() + START_TIMEOUT_S, b""
    while time.monotonic() < deadline and not line.endswith(b"\n"):
        ready, _, _ = select.select([proc.stdout], [], [], 0.1)
        if ready:
            chunk = os.read(proc.stdout.fileno(), 4096)
            if not chunk:
                break
            line += chunk
    proc.stdout.close()
    if not line.startswith(b"READY "):
        _terminate(proc.pid, proc)
        raise TransferError(f"lab process '{args[0]}' did not start within {START_TIMEOUT_S} s "
                            f"(exit code {proc.poll()}, said {line[:200]!r})")
    ports: dict[str, Any] = json.loads(line[6:])
    return proc, ports


def _alive(pid: int, proc: subprocess.Popen[bytes] | None) -> bool:
    if proc is not None:
        return proc.poll() is None
    with contextlib.suppress(ChildProcessError):  # our own child (lab up and down in one process): reap it
        if os.waitpid(pid, os.WNOHANG)[0] == pid:
            return False
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def _terminate(pid: int, proc: subprocess.Popen[bytes] | None, timeout_s: float = 3.0,
               expected: tuple[str, dict[str, Any] | None] | None = None) -> None:
    """Stop one process we started: SIGTERM, then SIGKILL after ``timeout_s``.

    Without ``proc`` (a session's process, not our child) each signal goes only while ``expected``
    (role, identity) still describes the pid.
    """
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if not _alive(pid, proc):
            return
        if proc is None and expected is not None and not is_lab_process(pid, *expected):
            return
        try:
            os.kill(pid, sig)
        except OSError:
            return
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and _alive(pid, proc):
            time.sleep(0.02)
    if proc is not None:
        proc.wait(timeout=timeout_s)


class LabProcesses:
    """The supervisory process and the robot-controller emulator, started as children of this process."""

    def __init__(self, addresses: LabAddresses, detach: bool = False, secret: bytes | None = None,
                 allow_remote: bool = False) -> None:
        a = addresses
        self.secret = secret or new_secret()
        remote = ["--allow-remote"] if allow_remote else []
        self.supervisor, sup_ports = _spawn(["supervisor", "--host", a.host, "--port", str(a.supervisor_port),
                                             "--rsi-port", str(a.rsi_port), "--sensor-port", str(a.sensor_port),
                                             "--egm-port", str(a.egm_port), *remote], detach, self.secret)
        try:
            self.robot, robot_ports = _spawn(["robot", "--host", a.host, "--port", str(a.robot_port), *remote],
                                             detach, self.secret)
        except TransferError:
            _terminate(self.supervisor.pid, self.supervisor)
            raise
        self.addresses = LabAddresses(a.host, int(sup_ports["port"]), int(sup_ports["rsi_port"]),
                                      int(sup_ports["sensor_port"]), int(robot_ports["port"]),
                                      int(sup_ports["egm_port"]))

    @property
    def pids(self) -> dict[str, int]:
        return {"supervisor": self.supervisor.pid, "robot": self.robot.pid}

    def stop(self) -> None:
        """Ask both to shut down, then make sure they are gone; safe to call twice."""
        stop_session(self.addresses, self.secret, self.pids, {"supervisor": self.supervisor, "robot": self.robot})


def identity(pid: int) -> dict[str, Any] | None:
    """A process's start time (clock ticks after boot) and command line from /proc; None if gone."""
    try:
        stat_text = Path(f"/proc/{pid}/stat").read_text()
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return None
    fields = stat_text[stat_text.rindex(")") + 2 :].split()  # after "pid (comm) "; comm may hold spaces
    return {"start_ticks": int(fields[19]), "cmdline": [a.decode(errors="replace") for a in cmdline.split(b"\0") if a]}


def is_lab_process(pid: int, role: str, expected: dict[str, Any] | None) -> bool:
    """True if ``pid`` is still the lab ``role`` process recorded (same start time and command line)."""
    now = identity(pid)
    if now is None or MODULE not in now["cmdline"] or role not in now["cmdline"]:
        return False
    return expected is None or now == expected


def stop_session(addresses: LabAddresses, secret: bytes, pids: dict[str, int],
                 procs: dict[str, subprocess.Popen[bytes]] | None = None,
                 identities: dict[str, dict[str, Any]] | None = None) -> list[str]:
    """Shut down a session's processes: a ``shutdown`` request each, then by pid if still alive.

    A process not started here (``procs``) is signalled only while it is still the one recorded in
    ``identities``; returns the notes on those that were not (for ``lab down`` to print).
    """
    from rpsdt_cosim.lab.framing import Channel

    notes: list[str] = []
    for role, port in (("supervisor", addresses.supervisor_port), ("robot", addresses.robot_port)):
        proc = (procs or {}).get(role)
        pid = pids[role]
        if not _alive(pid, proc):
            continue
        try:
            ch = Channel.connect(addresses.host, port, secret, timeout_s=1.0)
            ch.request("shutdown", timeout_s=2.0)
            ch.close()
        except (TransferError, TimeoutError, OSError):
            pass
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and _alive(pid, proc):
            time.sleep(0.02)
        if proc is None and _alive(pid, None) and not is_lab_process(pid, role, (identities or {}).get(role)):
            notes.append(f"pid {pid} is no longer the lab's {role} (another start time or command line): "
                         "not signalled")
            continue
        _terminate(pid, proc, expected=(role, (identities or {}).get(role)))
    return notes


@dataclass
class Session:
    """What a session file holds."""

    addresses: LabAddresses
    secret: bytes
    pids: dict[str, int]
    identities: dict[str, dict[str, Any]] = field(default_factory=dict)


def write_session(path: Path, processes: LabProcesses) -> None:
    """The session file ``lab down`` and ``autostart = false`` scenarios read (mode 0600)."""
    procs = {role: {"pid": pid, **(identity(pid) or {})} for role, pid in processes.pids.items()}
    write_private(path, json.dumps({"version": 1, "addresses": asdict(processes.addresses),
                                    "secret": processes.secret.hex(), "processes": procs}, indent=2))


def read_session(path: Path) -> Session:
    """A session file; a ``TransferError`` that names the file if there is none or it is malformed."""
    hint = "start one with 'rpsdt-cosim lab up' (or stop its processes by hand)"
    try:
        check_private(path)
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)[:120]
        raise TransferError(f"no readable lab session at {path} ({why}): {hint}") from None
    try:
        addresses = LabAddresses(**data["addresses"])
        procs = data["processes"]
        pids = {role: int(procs[role]["pid"]) for role in ("supervisor", "robot")}
        identities = {role: {k: procs[role][k] for k in ("start_ticks", "cmdline")} for role in pids}
        ports = [addresses.supervisor_port, addresses.rsi_port, addresses.sensor_port, addresses.robot_port]
        ports += [addresses.egm_port] if addresses.egm_port != 0 else []  # 0: a session from before EGM
        if not isinstance(addresses.host, str) or not all(type(p) is int and 0 < p < 65536 for p in ports):
            raise ValueError("bad host or port")
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise TransferError(f"lab session file {path} is malformed ({type(exc).__name__}: {str(exc)[:80]}): "
                            f"{hint}") from None
    return Session(addresses, secret_from_hex(data.get("secret"), f"lab session file {path}"), pids, identities)


def _serve(argv: Sequence[str]) -> int:
    parser = argparse.ArgumentParser(prog="rpsdt-cosim-lab-process")
    parser.add_argument("role", choices=("supervisor", "robot"))
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--rsi-port", type=int, default=0)
    parser.add_argument("--sensor-port", type=int, default=0)
    parser.add_argument("--egm-port", type=int, default=0)
    parser.add_argument("--allow-remote", action="store_true")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C in the master's terminal is the master's
    if not (is_loopback(args.host) or args.allow_remote):
        print(f"lab {args.role}: refusing to listen on {args.host}: not loopback (allow_remote = true to ask)",
              file=sys.stderr)
        return 2
    try:
        secret = secret_from_hex(sys.stdin.readline(200).strip(), f"lab {args.role}: stdin")
    except TransferError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.role == "supervisor":
        from rpsdt_cosim.lab.supervisor import Supervisor

        sup = Supervisor(secret, args.host, args.port, args.rsi_port, args.sensor_port, args.egm_port)
        _ready(sup.ports)
        sup.serve_forever()
    else:
        from rpsdt_cosim.lab.robot_control import ControlServer

        srv = ControlServer(args.host, args.port, secret)
        _ready({"port": srv.port})
        srv.serve_forever()
    return 0


def _ready(ports: dict[str, int]) -> None:
    sys.stdout.write("READY " + json.dumps(ports) + "\n")
    sys.stdout.flush()
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the parent closed its end of the pipe


if __name__ == "__main__":
    raise SystemExit(_serve(sys.argv[1:]))
