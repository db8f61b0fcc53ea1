"""Lab mode end to end on loopback: the drop test through the real protocol gives the in-process
emulation's results, and every fault keeps the test safe and its data complete."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from pathlib import Path

import pytest

from conftest import SCENARIO, MakeLab, demands, emulated, run_trials
from rpsdt_cosim.errors import SafetyStop, TransferError
from rpsdt_cosim.lab.client import LabTransfer
from rpsdt_cosim.runner import run_scenario
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.transfer.protocol import DaqReading

#: Lab force agreement (N): the sensor's averaged noise is 0.02 N; a different subset of samples or a
#: few lost feed-forward cycles may move the mean by a few of those.
NOISE_N = 0.1
#: Wall-clock faults: a reply later than REPLY_TIMEOUT_S counts late, an injected delay is three times
#: that, and an ordinary reply on a loaded 2-core machine comes far within it (these tests are marked
#: ``wallclock``; the others run on the stepped clock, where wall time changes no result).
REPLY_TIMEOUT_S = 0.5
DELAY_S = 3 * REPLY_TIMEOUT_S


def _assert_same(lab: list[DaqReading], ref: list[DaqReading], tol_n: float = NOISE_N) -> None:
    assert len(lab) == len(ref)
    for a, b in zip(lab, ref, strict=True):
        assert abs(a.wrench_sensor_lab.force_n[2] - b.wrench_sensor_lab.force_n[2]) < tol_n
        assert abs(a.penetration_lab_m - b.penetration_lab_m) < 2e-6
        assert a.tracking_error_m < 50e-6 and a.sslc_state == b.sslc_state == "holding"


def test_droptest_in_lab_mode_matches_in_process_emulation(tmp_path: Path, droptest_fmu: Path) -> None:
    short = ["run.stop_time_s=0.2", "steps.h_c=1e-3"]
    results = {}
    for kind in ("emulated", "lab"):
        sc = load_scenario(SCENARIO, [*short, f"transfer.kind={kind}", "transfer.errors.enabled=false"])
        t0 = time.perf_counter()
        outcome = run_scenario(sc, tmp_path / kind, figures=False, progress=False)
        wall = time.perf_counter() - t0
        assert outcome.status == "completed", outcome.message
        results[kind] = outcome.summary
        print(f"\n{kind}: {outcome.summary['n_pseudo_steps']} pseudosteps in {wall:.2f} s wall "
              f"({wall / outcome.summary['n_pseudo_steps'] * 1e3:.1f} ms per pseudostep, start-up included)")
    emu, lab = results["emulated"], results["lab"]
    assert lab["n_pseudo_steps"] == emu["n_pseudo_steps"] > 10
    assert lab["peak_contact_force_n"] == pytest.approx(emu["peak_contact_force_n"], abs=NOISE_N)
    assert lab["estimated_lab_time_s"] == pytest.approx(emu["estimated_lab_time_s"], abs=1e-9)
    assert lab["max_tracking_error_m"] == pytest.approx(emu["max_tracking_error_m"], abs=1e-7)


def test_trials_match_and_time_per_pseudostep(make_lab: MakeLab) -> None:
    ref_tr = emulated()
    t0 = time.perf_counter()
    ref = run_trials(ref_tr)
    t_emu = (time.perf_counter() - t0) / len(ref)
    lab = make_lab()
    got = run_trials(lab)
    _assert_same(got, ref)
    t_lab = sum(lab.step_wall_s) / len(lab.step_wall_s)
    print(f"\nper pseudostep (t_exc + t_s = 3 s lab, 250 cycles): in-process {t_emu * 1e3:.1f} ms, "
          f"lab mode (stepped clock, loopback) {t_lab * 1e3:.1f} ms")


def test_force_limit_in_the_stream_stops_the_robot_within_one_sample(make_lab: MakeLab) -> None:
    limit = ["transfer.sslc.max_force_n=40"]
    with pytest.raises(SafetyStop) as ref_stop:
        run_trials(emulated(*limit))
    lab = make_lab(*limit)
    with pytest.raises(SafetyStop) as lab_stop:
        run_trials(lab)
    # The same sample, the same value, the same lab time: the verdict after "safe stop at ...: ".
    assert lab_stop.value.args[0].split(": ", 1)[1] == ref_stop.value.args[0].split(": ", 1)[1]
    status = lab.status()
    deadline = time.monotonic() + 30.0  # the robot's thread may still be braking when the master hears
    while status["robot"]["active"] and time.monotonic() < deadline:
        time.sleep(0.05)
        status = lab.status()
    sup, robot = status["supervisor"], status["robot"]
    assert sup["sslc_state"] == "safe_stop" and not robot["active"]
    # The robot ran no cycle after the one that carried the offending sample; the samples it sent after
    # that one are the rest of the same cycle's burst (12 per cycle at 1 kHz, 12 ms).
    assert robot["stop_ipoc"] == sup["stop_ipoc"]
    assert 0 <= robot["sensor_seq"] - sup["stop_sample_seq"] < 12
    assert robot["v_rad_s"] == [0.0] * 6


def test_sensor_stream_loss_and_reordering(make_lab: MakeLab) -> None:
    ref = run_trials(emulated())
    lab = make_lab()
    assert lab.robot is not None
    lab.robot.request("inject", sensor_loss=0.2, sensor_reorder=0.2, seed=3)
    got = run_trials(lab)
    _assert_same(got, ref)
    sensor = lab.status()["supervisor"]["sensor"]
    assert sensor["lost"] > 1000 and sensor["reordered"] > 1000
    assert sensor["lost"] == lab.status()["robot"]["samples_dropped"]


def test_junk_on_the_supervisor_ports_is_counted_and_dropped(make_lab: MakeLab) -> None:
    ref = run_trials(emulated())
    lab = make_lab()
    st = lab.status()["supervisor"]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as junk:
        for data in (b"<Rob><RIst", b'<!DOCTYPE r [<!ENTITY x "y">]><Rob>&x;</Rob>', b"z" * 9000):
            junk.sendto(data, ("127.0.0.1", st["rsi_port"]))
        junk.sendto(b"FT" + b"\x00" * 10, ("127.0.0.1", st["sensor_port"]))
        junk.sendto(b"\x0a\x02\x10\x00", ("127.0.0.1", st["egm_port"]))  # no ABB here: nobody is pinned
        _assert_same(run_trials(lab), ref)
    st = lab.status()["supervisor"]
    # Not from the pinned robot and sensor addresses: refused before any parsing.
    assert st["rsi_foreign"] == 3 and st["sensor_foreign"] == 1 and st["rsi_malformed"] == 0
    assert st["egm_foreign"] == 1 and st["egm_received"] == 0


@pytest.mark.wallclock
def test_late_replies_below_the_watchdog_are_survived(make_lab: MakeLab) -> None:
    ref = run_trials(emulated())
    lab = make_lab("transfer.lab.watchdog_late_cycles=5", f"transfer.lab.reply_timeout_s={REPLY_TIMEOUT_S}")
    assert lab.sup is not None
    lab.sup.request("inject", reply_delay_s=DELAY_S, delay_cycles=4)
    got = run_trials(lab)
    _assert_same(got, ref, tol_n=0.5)  # four feed-forward cycles lost, compensated while settling
    robot = lab.status()["robot"]
    # The first delayed reply may answer a held cycle (the robot waits under Hold) and then is in time,
    # depending on where the injection lands: 3 or 4 late cycles, always below the watchdog's 5.
    assert robot["late_total"] in (3, 4) and robot["active"]


@pytest.mark.wallclock
def test_late_replies_past_the_watchdog_stop_the_robot_and_fault_the_sslc(make_lab: MakeLab) -> None:
    lab = make_lab("transfer.lab.watchdog_late_cycles=5", f"transfer.lab.reply_timeout_s={REPLY_TIMEOUT_S}")
    assert lab.sup is not None
    lab.sup.request("inject", reply_delay_s=DELAY_S, delay_cycles=20)
    with pytest.raises(TransferError, match="RSI link lost"):
        lab.set_trial(demands()[0])
    status = lab.status()
    assert status["supervisor"]["sslc_state"] == "fault"
    robot = status["robot"]
    assert not robot["active"] and "watchdog" in robot["stop_reason"] and robot["late_total"] == 5


def test_dropped_master_link_resumes_the_pseudostep(make_lab: MakeLab) -> None:
    ref = run_trials(emulated())
    lab = make_lab()
    assert lab.sup is not None
    lab.sup.request("inject", drop_link_after_trials=2)
    got = run_trials(lab)
    _assert_same(got, ref)
    assert lab.status()["supervisor"]["link_drops"] == 2
    # Resumed, not repeated: the lab time is the in-process one to the cycle.
    assert lab.lab_time_s == pytest.approx(sum(r.lab_time_s for r in ref), abs=1e-9)


@pytest.mark.wallclock
def test_a_dead_supervisor_is_a_clear_error_and_the_robot_stops(make_lab: MakeLab) -> None:
    lab = make_lab("transfer.lab.reconnect_timeout_s=1.0", f"transfer.lab.reply_timeout_s={REPLY_TIMEOUT_S}")
    assert lab.processes is not None
    pid = lab.processes.supervisor.pid
    killer = threading.Timer(0.05, os.kill, (pid, signal.SIGKILL))  # our own child, by its pid
    killer.start()
    try:
        with pytest.raises(TransferError, match=r"supervisory process .* is gone"):
            run_trials(lab)
    finally:
        killer.cancel()
    assert lab.robot is not None
    deadline = time.monotonic() + 30.0  # 5 late replies of REPLY_TIMEOUT_S each; the margin is for load
    while (robot := lab.robot.request("status"))["active"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not robot["active"] and "watchdog" in robot["stop_reason"]


def _listening_addresses(pid: int) -> set[str]:
    """Local addresses of every TCP listener and UDP socket the process holds (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for table in ("tcp", "udp", "tcp6", "udp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cols = line.split()
            if cols[9] in inodes and (table.startswith("udp") or cols[3] == "0A"):
                found.add(cols[1].split(":")[0])
    return found


def test_nothing_listens_beyond_loopback_by_default(make_lab: MakeLab) -> None:
    lab: LabTransfer = make_lab()
    assert lab.processes is not None
    for pid in lab.processes.pids.values():
        addresses = _listening_addresses(pid)
        assert addresses and addresses <= {"0100007F"}, addresses  # 127.0.0.1, little-endian hex


def test_lab_up_and_down_manage_a_session(tmp_path: Path, make_lab: MakeLab) -> None:
    from rpsdt_cosim.cli import main
    from rpsdt_cosim.lab.processes import read_session

    session = tmp_path / "lab.json"
    ports = ["transfer.lab.supervisor_port=30290", "transfer.lab.rsi_port=30291", "transfer.lab.sensor_port=30292",
             "transfer.lab.robot_port=30293"]
    sets = [x for p in ports for x in ("--set", p)]
    assert main(["lab", "up", str(SCENARIO), "--session", str(session), *sets]) == 0
    try:
        sess = read_session(session)
        addresses, pids = sess.addresses, sess.pids
        assert addresses.supervisor_port == 30290 and addresses.host == "127.0.0.1"
        assert session.stat().st_mode & 0o777 == 0o600  # it holds the secret
        lab = make_lab("transfer.lab.autostart=false", f"transfer.lab.session={session}", *ports)
        assert lab.processes is None
        lab.set_trial(demands()[0])
        assert lab.get_daq().sslc_state == "holding"
        lab.close()
    finally:
        assert main(["lab", "down", "--session", str(session)]) == 0
    assert not session.exists()
    for pid in pids.values():
        with pytest.raises(OSError):
            os.kill(pid, 0)
