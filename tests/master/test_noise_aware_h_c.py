"""The h_c controller under a scattering measurement (the emulated lab): the scatter estimate, the work it
explains along a step, and the controller's step sequence on a scripted noisy error history."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.master.energy import StepEnergy
from rpsdt_cosim.master.interface import Interface
from rpsdt_cosim.master.noise import WINDOW, WrenchScatter, noise_gain2, sensor_floor
from rpsdt_cosim.master.step_control import NOISE_SIGMAS, ContactStepController
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.scenario.model import AdaptiveHcSpec
from rpsdt_cosim.spatial import Pose, Wrench

ROOT = Path(__file__).resolve().parents[2]
AAR = ROOT / "scenarios" / "aar_12oclock.toml"
SIGMA = np.array([10.0, 25.0, 25.0, 2.0, 5.0, 5.0])  # the AAR hit's scatter at full scale, about


def smooth(t: float) -> np.ndarray:
    """A docked probe's wrench: a slow swing of the load (N, N m)."""
    s = math.sin(2 * math.pi * 3.0 * t)
    return np.array([300.0 + 50 * s, -100.0 * s, 2000.0 + 400 * s, 5.0 * s, 80.0 + 20 * s, 3.0 * s])


def test_the_scatter_estimate_recovers_the_noise_and_ignores_a_short_violent_stretch() -> None:
    rng = np.random.default_rng(7)
    est = WrenchScatter(np.zeros(6), robust=True)
    for i in range(300):
        est.observe(smooth(i * 1e-3) + rng.normal(0.0, SIGMA))
    assert est.sigma == pytest.approx(SIGMA, rel=0.3)  # the median of 256 differences: ~9 % scatter
    quiet = est.sigma.copy()
    # an impact: 20 steps (under a tenth of the window) where the response itself jumps by kilonewtons
    for i in range(20):
        est.observe(smooth(0.3 + i * 1e-3) + np.array([0, 0, 3000.0 * math.sin(math.pi * i / 20) ** 2, 0, 0, 0])
                    + rng.normal(0.0, SIGMA))
    assert est.sigma[2] < 1.3 * quiet[2]
    # the response alone (no scatter): its third differences are tiny, so the floor decides
    clean = WrenchScatter(np.full(6, 0.5), robust=True)
    for i in range(WINDOW + 10):
        clean.observe(smooth(i * 1e-3))
    assert clean.sigma == pytest.approx(np.full(6, 0.5))
    # a zero measurement (no contact) breaks the run: no difference spans it
    gap = WrenchScatter(np.zeros(6), robust=True)
    for w in (smooth(0.0), smooth(1e-3), smooth(2e-3), np.zeros(6), smooth(3e-3), smooth(4e-3), smooth(5e-3)):
        gap.observe(w)
    assert gap.snapshot()["d3"] == []
    # the ideal transfer: nothing is estimated
    off = WrenchScatter(np.zeros(6), robust=False)
    for i in range(10):
        off.observe(smooth(i * 1e-3) + rng.normal(0.0, SIGMA))
    assert not np.any(off.sigma)


def test_the_sensor_floor_from_the_scenario() -> None:
    sc = load_scenario(AAR, [])
    s, tr = sc.transfer.sensor, sc.transfer
    force = math.sqrt(s.force_noise_std_n**2 + s.force_resolution_n**2 / 12) / math.sqrt(s.window_samples) * 300.0
    torque = (math.sqrt(s.torque_noise_std_nm**2 + s.torque_resolution_nm**2 / 12) / math.sqrt(s.window_samples)
              * 300.0 / 0.2)
    assert (tr.force_scale, tr.geometric_scale) == (300.0, 0.2)
    assert sensor_floor(tr) == pytest.approx([force] * 3 + [torque] * 3, rel=1e-12)
    assert 5.0 < force < 8.0  # 0.2 N / sqrt(100) x 300 = 6 N, a little more with the converter's counts
    assert not np.any(sensor_floor(load_scenario(AAR, ["transfer.kind=ideal"]).transfer))


class _Sink:
    input_roles: tuple[str, ...] = ("fx", "fy", "fz", "mx", "my", "mz")
    can_interpolate_inputs = True

    def set_inputs(self, values: dict[str, float]) -> None:
        pass

    def set_input_derivatives(self, values: dict[str, float]) -> None:
        pass


@pytest.mark.parametrize("scheme", ["zoh", "predictor"])
def test_the_work_sigma_is_the_scatter_of_the_step_energy_error(scheme: str) -> None:
    """B moves at constant speed into a linear spring (W linear in time, so the predictor's extrapolation is
    exact and the hold's error is known) in uneven steps (r = 2 and 1/2 alternately); each measurement
    scatters by SIGMA. The error A - M less its noise-free value scatters by the step's sigma_w."""
    rng = np.random.default_rng(3)
    k, v = 2.0e5, np.array([0.02, -0.01, 0.05])
    scatter = WrenchScatter(np.zeros(6), robust=True)
    iface = Interface(scheme, _Sink(), None, scatter=scatter)
    clean = Interface(scheme, _Sink(), None)
    pose_a = Pose([0.0, 0.0, 0.0])
    t, resid, sigmas = 0.0, [], []
    for i in range(800):
        h = 2e-4 if i % 2 else 1e-4
        x = v * t
        w_true = np.concatenate([-k * x, np.zeros(3)])
        pose_b = Pose(x.tolist())
        noisy = iface.measured(t, h, Wrench.from_array(w_true + rng.normal(0.0, SIGMA)), pose_a, pose_b)
        exact = clean.measured(t, h, Wrench.from_array(w_true), pose_a, pose_b)
        if noisy is not None and exact is not None and i > 50:
            resid.append((noisy.applied_j - noisy.measured_j) - (exact.applied_j - exact.measured_j))
            sigmas.append(noisy.noise_j)
        t += h
    assert np.std(resid) == pytest.approx(np.sqrt(np.mean(np.square(sigmas))), rel=0.1)
    assert noise_gain2(False, 0.0) == 2.0 and noise_gain2(True, 1.0) == 6.0 and noise_gain2(True, 2.0) == 14.0


