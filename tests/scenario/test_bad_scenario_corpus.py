"""The corpus of bad scenarios: every one is refused by ``validate`` before anything runs, with exit code
2, one paragraph naming the file, the key and (where there is one) the FMU variable, and no traceback.

Each case edits the verification scenario (the plate on a linear spring) in one place, or overrides it
with ``--set``. The cases are the ones issue 16 found (roles mapped to the wrong kind of variable, start
values of the wrong type or out of range, typos in ``record``, unsafe names, zero-size bodies) and more.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from rpsdt_cosim.cli import main

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "droptest_ideal_spring.toml"
START = "start = { m = 6.5, c = 5.18, z0 = 0.205, h = 1e-5, integrator = 1 }"
INPUTS = 'inputs = { fz = "F_c" }'
OUTPUTS = 'outputs = { z = "z" }'


def _start(old: str, new: str) -> tuple[str, str]:
    return START, START.replace(old, new)


# (case id, (old text, new text) or None, --set overrides, parts the message must hold)
CASES: list[tuple[str, tuple[str, str] | None, list[str], list[str]]] = [
    # an input role mapped to an output or a parameter: the run used to "complete" or diverge
    ("input-to-output", (INPUTS, 'inputs = { fz = "z" }'), [],
     ["substructures.plate.inputs.fz", "'z'", "output", "needs an input variable"]),
    ("input-to-parameter", (INPUTS, 'inputs = { fz = "m" }'), [],
     ["substructures.plate.inputs.fz", "'m'", "parameter", "needs an input variable"]),
    ("flag-to-parameter", (INPUTS, 'inputs = { fz = "F_c", contact_started = "c" }'), [],
     ["substructures.plate.inputs.contact_started", "'c'", "parameter"]),
    # an output role mapped to an input or a parameter; a pose role to a non-Real
    ("output-to-input", (OUTPUTS, 'outputs = { z = "F_c" }'), [],
     ["substructures.plate.outputs.z", "'F_c'", "input", "needs an output"]),
    ("output-to-parameter", (OUTPUTS, 'outputs = { z = "z", mass = "m" }'), [],
     ["substructures.plate.outputs.mass", "'m'", "parameter"]),
    ("pose-role-to-integer", (OUTPUTS, 'outputs = { z = "n_substeps" }'), [],
     ["substructures.plate.outputs.z", "'n_substeps'", "Integer", "Real/Float"]),
    ("output-variable-missing", (OUTPUTS, 'outputs = { z = "zz" }'), [],
     ["substructures.plate.outputs.z", "no variable 'zz'", "Did you mean 'z'"]),
    ("array-element-of-scalar", (OUTPUTS, 'outputs = { z = "z[1]" }'), [],
     ["substructures.plate.outputs.z", "'z' is a scalar"]),
    # unknown input roles: nothing would ever set them
    ("unknown-input-role", (INPUTS, 'inputs = { fz = "F_c", fzz = "F_c" }'), [],
     ["substructures.plate.inputs.fzz", "nothing sets the input role 'fzz'", "Did you mean 'fz'"]),
    ("wrench-role-on-body-a", None, ["contact.body_a=plate", "contact.body_b=ball"],
     ["bodies.ball.substructure", "must be driven by a substructure"]),
    # start values: wrong type, out of range, not settable, unknown
    ("start-bool-as-mass", _start("m = 6.5", "m = true"), [],
     ["substructures.plate.start.m", "'m' is Real", "needs a number", "true"]),
    ("start-string-as-integer", _start("integrator = 1", 'integrator = "abc"'), [],
     ["substructures.plate.start.integrator", "'integrator' is Integer", "whole number", "'abc'"]),
    ("start-fraction-as-integer", (START, "start = { integrator = 1.5 }"), [],
     ["substructures.plate.start.integrator", "whole number", "1.5"]),
    ("start-above-max", (START, "start = { integrator = 5 }"), [],
     ["substructures.plate.start.integrator", "above the maximum", "(2)"]),
    ("start-below-min", (START, "start = { m = -1.0 }"), [],
     ["substructures.plate.start.m", "below the minimum of 'm'", "kg"]),
    ("start-zero-internal-step", (START, "start = { h = 0.0 }"), [],
     ["substructures.plate.start.h", "below the minimum of 'h'", "1e-09 s"]),
    ("start-list-for-scalar", (START, "start = { m = [6.5, 7.0] }"), [],
     ["substructures.plate.start.m", "one value here, not a list of 2"]),
    ("start-on-output", (START, "start = { z = 0.3 }"), [],
     ["substructures.plate.start.z", "'z' is a continuous Real output", "parameters and inputs only"]),
    ("start-unknown-variable", (START, "start = { mass = 6.5 }"), [],
     ["substructures.plate.start.mass", "no variable 'mass'"]),
    ("start-via-set", None, ["substructures.plate.start.m=true"],
     ["substructures.plate.start.m", "needs a number"]),
    # a typo in record is reported under record
    ("record-typo", (OUTPUTS, OUTPUTS + '\nrecord = ["vv"]'), [],
     ["substructures.plate.record", "no variable 'vv'", "Did you mean 'v'"]),
    # parameter roles (what the drop-rig reference reads the plate's parameters through)
    ("unknown-parameter-role", (OUTPUTS, OUTPUTS + '\nparameters = { mas = "m" }'), [],
     ["substructures.plate.parameters.mas", "not a parameter role", "Did you mean 'mass'"]),
    ("parameter-role-to-input", (OUTPUTS, OUTPUTS + '\nparameters = { mass = "F_c" }'), [],
     ["substructures.plate.parameters.mass", "'F_c'", "input", "Real/Float parameter"]),
    # names that would escape the log topic or the temporary folder
    ("name-with-slash", None, ["substructures.pl/ate.fmu=x.fmu"],
     ["substructures.pl/ate", "is not allowed"]),
    ("name-with-dotdot", ("[substructures.plate]", '[substructures."..plate"]'), [],
     ["substructures...plate", "is not allowed"]),
    # zero-size bodies
    ("zero-size-ball", ("dimensions_m = [0.067]", "dimensions_m = [0.0]"), [],
     ["bodies.ball.dimensions_m[0]", "must be > 0"]),
    ("zero-size-plate", ("dimensions_m = [0.2, 0.2, 0.02]", "dimensions_m = [0.2, 0.0, 0.02]"), [],
     ["bodies.plate.dimensions_m[1]", "must be > 0"]),
    ("missing-wrench", (INPUTS, 'inputs = { contact_started = "F_c" }'), [],
     ["substructures.plate.inputs", "maps no wrench role"]),
    # the transfer system's tables, checked whatever transfer.kind is (this scenario's is "ideal")
    ("controller-typo", None, ["transfer.controller.dead_tim_s=0.1"],
     ["transfer.controller.dead_tim_s", "unknown key", "Did you mean 'dead_time_s'"]),
    ("dead-time-not-whole-cycles", None, ["transfer.controller.dead_time_s=0.1"],
     ["transfer.controller.dead_time_s", "whole number of controller cycles", "8.333 cycles"]),
    ("zero-cycle", None, ["transfer.controller.cycle_s=0"], ["transfer.controller.cycle_s", "must be > 0"]),
    ("sslc-typo", None, ["transfer.sslc.max_forse_n=300.0"],
     ["transfer.sslc.max_forse_n", "Did you mean 'max_force_n'"]),
    ("sslc-box-of-two", None, ["transfer.sslc.workspace_min_lab_m=[0.0, 0.0]"],
     ["transfer.sslc.workspace_min_lab_m", "expected 3 values"]),
    ("sensor-zero-rate", None, ["transfer.sensor.sample_rate_hz=0"], ["transfer.sensor.sample_rate_hz", "> 0"]),
    ("sensor-wrong-type", None, ['transfer.sensor.window_samples="many"'],
     ["transfer.sensor.window_samples", "expected an integer"]),
    # keys and values of the scenario itself (typos, types, ranges)
    ("typo-in-steps", None, ["steps.h_cc=1e-4"], ["steps.h_cc", "unknown key", "Did you mean 'h_c'"]),
    ("negative-step", None, ["steps.h_s=-1e-5"], ["steps.h_s", "must be > 0"]),
]


# The same for FMI 3.0: two instances of the test model Types3 (tests/fmu/fmi3/), connected; conftest's
# write_pair_scenario ends it with the two spheres, the ideal transfer and the spring.
PAIR = """
[scenario]
name = "pair"
[run]
stop_time_s = 0.1
[steps]
h_s = 0.01
h_c = 0.01
[substructures.a]
fmu = "@FMU@"
start = { u = 0.5 }
outputs = { z = "z", y = "y", yi = "yi" }
inputs = { fz = "fz" }
[substructures.b]
fmu = "@FMU@"
inputs = { u = "u" }
outputs = { echo = "echo" }
[connections]
"b.u" = "a.y"
"""
A_START = "start = { u = 0.5 }"
A_OUTPUTS = 'outputs = { z = "z", y = "y", yi = "yi" }'

FMI3_CASES: list[tuple[str, tuple[str, str], list[str]]] = [
    ("connect-integer-to-float32", ('"b.u" = "a.y"', '"b.u" = "a.yi"'),
     ["connections.b.u", "'yi', Int32", "'u', Float32", "one kind"]),
    ("float32-above-max", (A_START, "start = { k = 500.0 }"), ["substructures.a.start.k", "above the maximum"]),
    ("uint64-negative", (A_START, "start = { big = -1 }"), ["substructures.a.start.big", "outside the UInt64 range"]),
    ("enumeration-unknown-item", (A_START, 'start = { mode = "medium" }'),
     ["substructures.a.start.mode", "without the item 'medium'", "slow, fast"]),
    ("enumeration-unknown-value", (A_START, "start = { mode = 3 }"), ["substructures.a.start.mode", "no item"]),
    ("binary-not-hex", (A_START, 'start = { blob = "xyz" }'), ["substructures.a.start.blob", "not a hex string"]),
    ("string-given-a-number", (A_START, "start = { label = 5 }"), ["substructures.a.start.label", "needs a string"]),
    ("array-too-short", (A_START, "start = { gains = [1.0, 2.0] }"),
     ["substructures.a.start.gains", "Float64[3]", "needs 3 values, not 2"]),
    ("array-given-a-scalar", (A_START, "start = { gains = 1.0 }"), ["substructures.a.start.gains", "list of 3"]),
    ("array-element-outside", (A_START, 'start = { "gains[4]" = 1.0 }'),
     ["substructures.a.start.gains[4]", "outside it"]),
    ("start-on-independent", (A_START, "start = { time = 1.0 }"),
     ["substructures.a.start.time", "independent", "parameters and inputs only"]),
    ("role-to-whole-array", (A_OUTPUTS, 'outputs = { z = "z", y = "y", v = "yv" }'),
     ["substructures.a.outputs.v", "Float64[3]", "'yv[1]'"]),
    ("input-element-outside", ('inputs = { fz = "fz" }', 'inputs = { fz = "uv[3]" }'),
     ["substructures.a.inputs.fz", "Float64[2]", "outside it"]),
    ("wrench-to-boolean", ('inputs = { fz = "fz" }', 'inputs = { fz = "ub" }'),
     ["substructures.a.inputs.fz", "Boolean", "Real/Float"]),
    ("record-string", (A_OUTPUTS, A_OUTPUTS + '\nrecord = ["label"]'),
     ["substructures.a.record", "String", "only numbers and booleans"]),
]


@pytest.fixture(scope="module")
def types3_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    spec = importlib.util.spec_from_file_location("build_types3", ROOT / "tests" / "fmu" / "fmi3" / "build_types3.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    fmu: Path = module.build_types3(tmp_path_factory.mktemp("types3"))
    return fmu


@pytest.mark.parametrize(("edit", "expected"), [c[1:] for c in FMI3_CASES], ids=[c[0] for c in FMI3_CASES])
def test_fmi3_scenarios_are_refused_with_exit_2_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], types3_fmu: Path, pair_scenario: Any, refused: Any,
    edit: tuple[str, str], expected: list[str],
) -> None:
    old, new = edit
    assert old in PAIR, old
    path = pair_scenario(tmp_path / "pair.toml", PAIR.replace(old, new, 1).replace("@FMU@", str(types3_fmu)))
    refused(capsys, ["validate", str(path)], path, expected, "key '")


def test_the_unchanged_fmi3_pair_is_valid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], types3_fmu: Path, pair_scenario: Any,
) -> None:
    path = pair_scenario(tmp_path / "pair.toml", PAIR.replace("@FMU@", str(types3_fmu)))
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


def _scenario(tmp_path: Path, edit: tuple[str, str] | None) -> Path:
    text = BASE.read_text()
    if edit is not None:
        old, new = edit
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "case.toml"
    path.write_text(text.replace('"../fmus/', f'"{ROOT}/fmus/'))
    return path


@pytest.mark.parametrize(("edit", "overrides", "expected"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_validate_refuses_with_exit_2_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], droptest_fmu: Path, refused: Any,
    edit: tuple[str, str] | None, overrides: list[str], expected: list[str],
) -> None:
    path = _scenario(tmp_path, edit)
    refused(capsys, ["validate", str(path)] + [arg for item in overrides for arg in ("--set", item)], path, expected)


def test_the_unchanged_base_is_valid(tmp_path: Path, capsys: pytest.CaptureFixture[str], droptest_fmu: Path) -> None:
    """The corpus edits a valid scenario: each refusal is the edit's doing."""
    assert main(["validate", str(_scenario(tmp_path, None))]) == 0
    assert "valid" in capsys.readouterr().out


def test_a_run_is_refused_the_same_way_in_a_fresh_process(tmp_path: Path, droptest_fmu: Path) -> None:
    """Through the installed command line, running (not just validating) a bad scenario exits 2 before
    any output is written."""
    path = _scenario(tmp_path, (INPUTS, 'inputs = { fz = "z" }'))
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run([sys.executable, "-m", "rpsdt_cosim", str(path), "--out", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "substructures.plate.inputs.fz" in proc.stderr
    assert not out.exists()
