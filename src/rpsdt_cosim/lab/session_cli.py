"""``rpsdt-cosim lab up|down|status``: lab sessions on fixed ports, started detached and stopped by pid.

Apart from :mod:`.processes` (which starts and stops the processes) so that the processes module does not
depend on the scenario-level options of :mod:`.client`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.lab.client import LabOptions
from rpsdt_cosim.lab.processes import (
    LabAddresses,
    LabProcesses,
    is_lab_process,
    is_loopback,
    read_session,
    stop_session,
    write_session,
)
from rpsdt_cosim.scenario import load_scenario

#: Ports of a ``lab up`` session unless the scenario's ``[transfer.lab]`` names others (49152: KUKA's
#: usual RSI port; 6510: the port ABB's EGM examples give the sensor).  A scenario that uses the session
#: sets ``transfer.lab.autostart = false`` and these.
SESSION_DEFAULTS = LabAddresses("127.0.0.1", 30200, 49152, 30300, 30201, 6510)


def lab_cli(action: str, session: Path, scenario: Path | None, overrides: Sequence[str]) -> int:
    """``rpsdt-cosim lab up|down|status``; returns the exit code."""
    if action == "up":
        addresses, allow_remote = SESSION_DEFAULTS, False
        if scenario is not None:
            opts = LabOptions.from_scenario(load_scenario(scenario, overrides))
            d, allow_remote = SESSION_DEFAULTS, opts.allow_remote
            addresses = LabAddresses(opts.host, opts.supervisor_port or d.supervisor_port, opts.rsi_port or d.rsi_port,
                                     opts.sensor_port or d.sensor_port, opts.robot_port or d.robot_port,
                                     opts.egm_port or d.egm_port)
        if not (is_loopback(addresses.host) or allow_remote):
            raise TransferError(f"lab up: host {addresses.host} is not loopback; set transfer.lab.allow_remote = "
                                "true to listen on it (every link is authenticated with the session's secret)")
        procs = LabProcesses(addresses, detach=True, allow_remote=allow_remote)
        try:
            write_session(session, procs)
        except TransferError:
            procs.stop()
            raise
        a = procs.addresses
        print(f"lab up: supervisor {a.host}:{a.supervisor_port} (RSI udp {a.rsi_port}, EGM udp {a.egm_port}, "
              f"sensor udp {a.sensor_port}), "
              f"robot emulator control {a.host}:{a.robot_port}; pids {procs.pids}; session {session} (mode 0600, "
              "holds the session secret)")
        return 0
    sess = read_session(session)
    if action == "status":
        alive = {role: is_lab_process(pid, role, sess.identities.get(role)) for role, pid in sess.pids.items()}
        print(f"lab session {session}: {sess.addresses} alive {alive}")
        return 0 if all(alive.values()) else 4
    notes = stop_session(sess.addresses, sess.secret, sess.pids, identities=sess.identities)
    session.unlink(missing_ok=True)
    for note in notes:
        print(f"lab down: {note}")
    print(f"lab down: stopped {sess.pids}")
    return 0
