"""``rpsdt-cosim regress``: the shipped baselines pass, perturbations are caught, bad baselines are named.

The drop test's shipped baselines are run as CI runs them (CI runs every shipped baseline itself after
the suite); every other case uses a short variant of the ideal-spring verification scenario (about a
second per run) written to a temporary folder.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from conftest import regress, results
from rpsdt_cosim.regress import MetricSpec, read_baseline, write_baseline
from rpsdt_cosim.regress.compare import MISSING, compare_metric

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
SPRING = SCENARIOS / "droptest_ideal_spring.toml"
#: One contact of the spring case, with coarse free-phase steps: about a second of wall time.
SHORT = ("run.stop_time_s=0.3", "steps.h_s=1e-4", "steps.h_c=1e-4")
STIFFNESS = "transfer.specimen.params.stiffness_n_per_m"




@pytest.fixture(scope="module")
def short_baseline(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A baseline of the short spring variant, created the way a user creates one."""
    folder = tmp_path_factory.mktemp("baselines")
    sets = [arg for item in SHORT for arg in ("--set", item)]
    assert regress(SPRING, "--update", "--baselines", folder, "--out", folder / "runs", *sets) == 0
    return folder / "droptest_ideal_spring.toml"


def _variant(base: Path, tmp_path: Path, extra: list[str]) -> Path:
    """A copy of ``base`` beside it (so its relative scenario path holds) with more overrides."""
    b = read_baseline(base)
    b.path = base.parent / f"{tmp_path.name}.toml"
    b.overrides = [*b.overrides, *extra]
    write_baseline(b)
    return b.path


