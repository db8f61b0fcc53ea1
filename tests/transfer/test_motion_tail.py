"""A motion's sensor stream, SSLC suspects and joint loads in one compiled call (``transfer.motion_tail``)
against the numpy path it replaces, on the shipped labs with their error budgets on: the drop test (one
robot carrying B, F/T cross-talk and drift) and the AAR (two robots, A's carrier loaded by the reaction,
payloads on the sensor and at both TCPs).

The kernel forms the same sums in the same order; numpy's matrix products may take BLAS's order or fused
multiply-adds, so the torques agree to 1e-12 relative, the stream (rounded to the sensor's counts) to
the bit.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import SafetyStop
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer import emulated_monitors as em
from rpsdt_cosim.transfer import motion_tail
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.motion_tail import SensedMotion
from rpsdt_cosim.transfer.protocol import TrialDemand

pytestmark = pytest.mark.skipif(not kernels.enabled(), reason="the tail is a compiled kernel")

ROOT = Path(__file__).resolve().parents[2]
D = 0.067  # the tennis ball's height (m)
DROP = [Pose([0.0, 0.0, z]) for z in (D + 2e-4, D - 1e-3, D - 3e-3, D - 2e-3)]


def _aar_trials() -> list[Pose]:
    """T_A_B of the AAR's first contact: the probe tip into the 12 o'clock canopy panel, then along it."""
    from tests.transfer.test_fused_probe import _canopy  # the same canopy poses as the fused solve's tests

    return [_canopy(pen, along) for pen, along in ((-2e-3, 0.0), (1e-3, 0.0), (2.5e-3, -2e-3), (2.5e-3, -6e-3))]


def _lab(name: str, overrides: list[str]) -> EmulatedTransfer:
    transfer = build_transfer(load_scenario(ROOT / "scenarios" / name, overrides))
    assert isinstance(transfer, EmulatedTransfer)
    transfer.setup()
    return transfer


def _run(name: str, overrides: list[str], trials: list[Pose], compiled: bool,
         seen: list[SensedMotion]) -> tuple[EmulatedTransfer, list[np.ndarray], str]:
    """Every motion's SensedMotion (into ``seen``), the readings, and the stop message if one came."""
    applies: Callable[[EmulatedTransfer], bool] = motion_tail.applies
    load = em._BatchMonitor._load

    def recording(self: em._BatchMonitor, q: np.ndarray, first: int) -> tuple[tuple[PoseBatch, PoseBatch], object,
                                                                            SensedMotion]:
        out = load(self, q, first)
        seen.append(out[2])
        return out  # type: ignore[return-value]

    motion_tail.applies = (lambda o: applies(o)) if compiled else (lambda o: False)  # type: ignore[assignment]
    em._BatchMonitor._load = recording  # type: ignore[method-assign,assignment]
    transfer, readings, stop = _lab(name, overrides), [], ""
    try:
        for i, pose in enumerate(trials):
            transfer.set_trial(TrialDemand(i, 0.0, pose))
            daq = transfer.get_daq()
            readings.append(np.r_[daq.wrench_b_sim.as_array(), daq.wrench_sensor_lab.as_array()])
    except SafetyStop as exc:
        stop = str(exc)
    finally:
        motion_tail.applies = applies  # type: ignore[assignment]
        em._BatchMonitor._load = load  # type: ignore[method-assign]
    return transfer, readings, stop


def _assert_same(name: str, overrides: list[str], trials: list[Pose]) -> str:
    ref_seen: list[SensedMotion] = []
    got_seen: list[SensedMotion] = []
    ref, ref_readings, ref_stop = _run(name, overrides, trials, False, ref_seen)
    got, got_readings, got_stop = _run(name, overrides, trials, True, got_seen)
    assert got_stop == ref_stop
    assert len(got_seen) == len(ref_seen) > (0 if ref_stop else len(trials))  # and the standoff move
    for want, have in zip(ref_seen, got_seen, strict=True):
        np.testing.assert_array_equal(have.samples, want.samples)
        np.testing.assert_allclose(have.tau, want.tau, rtol=1e-12, atol=1e-12 * float(np.abs(want.tau).max()))
        np.testing.assert_array_equal(have.suspect, want.suspect)
        assert have.over == want.over
    for want_row, have_row in zip(ref_readings, got_readings, strict=True):
        np.testing.assert_array_equal(have_row, want_row)
    assert got.sensor.state().to_dict() == ref.sensor.state().to_dict()
    assert got.sslc.state() == ref.sslc.state()
    np.testing.assert_allclose(got.joint_loads.peak_nm, ref.joint_loads.peak_nm, rtol=1e-12)
    return got_stop


def test_the_drop_tests_tail_is_its_numpy_path() -> None:
    _assert_same("droptest.toml", [], DROP)


def test_the_aars_tail_is_its_numpy_path_with_two_robots_and_payloads() -> None:
    transfer = _lab("aar_12oclock.toml", [])
    imp = transfer.imperfections
    assert imp.payload_sensor is not None and {r.station.carries for r in imp.robots} == {"a", "b"}
    assert all(r.payload_tcp is not None for r in imp.robots)
    _assert_same("aar_12oclock.toml", [], _aar_trials())


def test_samples_near_the_force_limit_go_to_the_sslc_and_stop_it_at_the_same_sample() -> None:
    stop = _assert_same("droptest.toml", ["transfer.sslc.max_force_n=30.0"], DROP)
    assert "force magnitude" in stop


def test_a_joint_over_its_stop_limit_stops_at_the_same_cycle() -> None:
    # A stop fraction so low that gravity alone puts a joint over it in the first cycle of the first motion.
    stop = _assert_same("droptest.toml", ["transfer.sslc.joint_torque_warn_fraction=0.01",
                                          "transfer.sslc.joint_torque_stop_fraction=0.02"], DROP)
    assert "torque" in stop and "A2" in stop
