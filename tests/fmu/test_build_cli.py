"""``rpsdt-cosim build-fmus --fmi 3``: the command line builds the FMI 3.0 variant of a model."""

from __future__ import annotations

from pathlib import Path

import pytest

from rpsdt_cosim.cli import main
from rpsdt_cosim.fmu.describe import describe_fmu

ROOT = Path(__file__).resolve().parents[2]


def test_build_fmus_fmi3_writes_the_fmi3_variant(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["build-fmus", "droptest", "--fmi", "3", "--root", str(ROOT)]) == 0
    out = capsys.readouterr().out
    fmu = ROOT / "fmus" / "droptest_fmi3.fmu"
    assert str(fmu) in out
    info = describe_fmu(fmu)
    assert info.fmi_version.startswith("3")
    assert main(["build-fmus", "droptest", "--root", str(ROOT)]) == 0  # the FMI 2.0 build beside it
    assert describe_fmu(ROOT / "fmus" / "droptest.fmu").fmi_version.startswith("2")


def test_build_fmus_refuses_another_fmi_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["build-fmus", "droptest", "--fmi", "1"])
    assert exc.value.code == 2
    assert "--fmi" in capsys.readouterr().err
