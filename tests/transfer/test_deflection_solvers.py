"""The deflection's fixed point (each cycle deflected by the wrench of the cycle before) three ways: plain
Jacobi passes (the reference), secant steps between passes, and the drop test's row-by-row compiled solve.

All three must give the same contact wrenches to the passes' 1e-9 N; the secant steps must need fewer passes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer import emulated_monitors as em
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.imperfections.deflection import CausalSecant, causal_solve
from rpsdt_cosim.transfer.protocol import TrialDemand

DROPTEST = Path(__file__).resolve().parents[2] / "scenarios" / "droptest.toml"
BALL_M = 0.067


@pytest.mark.parametrize("compiled", [True, False])
def test_causal_solve_is_the_row_recurrence(compiled: bool) -> None:
    rng = np.random.default_rng(3)
    r, gain = rng.normal(size=(40, 6)), 0.3 * rng.normal(size=(6, 6)) / 6.0
    previous = kernels.set_enabled(compiled)
    try:
        d = causal_solve(r, gain)
    finally:
        kernels.set_enabled(previous)
    expected = r.copy()
    for k in range(1, 40):
        expected[k] = r[k] + gain @ expected[k - 1]
    assert np.max(np.abs(d - expected)) < 1e-14


def _causal_map(b: np.ndarray, gain: np.ndarray, memory: float) -> Callable[[np.ndarray], np.ndarray]:
    """``G(w)[k + 1] = b[k] + gain w[k] + memory * sum_{j<k} w[j] + 1e-3 w[k]^2``: causal, mostly one row back."""

    def loads(w: np.ndarray) -> np.ndarray:
        out = np.empty_like(w)
        out[0] = b[0]
        history = np.cumsum(w, axis=0)
        out[1:] = b[1:] + w[:-1] @ gain.T + 1e-3 * w[:-1] ** 2
        out[2:] += memory * history[:-2]
        return out

    return loads


@pytest.mark.parametrize("memory", [0.0, 1e-6])
def test_secant_steps_reach_the_jacobi_fixed_point_in_fewer_passes(memory: float) -> None:
    rng = np.random.default_rng(5)
    m = 120
    b = np.cumsum(rng.normal(size=(m, 6)), axis=0)  # a wrench that ramps along the motion
    gain = np.diag([2e-3, 1e-3, 3e-3, 1e-4, 2e-4, 1e-5]) + 1e-4 * rng.normal(size=(6, 6))
    loads = _causal_map(b, gain, memory)

    def solve(secant: bool) -> tuple[np.ndarray, int]:
        w, mixer = np.tile(b[0], (m, 1)), CausalSecant()
        for passes in range(1, 40):
            g = loads(w)
            residual = float(np.max(np.abs(g - w)))
            if residual <= 1e-9:
                return g, passes
            w = mixer.next(w, g, residual) if secant else g
        raise AssertionError("no convergence")

    (w_jacobi, n_jacobi), (w_secant, n_secant) = solve(False), solve(True)
    assert np.max(np.abs(w_jacobi - w_secant)) < 1e-9
    assert n_secant < n_jacobi


def _lab() -> EmulatedTransfer:
    transfer = build_transfer(load_scenario(DROPTEST, ["steps.t_exc_s=2.0", "steps.t_s_s=1.0"]))
    assert isinstance(transfer, EmulatedTransfer)
    transfer.setup()
    transfer.set_trial(TrialDemand(0, 0.0, Pose([0.0, 0.0, BALL_M + 1e-4])))
    return transfer


@contextmanager
def _solver(secant: bool, fused: bool) -> Iterator[list[np.ndarray]]:
    """The monitors set to one solver; yields the list the contact wrenches of every motion go to."""
    before = em._BatchMonitor.deflection_secant, em._BatchMonitor.fused, em._BatchMonitor._load_deflected
    wrenches: list[np.ndarray] = []
    load = em._BatchMonitor._load_deflected

    def recording(self: em._BatchMonitor, q: np.ndarray) -> object:
        out = load(self, q)
        wrenches.append(out[2].wrench_b.copy())
        return out

    em._BatchMonitor.deflection_secant, em._BatchMonitor.fused = secant, fused
    em._BatchMonitor._load_deflected = recording  # type: ignore[method-assign,assignment]
    try:
        yield wrenches
    finally:
        (em._BatchMonitor.deflection_secant, em._BatchMonitor.fused,
         em._BatchMonitor._load_deflected) = before  # type: ignore[method-assign]


def test_the_three_solvers_give_the_drop_tests_wrenches_to_1e9_newton() -> None:
    if not kernels.enabled():
        pytest.skip("the row-by-row solve is a compiled kernel")
    heights = [BALL_M - 2e-4 * k for k in (1, 2, 3, 4, 3, 2)]  # into the ball and back: all branches
    runs: dict[str, tuple[list[np.ndarray], int, int]] = {}
    for name, secant, fused in (("jacobi", False, False), ("secant", True, False), ("fused", True, True)):
        with _solver(secant, fused) as wrenches:
            lab = _lab()
            em.DeflectionCounter.reset()
            for i, z in enumerate(heights, start=1):
                lab.set_trial(TrialDemand(i, 0.0, Pose([0.0, 0.0, z])))
            runs[name] = (wrenches[1:], em.DeflectionCounter.passes, em.DeflectionCounter.fused)
    jacobi, n_jacobi, _ = runs["jacobi"]
    assert max(float(np.max(np.abs(w))) for w in jacobi) > 10.0  # the ball is loaded
    for name in ("secant", "fused"):
        other = runs[name][0]
        assert len(other) == len(jacobi)
        # Each stops within 1e-9 N of the same fixed point (the fused solve is on it, up to rounding).
        assert max(float(np.max(np.abs(a - b))) for a, b in zip(jacobi, other, strict=True)) < 1e-9
    assert runs["secant"][1] < n_jacobi
    assert runs["fused"][1] == 0 and runs["fused"][2] == len(heights)


def test_a_row_the_box_certificate_cannot_vouch_for_falls_back_to_the_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel stops at such a row; the glue puts the ball's and the backlash's memory back and the passes
    solve the motion as if the kernel had not run."""
    if not kernels.enabled():
        pytest.skip("the row-by-row solve is a compiled kernel")
    from rpsdt_cosim.transfer.imperfections import fused_ball

    kernel = fused_ball.ball_plate_rows

    def stops_halfway(q: np.ndarray, *args: object) -> tuple[np.ndarray, ...]:
        Rb, pb, wrench, pen, _done = kernel(q, *args)
        return Rb, pb, wrench, pen, q.shape[0] // 2

    heights = [BALL_M - 2e-4, BALL_M - 4e-4]
    runs = []
    for broken in (False, True):
        with _solver(False, broken) as wrenches:  # passes alone, then the kernel that gives up
            lab = _lab()
            if broken:
                monkeypatch.setattr(fused_ball, "ball_plate_rows", stops_halfway)
            em.DeflectionCounter.reset()
            for i, z in enumerate(heights, start=1):
                lab.set_trial(TrialDemand(i, 0.0, Pose([0.0, 0.0, z])))
            runs.append((wrenches[1:], em.DeflectionCounter.fused, em.DeflectionCounter.passes))
    (passes_only, fused_0, _), (fell_back, fused_1, passes_1) = runs
    assert fused_0 == 0 and fused_1 == 0 and passes_1 > 0
    assert max(float(np.max(np.abs(a - b))) for a, b in zip(passes_only, fell_back, strict=True)) == 0.0


def test_passes_that_do_not_settle_end_in_the_row_by_row_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    """Passes cut off before they converge (as toggling ones are) hand the motion to the row-by-row solve,
    whose answer is the fixed point the passes converge to."""
    heights = [BALL_M - 2e-4, BALL_M - 4e-4, BALL_M - 3e-4]
    runs = []
    for cut in (False, True):
        with _solver(False, False) as wrenches:
            if cut:
                monkeypatch.setattr(em, "_MAX_DEFLECTION_PASSES", 2)
            lab = _lab()
            em.DeflectionCounter.reset()
            for i, z in enumerate(heights, start=1):
                lab.set_trial(TrialDemand(i, 0.0, Pose([0.0, 0.0, z])))
            runs.append((wrenches[1:], em.DeflectionCounter.row_by_row))
    (converged, rows_0), (row_by_row, rows_1) = runs
    assert rows_0 == 0 and rows_1 == len(heights)
    assert max(float(np.max(np.abs(w))) for w in converged) > 5.0  # the ball is loaded
    assert max(float(np.max(np.abs(a - b))) for a, b in zip(converged, row_by_row, strict=True)) < 1e-9