def test_shipped_drop_test_baselines_pass(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The drop test's two baselines, given as files; .ci/run checks every shipped baseline right after the
    # suite (`regress scenarios/`), so running them all here too only doubled CI's longest step.
    rows: dict[str, str] = {}
    for name in ("droptest", "droptest_ideal_spring"):
        code = regress(SCENARIOS / "baselines" / f"{name}.toml", "--out", tmp_path / name)
        out, err = capsys.readouterr()
        assert code == 0, out + err
        rows.update(results(tmp_path / name / "regress.txt"))
    assert rows and set(rows.values()) == {"pass"}
    assert {"status", "peak_contact_force_n", "first_impact_time_s", "rebound_heights_m.0"} <= set(rows)
    assert "channel plate_z (/substructure/plate z)" in rows
    covered = {read_baseline(p).scenario_path for p in (SCENARIOS / "baselines").glob("*.toml")}
    assert {SPRING.resolve(), (SCENARIOS / "droptest.toml").resolve()} <= covered


def test_update_writes_a_baseline_that_then_passes(short_baseline: Path, tmp_path: Path) -> None:
    b = read_baseline(short_baseline)
    assert b.overrides == list(SHORT) and b.scenario_path == SPRING.resolve()
    assert b.metrics["status"].value == "completed" and "wall_time_s" not in b.metrics
    assert b.metrics["n_contact_phases"].value == 1 and b.metrics["n_contact_phases"].rel is None  # exact
    peak = b.metrics["peak_contact_force_n"]
    assert isinstance(peak.value, float) and peak.rel == 1e-6
    assert 20 <= len(b.channels["plate_z"].times_s) <= 250
    assert regress(short_baseline, "--out", tmp_path) == 0
    assert set(results(tmp_path / "regress.txt").values()) == {"pass"}


def test_a_perturbed_specimen_fails_on_the_contact_metrics(short_baseline: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    stiffer = _variant(short_baseline, tmp_path, [f"{STIFFNESS}=13000.0"])
    assert regress(stiffer, "--out", tmp_path) == 1
    out = capsys.readouterr().out
    assert "regress: FAIL" in out
    # On screen only the failing rows and a count of the passing ones; every row is in regress.txt.
    assert not [line for line in out.splitlines() if line.endswith("  pass")]
    assert re.search(r"\d+ checks, \d+ FAIL, \d+ pass", out)
    rows = results(tmp_path / "regress.txt")
    assert rows["peak_contact_force_n"] == "FAIL"
    assert rows["max_deformation_m"] == "FAIL"
    assert rows["channel plate_z (/substructure/plate z)"] == "FAIL"
    # The free fall does not see the spring: the first impact is unchanged.
    assert rows["first_impact_time_s"] == "pass"
    assert rows["status"] == "pass"
    assert "**FAIL**" in (tmp_path / "regress.md").read_text()


def test_tolerances_from_the_file_are_honoured_and_kept_by_update(short_baseline: Path, tmp_path: Path) -> None:
    nudged = _variant(short_baseline, tmp_path, [f"{STIFFNESS}=12001.0"])  # +0.008 %
    assert regress(nudged, "--out", tmp_path) == 1  # the default tolerances see it
    b = read_baseline(nudged)
    for m in b.metrics.values():
        if isinstance(m.value, (int, float)) and not isinstance(m.value, bool):
            m.rel, m.note = 1e-3, "loosened by the test"
    b.channels["plate_z"].rel = 1e-3
    b.header_comment = "# kept by --update"
    write_baseline(b)
    assert regress(nudged, "--out", tmp_path) == 0
    old_peak = b.metrics["peak_contact_force_n"].value
    assert regress(nudged, "--update", "--out", tmp_path) == 0
    u = read_baseline(nudged)
    assert u.metrics["peak_contact_force_n"].value != old_peak  # the value is refreshed ...
    assert u.metrics["peak_contact_force_n"].rel == 1e-3  # ... the stated tolerance is not
    assert u.metrics["peak_contact_force_n"].note == "loosened by the test"
    assert u.channels["plate_z"].rel == 1e-3 and u.header_comment == "# kept by --update"


def _bad(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bad.toml"
    head = f'[baseline]\nscenario = "{SPRING.as_posix()}"\n'
    path.write_text(body if body.startswith("[baseline]") else head + body)
    return path


@pytest.mark.parametrize(("body", "key", "words"), [
    ('[metrics]\npeak_contact_force_n = { value = 1.0, tolerance = 0.1 }\n',
     "metrics.peak_contact_force_n.tolerance", "unknown key"),
    ('[metrics]\npeak_contact_force_n = { value = 1.0, abs = "big" }\n',
     "metrics.peak_contact_force_n.abs", "expected a number"),
    ('[metrics]\nstatus = { value = "completed", rel = 0.1 }\n', "metrics.status", "compared exactly"),
    ('[metrics]\nwall_time_s = { value = 1.0 }\n', "metrics.wall_time_s", "never compared"),
    ('[metrics]\ncontact_phases.0.start_s = { value = 0.1, rel = -1.0 }\n',
     "metrics.contact_phases.0.start_s.rel", ">= 0"),
    ('[metric]\nstatus = { value = "completed" }\n', "metric", "Did you mean 'metrics'"),
    ('[channels.plate_z]\ntopic = "/substructure/plate"\nkey = "z"\ntimes_s = [0.0, 0.1]\nvalues = [1.0]\n',
     "channels.plate_z.times_s", "values has 1"),
    ('[baseline]\nscenario = "../no_such_scenario.toml"\n', "baseline.scenario", "does not exist"),
    ('[baseline]\nscenario = "x.toml"\noverides = []\n', "baseline.overides", "Did you mean 'overrides'"),
    ('[metrics]\npeak_contact_force_n = { value = nan }\n', "metrics.peak_contact_force_n", "could never pass"),
    ('[metrics]\n"" = { value = 1 }\n', "metrics.", "non-empty dotted summary key"),
])
def test_a_bad_baseline_is_named_with_its_key(tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str,
                                              key: str, words: str) -> None:
    path = _bad(tmp_path, body)
    assert regress(path, "--out", tmp_path) == 2
    err = capsys.readouterr().err
    assert str(path) in err and f"'{key}'" in err and words in err, err
    assert "Traceback" not in err


def test_not_toml_and_no_value_and_no_baseline_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text("[baseline\n")
    assert regress(broken) == 2
    assert "not valid TOML" in capsys.readouterr().err
    empty = _bad(tmp_path, "[metrics]\npeak_contact_force_n = { rel = 1e-3 }\n")
    assert regress(empty, "--out", tmp_path) == 2
    err = capsys.readouterr().err
    assert "'metrics.peak_contact_force_n'" in err and "has no value" in err and "--update" in err
    lonely = tmp_path / "lonely" / "lonely.toml"
    lonely.parent.mkdir()
    shutil.copy(SPRING, lonely)
    assert regress(lonely) == 2
    err = capsys.readouterr().err
    assert "has no baseline" in err and f"regress {lonely} --update" in err
    assert regress(lonely.parent) == 2  # a folder without any baseline
    assert regress(SPRING, "--set", "run.stop_time_s=0.1", "--out", tmp_path) == 2  # --set needs --update
    assert "--set applies to --update" in capsys.readouterr().err


def test_the_comparison_rule() -> None:
    spec = MetricSpec(100.0, abs=0.5, rel=0.01)  # allowed: max(0.5, 1.0) = 1.0
    assert compare_metric("s", "m", spec, 101.0).passed
    assert not compare_metric("s", "m", spec, 101.1).passed
    small = MetricSpec(0.1, abs=0.5, rel=0.01)  # abs dominates near zero
    assert compare_metric("s", "m", small, 0.55).passed
    assert not compare_metric("s", "m", MetricSpec(0.0), 1e-6).passed  # default abs 1e-9
    assert not compare_metric("s", "n", MetricSpec(800), 801).passed  # integers exact by default
    assert compare_metric("s", "n", MetricSpec(800, abs=2.0), 801).passed
    assert not compare_metric("s", "status", MetricSpec("completed"), "safe_stop").passed
    assert compare_metric("s", "x", MetricSpec(null=True), None).passed
    assert not compare_metric("s", "x", MetricSpec(1.0), None).passed
    row = compare_metric("s", "x", MetricSpec(1.0), MISSING)
    assert not row.passed and row.now == "(missing)"


def test_a_corrupt_baseline_file_says_what_to_do(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A baseline cut short, overwritten with bytes, a folder or a dangling link in baselines/: exit 2, one
    paragraph naming the file and the remedy, no traceback."""
    good = (SCENARIOS / "baselines" / "droptest_ideal_spring.toml").read_text()
    folder = tmp_path / "scenarios"
    bdir = folder / "baselines"
    bdir.mkdir(parents=True)
    shutil.copy(SPRING, folder / SPRING.name)
    target = bdir / "droptest_ideal_spring.toml"
    cases = {"cut_short": lambda: target.write_text(good[: len(good) // 2] + "\n[metrics\n"),
             "bytes": lambda: target.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe"),
             "folder": target.mkdir,
             "dangling_link": lambda: target.symlink_to(tmp_path / "gone.toml")}
    words = {"cut_short": "not valid TOML", "bytes": "not UTF-8", "folder": "is a folder",
             "dangling_link": "broken symbolic link"}
    for name, make in cases.items():
        if target.is_dir() and not target.is_symlink():
            target.rmdir()
        else:
            target.unlink(missing_ok=True)
        make()
        assert regress(folder, "--out", tmp_path / "out") == 2, name
        err = capsys.readouterr().err
        assert str(target) in err and words[name] in err and "Traceback" not in err, (name, err)
        assert name == "folder" or ("git checkout --" in err and "--update" in err), (name, err)
