"""FMI 3.0 co-simulation beyond Float64 scalars, on an FMU built here (tests/fmu/fmi3/types3.c).

Every result is compared with ``fmpy.simulate_fmu`` on the same FMU, and with the model's closed form:
start values of every type (Float32, Int8, UInt64, Boolean, Float64 array, String, Enumeration by item
name, Binary), Float32/integer/Boolean/array-element inputs and outputs, connections of each kind in
place at t = 0, terminateSimulation, and the variable-step capability.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest

from rpsdt_cosim.cli import main
from rpsdt_cosim.fmu.describe import describe_fmu, format_info
from rpsdt_cosim.fmu.substructure import Substructure
from rpsdt_cosim.master.loop import Master
from rpsdt_cosim.recording import read_run
from rpsdt_cosim.runner import load_checked, run_scenario
from rpsdt_cosim.scenario.model import SubstructureSpec

H = 0.01
# The same start values as the scenario writes them, and as fmpy takes them.
STARTS: dict[str, Any] = {"k": 3.0, "n0": -5, "big": 12345678901, "flag": True, "gains": [0.5, 1.5, 2.5],
                          "label": "hello", "mode": "fast", "blob": "ff01", "y0": 2.0,
                          "u": 1.25, "ui": 4, "ub": True, "uv": [0.5, -1.0]}
FMPY_STARTS: dict[str, Any] = {**STARTS, "mode": 2, "gains": np.array(STARTS["gains"]), "uv": np.array(STARTS["uv"])}


def _fmpy(fmu: Path, stop: float, start: dict[str, Any], **kwargs: Any) -> np.ndarray:
    return fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=H, start_values=start, **kwargs)


def test_inspect_shows_types_dimensions_items_and_ranges(types3_fmu: Path) -> None:
    text = format_info(describe_fmu(types3_fmu))
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line.startswith("  ")}
    assert "FMI version    3.0" in text
    assert rows["gains"][3] == "Float64[3]" and rows["gains"][-3:] == ["1", "2", "3"]
    assert rows["yv"][3] == "Float64[3]" and rows["uv"][3] == "Float64[2]"
    assert rows["mode"][3] == "Enumeration" and "{slow=1,fast=2}" in rows["mode"]
    assert rows["k"][3] == "Float32" and "-100..100" in rows["k"]
    assert rows["n0"][3] == "Int8" and rows["big"][3] == "UInt64" and rows["blob"][3] == "Binary"


def test_every_type_started_read_and_written_as_fmpy_does(types3_fmu: Path) -> None:
    spec = SubstructureSpec("t", types3_fmu, dict(STARTS), {"y": "y", "v2": "yv[2]"},
                            {"u": "u", "ui": "ui", "ub": "ub", "a": "uv[1]", "b": "uv[2]"}, ())
    sub = Substructure(spec)
    try:
        sub.initialize(0.0)
        rows = [list(sub.values)]
        for k in range(5):
            # Inputs written through the typed paths (Float32, Int32, Boolean, array elements) each step.
            sub.set_inputs({"u": 1.25, "ui": 4, "ub": 1.0, "a": 0.5, "b": -1.0})
            sub.step(k * H, H)
            rows.append(list(sub.refresh()))
    finally:
        sub.close()
    names = sub.recorded_names
    assert names == ("y", "yi", "yb", "yv[1]", "yv[2]", "yv[3]", "z", "echo", "big_out", "code")
    ours = {name: np.array([row[i] for row in rows]) for i, name in enumerate(names)}
    ref = _fmpy(types3_fmu, 5 * H, FMPY_STARTS)
    assert len(ref) == len(rows)
    for name in ("y", "yi", "yb", "z", "echo", "big_out", "code"):
        np.testing.assert_array_equal(ours[name], np.asarray(ref[name], dtype=float), err_msg=name)
    np.testing.assert_array_equal(np.column_stack([ours[f"yv[{i}]"] for i in (1, 2, 3)]), ref["yv"])
    assert sub.role("v2") == ours["yv[2]"][-1] == 1.5 * -1.0
    # The closed form: y = y0 + k u t in single precision, yi = n0 + ui + steps, yb = ub xor flag,
    # code = 100 mode + len(label) + blob[0] (fast = 2, "hello", 0xff): the String, Enumeration and
    # Binary starts reached the FMU.
    t = np.arange(6) * H
    np.testing.assert_allclose(ours["y"], 2.0 + 3.0 * 1.25 * t, rtol=1e-6)
    np.testing.assert_array_equal(ours["yi"], -5 + 4 + np.arange(6))
    assert set(ours["yb"]) == {0.0} and set(ours["code"]) == {200 + 5 + 0xFF}
    np.testing.assert_array_equal(ours["big_out"], 12345678901 + np.arange(6))


def _head(fmu: Path, a_start: str = "", extra: str = "") -> str:
    """Two Types3 instances, b fed by a's outputs of every kind (conftest ends the scenario)."""
    return f"""
[scenario]
name = "fmi3_pair"
[run]
stop_time_s = 0.1
[steps]
h_s = {H}
h_c = {H}
{extra}
[substructures.a]
fmu = "{fmu}"
start = {{ u = 0.5, flag = true {a_start} }}
outputs = {{ z = "z", y = "y", yi = "yi", yb = "yb" }}
inputs = {{ fz = "fz" }}
[substructures.b]
fmu = "{fmu}"
inputs = {{ u = "u", ui = "ui", ub = "ub" }}
outputs = {{ echo = "echo", yi = "yi", yb = "yb" }}
[connections]
"b.u" = "a.y"
"b.ui" = "a.yi"
"b.ub" = "a.yb"
"""


