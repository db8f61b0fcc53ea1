"""The master's gap bound for rotating bodies (master/rotating_bound.py): a lower bound, and a pure speed-up."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.geometry.phase import BodyGeometry, GapBetween
from rpsdt_cosim.master.rotating_bound import RotatingGapBound
from rpsdt_cosim.runner import RunOutcome, _gap_function, load_checked, run_scenario
from rpsdt_cosim.spatial import Pose, quat_from_axis_angle, quat_multiply

ROOT = Path(__file__).resolve().parents[2]
AAR = ROOT / "scenarios" / "aar_12oclock.toml"


def _turned(pose: Pose, rng: np.random.Generator, angle: float, shift: float) -> Pose:
    q = quat_multiply(quat_from_axis_angle(rng.standard_normal(3), angle), pose.quat_wxyz)
    return Pose(pose.position_m + shift * rng.standard_normal(3), q)


def _pairs() -> list[tuple[str, GapBetween, Pose, Pose]]:
    aar = _gap_function(load_checked(AAR, []))
    drogue_at = Pose([0.0, 0.0, 0.0])
    # The probe's nozzle 2-6 cm from the drogue along the approach (x), as at the end of the free flight.
    lead = next(Pose([dx, 0.0, 0.0]) for dx in np.arange(-0.5, 0.5, 0.005)
                if 0.02 < aar(Pose([dx, 0.0, 0.0]), drogue_at) < 0.06)
    primitive = GapBetween(BodyGeometry("box", [0.2, 0.1, 0.05], Pose([0.02, 0.0, 0.0])),
                           BodyGeometry("cylinder", [0.03, 0.2], Pose([0.0, 0.01, 0.0])))
    return [("probe-drogue", aar, lead, drogue_at),
            ("box-cylinder", primitive, Pose([0.0, 0.0, 0.0]), Pose([0.0, 0.0, 0.25]))]


@pytest.mark.parametrize("angle", [1e-4, 0.05, 0.5])
def test_the_bound_never_exceeds_the_gap(angle: float) -> None:
    rng = np.random.default_rng(17)
    for name, gap, at_a, at_b in _pairs():
        bound = RotatingGapBound.for_gap(gap)
        assert bound is not None and all(0.0 < r < 10.0 for r in bound.reach_m), name
        for _ in range(25):
            qa, qb = _turned(at_a, rng, 0.05, 0.005), _turned(at_b, rng, 0.05, 0.005)
            g = gap(qa, qb)
            bound.remember(g, qa, qb)
            assert bound.bound(qa, qb) == pytest.approx(g, abs=1e-7)  # no motion: the gap itself, to rounding
            na, nb = _turned(qa, rng, angle, angle / 10.0), _turned(qb, rng, angle, angle / 10.0)
            assert bound.bound(na, nb) <= gap(na, nb) + 1e-12, (name, angle)


def _aar(out: Path, stop_s: float, monkeypatch: pytest.MonkeyPatch, with_bound: bool) -> tuple[RunOutcome, int]:
    if not with_bound:
        monkeypatch.setattr(RotatingGapBound, "for_gap", staticmethod(lambda gap: None))
    calls = [0]
    measured = GapBetween.__call__

    def counted(self: GapBetween, pose_a: Pose, pose_b: Pose) -> float:
        calls[0] += 1
        return measured(self, pose_a, pose_b)

    monkeypatch.setattr(GapBetween, "__call__", counted)
    outcome = run_scenario(load_checked(AAR, [f"run.stop_time_s={stop_s}"]), out, figures=False, progress=False)
    monkeypatch.undo()
    assert outcome.status == "completed", outcome.message
    return outcome, calls[0]


def test_the_aar_approach_is_the_same_run_with_fewer_queries(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before, n_before = _aar(tmp_path / "every_step", 0.12, monkeypatch, with_bound=False)
    after, n_after = _aar(tmp_path / "bounded", 0.12, monkeypatch, with_bound=True)
    a, b = before.history, after.history
    assert a is not None and b is not None
    assert a.times == b.times and a.phase == b.phase and a.gap_m == b.gap_m
    assert a.outputs == b.outputs and a.force_b == b.force_b
    assert set(a.phase) == {"free"}  # the approach only: this test is about free flight
    # record_every = 5: the records are measured exactly, the steps between them bounded.
    assert n_after <= n_before / 3, (n_before, n_after)
    assert n_after >= after.summary["n_steps"] / 5  # every record still measured


def test_the_bound_is_tight_for_a_tip_swinging_in() -> None:
    """A 0.4 m bar turned about its end: its far corner swings 2 r sin(theta / 2) toward a wall 45 mm away,
    which is what the bound takes off (r = the bar's reach, 0.4 m and a hair)."""
    gap = GapBetween(BodyGeometry("box", [0.4, 0.01, 0.01], Pose([0.2, 0.0, 0.0])),
                     BodyGeometry("box", [1.0, 0.02, 1.0], Pose()))
    bound = RotatingGapBound.for_gap(gap)
    assert bound is not None
    wall = Pose([0.2, 0.06, 0.0])
    g0 = gap(Pose(), wall)
    assert g0 == pytest.approx(0.045, abs=1e-9)
    bound.remember(g0, Pose(), wall)
    for theta in (0.01, 0.05, 0.1):
        turned = Pose([0.0, 0.0, 0.0], quat_from_axis_angle([0.0, 0.0, 1.0], theta))
        exact = gap(turned, wall)
        assert exact < g0 - 0.3 * theta  # the corner did swing in
        assert exact - 1e-3 < bound.bound(turned, wall) <= exact
