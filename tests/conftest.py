"""Shared fixtures: the project's FMUs, built once per test session (only rebuilt when sources change)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from rpsdt_cosim.fmu.build import build_models

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def droptest_fmu() -> Path:
    """fmus/droptest.fmu, built from models/droptest if missing or stale."""
    (result,) = build_models(ROOT, ["droptest"])
    return result.fmu_path


@pytest.fixture(scope="session")
def python_fmu_builder() -> Callable[[Path, Path, str], Path]:
    """``build(script, work_dir, class_name) -> fmu_path``: see ``build_python_fmu``."""
    return build_python_fmu


def build_python_fmu(script: Path, work: Path, class_name: str) -> Path:
    """Build a user's Python FMU with pythonfmu, outside our build chain, as a user would.

    pythonfmu names the FMU after the slave class and expects the script to carry that name too.
    """
    import shutil
    import subprocess
    import sys

    target = work / f"{class_name}.py"
    shutil.copy(script, target)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(target), "-d", str(work)],
                   check=True, capture_output=True, timeout=120)
    return work / f"{target.stem}.fmu"


def write_plate_scenario(out_dir: Path, fmu: Path, start: str, name: str) -> Path:
    """The ideal-spring drop test with its plate swapped for a third-party one (variables ``height`` and
    ``contactForce``) started with ``start`` (a TOML inline table), written as ``out_dir/name.toml``."""
    text = (ROOT / "scenarios" / "droptest_ideal_spring.toml").read_text()
    text = text.replace('fmu = "../fmus/droptest.fmu"', f'fmu = "{fmu}"')
    text = text.replace('start = { m = 6.5, c = 5.18, z0 = 0.205, h = 1e-5, integrator = 1 }', f"start = {start}")
    text = text.replace('outputs = { z = "z" }', 'outputs = { z = "height" }')
    text = text.replace('inputs = { fz = "F_c" }', 'inputs = { fz = "contactForce" }')
    path = out_dir / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def plate_scenario() -> Callable[[Path, Path, str, str], Path]:
    """``write(out_dir, fmu, start, name) -> scenario path``: see ``write_plate_scenario``."""
    return write_plate_scenario


#: The end of the FMI type tests' pair scenarios: substructure "a" drives a probe sphere against a fixed
#: ground sphere, through the ideal transfer system and a 1 kN/m linear spring, with no figures.
TWO_SPHERES_IDEAL = """
[bodies.ground]
shape = "sphere"
dimensions_m = [0.1]
[bodies.probe]
substructure = "a"
shape = "sphere"
dimensions_m = [0.1]
[contact]
body_a = "ground"
body_b = "probe"
[transfer]
kind = "ideal"
[transfer.specimen]
kind = "linear_spring"
params = { stiffness_n_per_m = 1000.0 }
[outputs]
figures = false
"""


def write_pair_scenario(path: Path, head: str) -> Path:
    """``head`` (its [scenario], [run], [steps], [substructures.*] with an "a", [connections]) ended by
    ``TWO_SPHERES_IDEAL``, written to ``path``."""
    path.write_text(head.rstrip("\n") + "\n" + TWO_SPHERES_IDEAL.lstrip("\n"))
    return path


@pytest.fixture(scope="session")
def pair_scenario() -> Callable[[Path, str], Path]:
    """``write(path, head) -> path``: see ``write_pair_scenario``."""
    return write_pair_scenario


def check_refused(capsys: pytest.CaptureFixture[str], argv: list[str], path: Path, expected: list[str],
                  after_file: str = "") -> str:
    """``rpsdt-cosim argv`` refuses with exit code 2 and one line, no traceback and nothing on stdout, that
    starts with ``path`` (then ``after_file``) and holds every part of ``expected``; the line."""
    from rpsdt_cosim.cli import main

    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err and captured.out == "" and err.count("\n") == 1, err
    assert err.startswith(f"rpsdt-cosim: error: {path}: {after_file}"), err
    for part in expected:
        assert part in err, (part, err)
    return err


@pytest.fixture(scope="session")
def refused() -> Callable[[pytest.CaptureFixture[str], list[str], Path, list[str], str], str]:
    """``refused(capsys, argv, path, expected, after_file="") -> message``: see ``check_refused``."""
    return check_refused