def test_connections_of_every_kind_hold_at_t0_and_match_fmpy(
    tmp_path: Path, types3_fmu: Path, pair_scenario: Any,
) -> None:
    sc = load_checked(pair_scenario(tmp_path / "pair.toml", _head(types3_fmu)))
    outcome = run_scenario(sc, tmp_path / "run", figures=False, progress=False)
    assert outcome.status == "completed" and outcome.history is not None
    a = np.asarray(outcome.history.outputs["a"])
    b = np.asarray(outcome.history.outputs["b"])
    names_a, names_b = outcome.history.output_names["a"], outcome.history.output_names["b"]
    col_a = {n: a[:, i] for i, n in enumerate(names_a)}
    col_b = {n: b[:, i] for i, n in enumerate(names_b)}
    # t = 0: b's inputs already hold a's outputs (y0 = 1, yi = n0 = -3, yb = ub xor flag = true).
    assert col_b["echo"][0] == 1.0 and col_b["yi"][0] == -3 + -3 and col_b["yb"][0] == 1.0
    # fmpy: a alone, then b driven by a's sampled outputs (held over each step, as the master holds them).
    ref_a = _fmpy(types3_fmu, 0.1, {"u": 0.5, "flag": True})
    signal = np.array(list(zip(ref_a["time"], ref_a["y"], ref_a["yi"], ref_a["yb"], strict=True)),
                      dtype=[("time", float), ("u", np.float32), ("ui", np.int32), ("ub", bool)])
    ref_b = _fmpy(types3_fmu, 0.1, {}, input=signal)
    assert len(col_a["y"]) == len(ref_a) == len(ref_b) == 11
    for name in ("y", "yi", "yb", "z"):
        np.testing.assert_array_equal(col_a[name], np.asarray(ref_a[name], dtype=float), err_msg=name)
    for name in ("echo", "yi", "yb", "y"):
        np.testing.assert_array_equal(col_b[name], np.asarray(ref_b[name], dtype=float), err_msg=name)
    # Closed form of the chain, y_a(t) = 1 + k u t = 1 + t: b's input holds a's output of the step's start
    # (it is written before each step), so echo_b(t_k) = y_a(t_k-1), and y_a(0) at t = 0.
    np.testing.assert_allclose(col_b["echo"], 1.0 + np.maximum(np.arange(11) - 1, 0) * H, rtol=1e-6)


def test_terminate_simulation_ends_the_run_there_as_fmpy_does(
    tmp_path: Path, types3_fmu: Path, pair_scenario: Any,
) -> None:
    out = tmp_path / "run"
    path = pair_scenario(tmp_path / "pair.toml", _head(types3_fmu, a_start=", t_end = 0.03"))
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert "FMU 'a'" in summary["message"] and "terminateSimulation" in summary["message"]
    assert "t = 0.03 s" in summary["message"]
    times = [float(m["t"]) for m in read_run(out / "run.mcap").messages("/substructure/a")]
    ref = _fmpy(types3_fmu, 0.1, {"u": 0.5, "flag": True, "t_end": 0.03})
    np.testing.assert_allclose(times, ref["time"], atol=1e-12)
    assert times[-1] == pytest.approx(0.03)


@pytest.mark.parametrize("variable_step", [True, False])
def test_adaptive_free_steps_only_where_the_fmu_takes_variable_steps(
    tmp_path: Path, types3_fmu: Path, types3_fixed_step_fmu: Path, variable_step: bool, pair_scenario: Any,
) -> None:
    fmu = types3_fmu if variable_step else types3_fixed_step_fmu
    path = pair_scenario(tmp_path / "pair.toml", _head(fmu, extra="free_step_max_s = 0.05"))
    text = path.read_text()
    cut = text.index("[substructures.b]")
    path.write_text(text[:cut] + text[text.index("[bodies.ground]"):])  # no connections: adaptive possible
    sc = load_checked(path)
    notes: list[str] = []
    subs = {s.name: Substructure(s, log_sink=lambda level, msg: notes.append(f"{level}: {msg}"))
            for s in sc.substructures}
    try:
        master = Master(sc, subs, _NoTransfer(), lambda a, b: 10.0, _NullRecorder(), lambda st: None)
        assert master.free_stepping == ("adaptive" if variable_step else "fixed")
    finally:
        for sub in subs.values():
            sub.close()
    noted = [n for n in notes if "canHandleVariableCommunicationStepSize = false" in n]
    assert bool(noted) is (not variable_step)


class _NoTransfer:
    def setup(self) -> None: ...
    def close(self) -> None: ...


class _NullRecorder:
    def write(self, *args: Any) -> None: ...
