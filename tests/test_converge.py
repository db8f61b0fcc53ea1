"""``rpsdt-cosim converge``: the Richardson estimate, the verdict, the docked-scatter metric and the command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rpsdt_cosim.cli import main
from rpsdt_cosim.converge import docked_scatter_n, early_peaks_n, richardson, verdict
from rpsdt_cosim.master.history import PseudostepRecord, RunHistory

ROOT = Path(__file__).resolve().parents[1]


def test_richardson_recovers_the_limit_and_order_of_a_power_law() -> None:
    # f(h) = 5 + 3 h^2 at h = 4, 2, 1
    limit, p = richardson([5 + 3 * 16, 5 + 3 * 4, 5 + 3 * 1])
    assert p == pytest.approx(2.0)
    assert limit == pytest.approx(5.0)
    limit, p = richardson([10 - 8, 10 - 4, 10 - 2])  # first order from below
    assert (limit, p) == (pytest.approx(10.0), pytest.approx(1.0))
    assert richardson([1.0, 2.0]) is None


def test_verdict_names_what_differs() -> None:
    ref = {"n_contact_phases": 6, "peak_contact_phase": 5, "peak_contact_force_n": 5000.0, "docked_scatter_n": 50.0}
    ok = dict(ref, peak_contact_force_n=5100.0, docked_scatter_n=70.0)
    assert verdict([ok, ref], 0.03).converged
    bad = dict(ref, n_contact_phases=11, peak_contact_force_n=6600.0, docked_scatter_n=800.0)
    v = verdict([bad, ref], 0.03)
    assert not v.converged
    assert len(v.reasons) == 3 and "limit cycle" in v.reasons[2]


def record(t: float, f: float, k: int) -> PseudostepRecord:
    return PseudostepRecord(0, t, "contact", k, -1e-3, [], [], 0.0, 0.0, [f, 0, 0, 0, 0, 0], [], "", 0.0, 0.0, 0.0)


def test_docked_scatter_is_the_oscillation_about_the_trend() -> None:
    """A 1 s docked phase: a ramp plus a 40 Hz oscillation of amplitude a has scatter a / sqrt(2)."""
    h = RunHistory()
    h.pseudosteps = [record(0.01 * i, 1000.0 + 500.0 * i, 1) for i in range(5)]  # a short bounce
    a = 200.0
    h.pseudosteps += [record(1.0 + 1e-3 * i, 2000.0 + 100.0 * (1e-3 * i) + a * math.sin(2 * math.pi * 40 * 1e-3 * i),
                             2) for i in range(1000)]
    assert docked_scatter_n(h) == pytest.approx(a / math.sqrt(2), rel=0.02)
    last = max(p.wrench_b_sim[0] for p in h.pseudosteps[5:])
    assert 2000.0 + a < last < 2100.0 + a
    assert early_peaks_n(h) == [3000.0, last]


def test_converge_command_on_the_spring_drop(tmp_path: Path, droptest_fmu: Path) -> None:
    out = tmp_path / "conv"
    code = main(["converge", str(ROOT / "scenarios" / "droptest_ideal_spring.toml"), "--h-c", "8e-5", "4e-5", "2e-5",
                 "--set", "run.stop_time_s=0.3", "--out", str(out)])
    data = json.loads((out / "converge.json").read_text())
    assert [r["h_c_ms"] for r in data["rows"]] == pytest.approx([0.08, 0.04, 0.02])
    # the hold's energy error is first order in h_c
    e = [r["interface_energy_error_rel"] for r in data["rows"]]
    assert e[0] / e[1] == pytest.approx(2.0, rel=0.2) and e[1] / e[2] == pytest.approx(2.0, rel=0.2)
    assert code == (0 if data["converged"] else 1)
    assert "Richardson limit of peak_contact_force_n" in (out / "converge.txt").read_text()
    assert (out / "converge.png").stat().st_size > 0


def test_a_bad_ladder_is_one_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = str(ROOT / "scenarios" / "droptest_ideal_spring.toml")
    assert main(["converge", scenario, "--h-c", "1e-4", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "converge --h-c" in err and "at least two steps" in err and "Traceback" not in err
    assert main(["converge", scenario, "--h-c", "2e-4", "0", "--out", str(tmp_path)]) == 2
    assert "each > 0" in capsys.readouterr().err
