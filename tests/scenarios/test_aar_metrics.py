"""The AAR summary metrics on a constructed history whose answers are known (no simulation: fast)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.geometry.coupling import LATCH_X_M
from rpsdt_cosim.geometry.parts import NOZZLE_TIP_DIAMETER_M
from rpsdt_cosim.kinds.aar import WHIP_EARLIEST_S, aar_metrics, turning_points
from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.runner import load_checked
from rpsdt_cosim.scenario.model import Scenario

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "aar_12oclock.toml"
T0 = 0.2  # first contact (s)


def _history(probe_angle_deg: float = 0.0) -> RunHistory:
    """3 s at 1 ms: the probe enters the drogue along its axis at 0.5 m/s from 0.1 s before contact; the
    drogue tips by a first swing of 8 deg peaking at 0.6 s, then oscillates at 1 deg; its CG moves aft."""
    t = np.round(np.arange(0.0, 3.0005, 1e-3), 9)
    tip_x = np.minimum(-0.05 + 0.5 * (t - (T0 - 0.1)), 0.18)  # at x = -0.05 0.1 s before contact; home at 0.18
    a = math.radians(probe_angle_deg)
    swing = np.where(t < T0, 0.0, np.where(t < 0.6, 8.0 * np.sin(math.pi * (t - T0) / 0.8),
                                           8.0 * math.sin(math.pi * 0.5) * np.exp(-(t - 0.6) / 0.05)
                                           + np.sin(2 * math.pi * 4 * (t - 0.6))))
    pitch = np.radians(2.0 - swing)
    hose_names = ("drogue_x", "drogue_y", "drogue_z", "drogue_qw", "drogue_qx", "drogue_qy", "drogue_qz",
                  "drogue_pitch", "cg_x", "cg_y", "cg_z", "bj_x", "bj_y", "bj_z", "tension_drum", "tension_end")
    rec_names = ("probe_x", "probe_y", "probe_z", "probe_qw", "probe_qx", "probe_qy", "probe_qz")
    h = RunHistory(output_names={"hose": hose_names, "receiver": rec_names})
    for k, tk in enumerate(t):
        cg_x = 0.05 - (0.004 * (tk - T0) if tk > T0 else 0.0)
        drum = 2700.0 + (500.0 * math.exp(-((tk - 1.5) / 0.02) ** 2) if tk > T0 else 0.0)
        end = 2400.0 - (300.0 if T0 <= tk <= 0.3 else 0.0) + 800.0 * math.exp(-((tk - 2.5) / 0.01) ** 2)
        hose = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, float(pitch[k]), cg_x, 0.0, 0.0, 0.25, 0.0, 0.0, drum, end]
        probe = [float(tip_x[k]), 0.0, 0.0, math.cos(a / 2), 0.0, math.sin(a / 2), 0.0]
        h.add_sample(float(tk), {"hose": hose, "receiver": probe}, -1e-3 if tk >= T0 else 1.0,
                     [0.0] * 6, "contact" if tk >= T0 else "free")
    return h


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_checked(SCENARIO, ["transfer.kind=ideal"])


def test_swing_cg_latch_and_whip_from_a_constructed_history(scenario: Scenario) -> None:
    s = aar_metrics(scenario, _history(), None)
    assert s["first_contact_time_s"] == pytest.approx(T0)
    assert s["receiver_stop_time_s"] == pytest.approx(T0 + 0.5)
    assert s["first_swing_peak_deg"] == pytest.approx(8.0, abs=1e-3)
    assert s["first_swing_peak_time_s"] == pytest.approx(0.6, abs=1e-3)
    assert s["first_swing_reversed"] and s["drogue_max_pitch_deg"] == pytest.approx(8.0, abs=1e-3)
    assert s["cg_first_motion_x"] == "-X" and s["cg_first_motion_time_s"] == pytest.approx(T0 + 0.25, abs=2e-3)
    # The ball's centre (0.05 m behind the tip) passes the rollers' plane when the tip is at LATCH_X + 0.05.
    t_latch = T0 - 0.1 + (LATCH_X_M + 0.5 * NOZZLE_TIP_DIAMETER_M + 0.05) / 0.5
    assert s["latch_time_s"] == pytest.approx(t_latch, abs=1.5e-3)
    assert s["latched"] and s["coupled"] and s["probe_axis_angle_end_deg"] == pytest.approx(0.0, abs=1e-6)
    assert s["tension_drum_peak_time_s"] == pytest.approx(1.5) and s["hose_whip_time_s"] == pytest.approx(2.5)
    assert s["tension_drops_at_contacts"] == 1 and s["tension_drops_checked"] == 1


def test_a_latched_probe_at_an_angle_is_not_coupled(scenario: Scenario) -> None:
    s = aar_metrics(scenario, _history(probe_angle_deg=20.0), None)
    assert s["latched"] and not s["coupled"]
    assert s["probe_axis_angle_end_deg"] == pytest.approx(20.0, abs=1e-9)


def test_turning_points_and_half_swings_of_a_damped_oscillation(scenario: Scenario) -> None:
    # x = 8 e^(-t/tau) cos(w t): successive half swings shrink by about e^(-pi / (w tau)).
    tau, w = 0.4, 4.0 * math.pi
    t = np.round(np.arange(0.0, 3.0005, 1e-3), 9)
    x = 8.0 * np.exp(-t / tau) * np.cos(w * t)
    turns = turning_points(x, 0, 0.2)
    assert [round(float(t[k]), 3) for k in turns[:4]] == pytest.approx([0.0, 0.234, 0.484, 0.734], abs=2e-3)
    assert np.all(np.diff(np.sign(x[turns])) != 0)  # crest, trough, crest, ...
    heights = np.abs(np.diff(x[turns]))
    assert heights[1] / heights[0] == pytest.approx(math.exp(-math.pi / (w * tau)), abs=0.02)
    # A 40 Hz wiggle smaller than the turn threshold adds no turning point while the swing is larger.
    wiggled = turning_points(x + 0.05 * np.sin(2 * math.pi * 40 * t), 0, 0.2)
    assert t[wiggled[:5]] == pytest.approx(t[turns[:5]], abs=0.013)


def test_the_oscillation_keys_and_the_whip_window(scenario: Scenario) -> None:
    s = aar_metrics(scenario, _history(), None)
    turns = s["pitch_turning_points"]
    assert turns[0] == pytest.approx([0.6, 8.0], abs=1e-3)
    assert np.all(np.diff([p[0] for p in turns]) > 0.0)
    # After the 8 deg swing the drogue oscillates at 1 deg: the second half swing is about 2 deg high.
    first = 8.0 - turns[1][1]
    assert s["pitch_half_swing_ratio"] == pytest.approx(abs(turns[2][1] - turns[1][1]) / first)
    assert s["pitch_half_swing_ratio"] < 0.35 and s["pitch_oscillation_damped"]
    assert s["pitch_whip_time_s"] > T0 + WHIP_EARLIEST_S and abs(s["pitch_whip_deg"]) == pytest.approx(1.0, abs=0.01)