def spec() -> AdaptiveHcSpec:
    return AdaptiveHcSpec(tolerance=0.01, safety=0.9, min_ticks=250_000, max_ticks=1_000_000, max_increase=2.0,
                          max_decrease=0.25, grid_ticks=250_000)


def test_controller_on_a_scripted_noisy_history_coarsens_when_quiet_and_refines_on_violent_steps() -> None:
    """60 quiet steps whose error is pure scatter (sigma_w = 0.02 J, |M| = 0.4 J: each reads as 5 % error to
    a scatter-blind indicator), 10 violent ones (an error of 0.2 J, ten sigma, on |M| = 2 J), then quiet again.
    The scatter-blind controller sits at h_c_min throughout; the noise-aware one is at h_c_max within a few
    quiet steps, cut to h_c_min within two violent ones, and back at h_c_max in the last quiet stretch."""
    rng = np.random.default_rng(11)
    sig = 0.02
    script = ([(rng.normal(0.0, sig), 0.4) for _ in range(60)] + [(0.2 + rng.normal(0.0, sig), 2.0)] * 10
              + [(rng.normal(0.0, sig), 0.4) for _ in range(60)])

    def sequence(noise_j: float) -> list[int]:
        c = ContactStepController(spec(), h_c_ticks=1_000_000, order=2)
        seq = [c.next_ticks()]
        for err, m in script:
            c.observe(StepEnergy(m + err, m, 0.0, 0.0, noise_j))
            seq.append(c.next_ticks())
        return seq

    blind, aware = sequence(0.0), sequence(sig)
    lo, hi = 250_000, 1_000_000
    # the scatter-blind indicator: at the minimum nearly throughout (so was the AAR hit: 11.96 h of lab time)
    assert blind.count(lo) >= 0.85 * len(blind) and blind.count(hi) <= 0.05 * len(blind)
    # seq[j + 1] is the step after observing script[j]: quiet 0..59, violent 60..69, quiet 70..
    quiet1, violent, quiet2 = aware[3:61], aware[61:71], aware[73:]
    assert quiet1.count(hi) >= 0.9 * len(quiet1) and quiet2.count(hi) >= 0.9 * len(quiet2)
    assert violent == [lo] * len(violent)  # the first violent step already cuts it to the minimum
    # an error below NOISE_SIGMAS sigma reads as exact; one above it counts only by its excess
    c = ContactStepController(spec(), h_c_ticks=1_000_000, order=1)
    assert c.indicator(StepEnergy(1.0 + 2.9 * sig, 1.0, 0.0, 0.0, sig)) == 0.0
    assert c.indicator(StepEnergy(1.0 + (NOISE_SIGMAS + 1) * sig, 1.0, 0.0, 0.0, sig)) == pytest.approx(
        sig / 1.01, rel=1e-9)


def test_steps_without_a_contact_force_take_the_scenarios_h_c_and_a_touch_restarts_from_the_minimum() -> None:
    """The near-contact approach exchanges no energy (e = 0): it must not grow h_c to its maximum before
    the touch. It takes the scenario's h_c; the first step with a contact force restarts at h_c_min."""
    c = ContactStepController(spec(), h_c_ticks=500_000, order=2)
    seq = [c.next_ticks()]
    free = StepEnergy(0.0, 0.0, 0.0, 0.0)
    for touching in (False, False, False, True, True, True, True, False, True):
        c.observe(free if not touching else StepEnergy(1.0, 1.0, 0.0, 0.0), touching=touching)
        seq.append(c.next_ticks())
    assert seq == [250_000, 500_000, 500_000, 500_000, 250_000, 500_000, 1_000_000, 1_000_000, 500_000, 250_000]


def test_the_approach_halves_the_time_to_the_touch_with_each_step() -> None:
    """Closing at 1.5 m/s from 12 mm: each force-free step takes half the predicted time to the touch
    (gap / v), within [h_c_min, h_c]; an opening gap takes h_c."""
    c = ContactStepController(spec(), h_c_ticks=5_000_000, order=2)  # the scenario's h_c above h_c_max
    v, t, gap, steps, gaps = 1.5, 0.0, 0.012, [], []
    c.observe(None, touching=False, gap=(t, gap))
    while gap > 0.0:
        h = c.next_ticks()
        steps.append(h)
        gaps.append(gap)
        t, gap = t + h * 1e-9, gap - v * h * 1e-9
        c.observe(None, touching=gap <= 0.0, gap=(t, gap))
    # no closing speed yet: h_c_min; then 0.5 gap / v (4 ms at first, capped at h_c_max) down to h_c_min
    assert steps[0] == 250_000 and steps[1] == 1_000_000
    assert all(h <= max(250_000, 0.5 * g / v * 1e9) for h, g in zip(steps[1:], gaps[1:], strict=True))
    assert steps[-6:] == [1_000_000, 750_000, 500_000, 250_000, 250_000, 250_000]  # halving to the touch
    assert len(steps) < 16  # 8 ms of approach, against 32 steps of h_c_min
    assert c.next_ticks() == 250_000  # touched: restart at the minimum
    c.observe(StepEnergy(1.0, 1.0, 0.0, 0.0), touching=False, gap=(t + 1e-3, 0.001))  # separated
    c.observe(None, touching=False, gap=(t + 2e-3, 0.002))  # and opening
    assert c.next_ticks() == 1_000_000
