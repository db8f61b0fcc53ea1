"""Each own model's stored reference result (models/<name>/<name>_ref.csv) is reproduced by its FMU.

The reference was written by ``tools/build_fmu.py --update-ref`` (``fmpy.simulate_fmu`` on the default
experiment with ``[model.reference] start``); a rebuilt FMU, FMI 2.0 or FMI 3.0, must reproduce every
column within ``REL_TOL`` (1e-9) of the column's scale. A change of the physics shows here first.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from rpsdt_cosim.fmu.build import build_models, source_hash
from rpsdt_cosim.fmu.reference import REL_TOL, compare_with_reference, ref_csv_path, simulate_reference

ROOT = Path(__file__).resolve().parents[2]
MODELS = ("droptest", "hose_drogue", "receiver")


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", MODELS)
def test_the_rebuilt_fmu_reproduces_its_reference(name: str, fmi: int) -> None:
    model_dir = ROOT / "models" / name
    ref = read_csv(str(ref_csv_path(model_dir)))
    assert len(ref) == 201 and ref.dtype.names[0] == "time"
    (built,) = build_models(ROOT, [name], fmi=fmi)
    result = simulate_reference(built.fmu_path, model_dir)
    assert compare_with_reference(result, ref) == []


def test_a_changed_result_is_reported_by_column() -> None:
    ref = read_csv(str(ref_csv_path(ROOT / "models" / "droptest")))
    off = ref.copy()
    off["v"][100] += 10 * REL_TOL * 2.3  # |v| reaches 2.2 m/s: the scale is 2.2
    off["z"][5] += 0.5 * REL_TOL  # within the tolerance of z (scale 1)
    (problem,) = compare_with_reference(off, ref)
    assert problem.startswith("v: off by up to 2.3e-08")
    assert compare_with_reference(ref[:-1], ref)[0].startswith("columns")


def test_the_references_are_physics() -> None:
    drop = read_csv(str(ref_csv_path(ROOT / "models" / "droptest")))
    # the plate released from rest at z0 = 0.205 m: m z'' = -c z' - m g, to Euler's first-order error
    m, c, g, t = 6.5, 5.18, 9.81, drop["time"]
    k = c / m
    z_exact = 0.205 - g / k * (t - (1.0 - np.exp(-k * t)) / k)
    np.testing.assert_allclose(drop["z"], z_exact, atol=3e-4)  # |z''| t h / 2 = 2.2e-4 m at 0.25 s, h = 0.18 ms
    receiver = read_csv(str(ref_csv_path(ROOT / "models" / "receiver")))
    # triggered at t = 0: the linear ramp stops the probe after V T / 2 = 1.5 m/s x 0.5 s / 2
    x = receiver["probe_x"]
    assert x[-1] - x[0] == pytest.approx(0.375, abs=1e-12) and receiver["closing_v"][-1] == 0.0
    hose = read_csv(str(ref_csv_path(ROOT / "models" / "hose_drogue")))
    # pushed aft by 300 N, the drogue moves aft (x decreases) and the drum tension changes
    assert hose["drogue_x"][-1] < hose["drogue_x"][0] - 0.01
    assert abs(hose["tension_drum"][-1] - hose["tension_drum"][0]) > 10.0


def test_the_reference_file_is_not_part_of_the_build_hash(tmp_path: Path) -> None:
    for part in ("common", "droptest"):
        shutil.copytree(ROOT / "models" / part, tmp_path / "models" / part)
    ref = ref_csv_path(tmp_path / "models" / "droptest")
    before = source_hash(tmp_path, "droptest")
    ref.write_text('"time","z"\n0.0,1.0\n')  # the csv is checked against the FMU, not built into it
    assert source_hash(tmp_path, "droptest") == before
    model_c = tmp_path / "models" / "droptest" / "model.c"
    model_c.write_text(model_c.read_text() + "\n")
    assert source_hash(tmp_path, "droptest") != before
