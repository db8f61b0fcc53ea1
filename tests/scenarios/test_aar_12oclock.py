"""The 12 o'clock probe-drogue hit reproduces what the paper reports (Section IV), asserted.

The physics runs with the ideal transfer system (3.5 s of flight; the docking variant 1.2 s); the two-robot
emulated lab is checked on the first contacts in test_aar_emulated_lab below.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rpsdt_cosim.geometry.coupling import BORE_DIAMETER_M
from rpsdt_cosim.geometry.parts import NOZZLE_TIP_DIAMETER_M
from rpsdt_cosim.kinds.aar import WAVE_ONE_WAY_S, WHIP_EARLIEST_S
from rpsdt_cosim.runner import RunOutcome, load_checked, run_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "aar_12oclock.toml"
DOCKING = ROOT / "scenarios" / "aar_12oclock_docking.toml"


def _completed(path: Path, overrides: list[str], out_dir: Path) -> RunOutcome:
    """The scenario run without figures; it must complete."""
    outcome = run_scenario(load_checked(path, overrides), out_dir, figures=False, progress=False)
    assert outcome.status == "completed", outcome.message
    return outcome


@pytest.fixture(scope="module")
def aar(tmp_path_factory: pytest.TempPathFactory) -> RunOutcome:
    return _completed(SCENARIO, ["transfer.kind=ideal", "run.stop_time_s=3.5"], tmp_path_factory.mktemp("aar"))


def test_the_first_swing_peaks_at_a_few_degrees_and_reverses_before_the_receiver_stops(aar: RunOutcome) -> None:
    # Paper: the drogue tips about Y and the rotation reverses at a peak of about 7 deg, through gravity and
    # the aerodynamic moments, then oscillates about the ball joint (measured here: 7.0 deg at 0.42 s, the
    # ball-joint damper being calibrated to it; the next half swing is a fifth of the first).
    s = aar.summary
    assert 4.0 < s["first_swing_peak_deg"] < 12.0 and s["first_swing_reversed"]
    assert s["pitch_oscillation_damped"] and s["pitch_half_swing_ratio"] < 0.5
    assert s["first_contact_time_s"] < s["first_swing_peak_time_s"] < s["receiver_stop_time_s"]
    # The first swing is the largest excursion of the run; what follows is a smaller, damped oscillation.
    assert s["drogue_max_pitch_deg"] == pytest.approx(s["first_swing_peak_deg"])
    history = aar.history
    assert history is not None
    t = history.time_array()
    tip = np.degrees(history.series("hose", "drogue_pitch"))
    tip = tip[0] - tip
    assert float(np.ptp(tip[t > 2.0])) < 0.5 * s["first_swing_peak_deg"]


def test_the_nozzle_slides_into_the_bore_and_the_drogue_aligns_with_the_probe(aar: RunOutcome) -> None:
    s = aar.summary
    assert s["probe_tip_max_depth_m"] > 0.10  # past the entry funnel (x = 0 .. 0.10 m) into the bore
    assert s["probe_axis_angle_end_deg"] < 5.0


@pytest.fixture(scope="module")
def docking(tmp_path_factory: pytest.TempPathFactory) -> RunOutcome:
    return _completed(DOCKING, ["transfer.kind=ideal", "run.stop_time_s=1.2"], tmp_path_factory.mktemp("docking"))


def test_the_docking_variant_latches_and_ends_coupled_on_the_drogue_axis(docking: RunOutcome) -> None:
    from rpsdt_cosim.kinds._aar_docking import COUPLED_MAX_ANGLE_DEG

    s = docking.summary
    assert s["latch_time_s"] is not None and s["latch_time_s"] > s["first_contact_time_s"]
    assert s["latch_time_s"] < s["receiver_stop_time_s"]  # pushed past the rollers while still closing
    assert s["latched"] and s["coupled"]
    assert s["probe_axis_angle_end_deg"] < COUPLED_MAX_ANGLE_DEG
    assert s["probe_tip_max_depth_m"] > s["latch_depth_m"]  # the ball's centre went past the rollers
    # Home on the seat (within the seat's and rollers' compliance), on the axis within the bore's clearance:
    # the ball's centre at most 3 mm off it, the tip a ball radius ahead of the centre, tilted with the probe.
    assert s["probe_tip_end_m"][0] == pytest.approx(s["seat_depth_m"], abs=0.015)
    tilt = math.radians(s["probe_axis_angle_end_deg"])
    clearance = 0.5 * (BORE_DIAMETER_M - NOZZLE_TIP_DIAMETER_M)
    assert s["probe_off_axis_end_m"] < clearance + 0.5 * NOZZLE_TIP_DIAMETER_M * math.sin(tilt) + 1e-4


def test_the_cg_is_first_pushed_forward_as_the_pivot_alone_moves_it_aft_by_a_fraction_of_a_mm(
        aar: RunOutcome) -> None:
    # Paper: the CG first moves in -X as the pivoting aligns drogue and tanker pitch. Pivoting about the
    # joint from the trimmed pitch (2.2 deg) to the tanker's moves the CG, 0.20 m aft of the joint, by
    # -0.20 (1 - cos 2.2 deg) = -0.15 mm; the contact's forward push (the 35.8 deg cone turns 58 % of the
    # normal force forward) moves it by a millimetre first.
    s = aar.summary
    assert s["cg_first_motion_x"] == "+X" and s["cg_first_motion_time_s"] - s["first_contact_time_s"] < 0.05


def test_contact_is_lost_several_times(aar: RunOutcome) -> None:
    assert aar.summary["n_contact_phases"] >= 4
    assert aar.summary["contact_losses"] >= 3


def test_peak_force_does_not_come_on_the_first_contact(aar: RunOutcome) -> None:
    assert aar.summary["peak_contact_phase"] > 1


def test_hose_tension_drops_at_each_contact(aar: RunOutcome) -> None:
    from rpsdt_cosim.report.phases import contact_phases

    history = aar.history
    assert history is not None
    t = history.time_array()
    steady = aar.summary["hose_tension_drum_steady_n"]
    assert aar.summary["hose_tension_drum_min_n"] < 0.5 * steady
    # At the hose end the drop is immediate (at the drum it comes one axial wave later).
    end = history.series("hose", "tension_end")
    checked = 0
    for phase in contact_phases(history)[:6]:
        before = end[np.searchsorted(t, phase.start_s) - 1]
        during = end[(t >= phase.start_s) & (t <= phase.end_s)]
        if before > 100.0:  # a hose already slack cannot drop further
            assert during.min() < before, phase
            checked += 1
    assert checked >= 2


def test_tension_change_reaches_the_drum_at_the_axial_wave_speed(aar: RunOutcome) -> None:
    # The first change at the drum travels as an axial wave, sqrt(EA / mu) = sqrt(1e6 / 4.09) = 494 m/s:
    # about 0.055 s along 27 m (the transverse wave, at sqrt(T / mu) ~ 25 m/s, is checked in
    # tests/models/test_hose_drogue.py with an impulse and its reflection at the drum).
    delay = aar.summary["tension_wave_delay_s"]
    assert delay == pytest.approx(27.0 / np.sqrt(1e6 / 4.09), rel=0.3)


def test_the_whip_is_measured_at_the_drogue_and_the_wave_peak_at_the_drum(aar: RunOutcome) -> None:
    s = aar.summary
    history = aar.history
    assert history is not None
    t = history.time_array()
    wave, whip = t > s["first_contact_time_s"] + WAVE_ONE_WAY_S, t > s["first_contact_time_s"] + WHIP_EARLIEST_S
    end, drum = history.series("hose", "tension_end"), history.series("hose", "tension_drum")
    assert s["hose_whip_tension_n"] == pytest.approx(float(end[whip].max()))
    assert float(drum[t == s["tension_drum_peak_time_s"]][0]) == pytest.approx(float(drum[wave].max()))
    assert s["hose_whip_time_s"] < 3.5 - 0.05 and s["tension_drum_peak_time_s"] < 3.5 - 0.05  # real peaks


def test_aar_emulated_lab_reproduces_the_relative_pose(tmp_path: Path) -> None:
    outcome = _completed(SCENARIO, ["run.stop_time_s=0.26"], tmp_path)
    s: dict[str, Any] = outcome.summary
    assert s["n_pseudo_steps"] > 20 and s["n_contact_phases"] >= 1
    # Both robots move (split "both"), and the relative pose is reproduced as the paper's robots did.
    # The robots' own encoders report the paper's apparent accuracy; the true pose, with the error budget
    # (docs/lab_errors.md), stays within the band of the paper's 50 um / 0.015 deg.
    assert s["max_apparent_tracking_error_m"] < 50e-6 * 5  # lab error 50 um, seen at full scale x5
    assert s["max_apparent_tracking_error_deg"] < 0.015
    assert s["max_tracking_error_m"] < 150e-6 * 5 and s["max_tracking_error_deg"] < 0.06
    assert s["peak_contact_force_n"] > 100.0
