"""Converge baselines: a ``[converge]`` table makes ``regress`` rerun a ladder of contact steps and compare
its verdict and each rung's headline metrics; ``--update`` writes them; bad ladders are named by key.

The ladder is the short spring drop (one contact, ideal transfer): three rungs of about a second each.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import regress, results
from rpsdt_cosim.regress import read_baseline, write_baseline

ROOT = Path(__file__).resolve().parents[2]
SPRING = ROOT / "scenarios" / "droptest_ideal_spring.toml"
STIFFNESS = "transfer.specimen.params.stiffness_n_per_m"
LADDER = "[converge]\nh_c = [4e-4, 2e-4, 1e-4]\ntransfer = \"ideal\"\ntolerance = 0.03\n"




def _file(folder: Path, body: str, overrides: str = '["run.stop_time_s=0.3", "steps.h_s=1e-4"]') -> Path:
    path = folder / "spring_converge.toml"
    path.write_text(f'# a ladder of the spring drop\n[baseline]\nscenario = "{SPRING.as_posix()}"\n'
                    f"overrides = {overrides}\n\n{body}")
    return path


@pytest.fixture(scope="module")
def ladder_baseline(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("conv")
    path = _file(folder, LADDER + "\n[metrics]\n")
    assert regress(path, "--update", "--out", folder / "runs") == 0
    return path


def test_update_writes_the_ladder_and_it_then_passes(ladder_baseline: Path, tmp_path: Path) -> None:
    b = read_baseline(ladder_baseline)
    assert b.converge is not None and b.converge.h_c_s == (4e-4, 2e-4, 1e-4) and b.converge.transfer == "ideal"
    assert b.header_comment == "# a ladder of the spring drop" and not b.channels
    m = b.metrics
    assert m["rows.count"].value == 3 and m["rows.0.status"].value == "completed"
    assert [m[f"rows.{i}.h_c_ms"].value for i in range(3)] == pytest.approx([0.4, 0.2, 0.1])
    assert m["rows.0.n_contact_phases"].value == 1
    peaks = [m[f"rows.{i}.peak_contact_force_n"].value for i in range(3)]
    # the hold's first-order error makes the coarser rungs peak higher (it adds energy every step), and the
    # Richardson limit lies below the finest rung
    assert all(isinstance(p, float) and 300.0 < p < 700.0 for p in peaks)
    assert peaks[0] > peaks[1] > peaks[2]  # type: ignore[operator]
    limit = m["richardson.peak_contact_force_n.limit"].value
    assert isinstance(limit, float) and limit == pytest.approx(peaks[2], rel=0.01) and limit < peaks[2]
    assert m["converged"].value is True and m["reasons.count"].value == 0  # 0.4 ms is within 3 % of 0.1 ms
    errs = [m[f"rows.{i}.interface_energy_error_rel"].value for i in range(3)]
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.25)  # the hold: first order in h_c
    assert regress(ladder_baseline, "--out", tmp_path) == 0
    rows = results(tmp_path / "regress.txt")
    assert set(rows.values()) == {"pass"} and "converged" in rows and "rows.2.peak_contact_force_n" in rows
    assert (tmp_path / "spring_converge" / "converge.txt").read_text().startswith("| h_c (ms)")


def test_a_stiffer_specimen_fails_on_every_rung(ladder_baseline: Path, tmp_path: Path) -> None:
    b = read_baseline(ladder_baseline)
    b.path = ladder_baseline.parent / "stiffer.toml"
    b.overrides = [*b.overrides, f"{STIFFNESS}=13000.0"]
    write_baseline(b)
    assert read_baseline(b.path).converge == b.converge  # the [converge] table survives a rewrite
    assert regress(b.path, "--out", tmp_path) == 1
    rows = results(tmp_path / "regress.txt")
    assert all(rows[f"rows.{i}.peak_contact_force_n"] == "FAIL" for i in range(3))
    assert rows["rows.0.status"] == "pass" and rows["rows.count"] == "pass"


@pytest.mark.parametrize(("body", "key", "words"), [
    ("[converge]\nh_c = [1e-4]\n", "converge.h_c", "at least two"),
    ("[converge]\nh_c = [1e-4, 2e-4]\n", "converge.h_c", "must decrease"),
    ("[converge]\nh_c = [2e-4, -1e-4]\n", "converge.h_c[1]", "> 0"),
    ("[converge]\ntransfer = \"ideal\"\n", "converge.h_c", "is required"),
    ("[converge]\nh_c = [2e-4, 1e-4]\ntransfer = \"robot\"\n", "converge.transfer", "not one of"),
    ("[converge]\nh_c = [2e-4, 1e-4]\ntolerence = 0.1\n", "converge.tolerence", "Did you mean 'tolerance'"),
    ("[converge]\nh_c = [2e-4, 1e-4]\n[channels.plate_z]\ntopic = \"/substructure/plate\"\nkey = \"z\"\n",
     "channels", "remove the [channels] tables"),
])
def test_a_bad_ladder_is_named_with_its_key(tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str,
                                            key: str, words: str) -> None:
    path = _file(tmp_path, body)
    assert regress(path, "--out", tmp_path) == 2
    err = capsys.readouterr().err
    assert str(path) in err and f"'{key}'" in err and words in err, err
    assert "Traceback" not in err


def test_a_ladder_whose_scenario_overrides_are_bad_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _file(tmp_path, LADDER, overrides='["steps.h_cc=1e-4"]')
    assert regress(path, "--update", "--out", tmp_path) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "h_cc" in err and "Traceback" not in err
