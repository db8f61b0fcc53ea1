"""FMI 2.0 Integer and Boolean roles and connections, on a pythonfmu model (tests/third_party/counter2.py),
compared with ``fmpy.simulate_fmu`` on the same FMU and with the model's closed form."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest

from rpsdt_cosim.runner import load_checked, run_scenario

pytest.importorskip("pythonfmu")
ROOT = Path(__file__).resolve().parents[2]
H = 0.01


@pytest.fixture(scope="module")
def counter_fmu(tmp_path_factory: pytest.TempPathFactory, python_fmu_builder: Any) -> Path:
    fmu: Path = python_fmu_builder(ROOT / "tests" / "third_party" / "counter2.py",
                                   tmp_path_factory.mktemp("counter2"), "Counter2")
    return fmu


def _head(fmu: Path) -> str:
    """Two Counter2 instances, b fed by a's Integer and Boolean outputs (conftest ends the scenario)."""
    return f"""
[scenario]
name = "fmi2_pair"
[run]
stop_time_s = 0.05
[steps]
h_s = {H}
h_c = {H}
[substructures.a]
fmu = "{fmu}"
start = {{ n0 = 7, flag = true }}
outputs = {{ z = "z", yi = "yi", yb = "yb" }}
inputs = {{ fz = "fz" }}
[substructures.b]
fmu = "{fmu}"
inputs = {{ ui = "ui", ub = "ub" }}
outputs = {{ yi = "yi", yb = "yb" }}
[connections]
"b.ui" = "a.yi"
"b.ub" = "a.yb"
"""


def test_integer_and_boolean_connections_hold_at_t0_and_match_fmpy(
    tmp_path: Path, counter_fmu: Path, pair_scenario: Any,
) -> None:
    path = pair_scenario(tmp_path / "pair.toml", _head(counter_fmu))
    outcome = run_scenario(load_checked(path), tmp_path / "run", figures=False,
                           progress=False)
    assert outcome.status == "completed" and outcome.history is not None
    cols = {}
    for sub in ("a", "b"):
        data = np.asarray(outcome.history.outputs[sub])
        cols[sub] = {n: data[:, i] for i, n in enumerate(outcome.history.output_names[sub])}
    # t = 0: b's inputs hold a's outputs already, so yi_b = n0_b + yi_a = 3 + 7 and yb_b = yb_a = true.
    assert cols["b"]["yi"][0] == 10 and cols["b"]["yb"][0] == 1.0
    ref_a = fmpy.simulate_fmu(str(counter_fmu), stop_time=0.05, output_interval=H,
                              start_values={"n0": 7, "flag": True})
    signal = np.array(list(zip(ref_a["time"], ref_a["yi"], ref_a["yb"], strict=True)),
                      dtype=[("time", float), ("ui", np.int32), ("ub", bool)])
    ref_b = fmpy.simulate_fmu(str(counter_fmu), stop_time=0.05, output_interval=H, input=signal)
    for name in ("yi", "yb", "z"):
        np.testing.assert_array_equal(cols["a"][name], np.asarray(ref_a[name], dtype=float), err_msg=name)
    for name in ("yi", "yb"):
        np.testing.assert_array_equal(cols["b"][name], np.asarray(ref_b[name], dtype=float), err_msg=name)
    # Closed form: yi_a(t_k) = 7 + k; b takes a's value of the step's start: yi_b(t_k) = 3 + yi_a(t_k-1) + k.
    k = np.arange(6)
    np.testing.assert_array_equal(cols["a"]["yi"], 7 + k)
    np.testing.assert_array_equal(cols["b"]["yi"], 3 + (7 + np.maximum(k - 1, 0)) + k)
