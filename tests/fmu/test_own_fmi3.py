"""The project's own models built as FMI 3.0 co-simulation FMUs (glue3.c over the FMI 2.0 core).

The FMI 3.0 and FMI 2.0 builds run the same C model through the same core, so they agree to the bit;
the tolerance asked of them, 1e-12 m, is that of the third-party FMI 3.0 plate swap.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from rpsdt_cosim.fmu.build import build_models, ensure_fmu, needs_build
from rpsdt_cosim.fmu.describe import fmi3_platform
from rpsdt_cosim.runner import load_checked, run_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def droptest3() -> Path:
    (result,) = build_models(ROOT, ["droptest"], fmi=3)
    return result.fmu_path


def test_the_fmi3_build_has_the_same_variables_and_only_fmi3_symbols(droptest3: Path, droptest_fmu: Path) -> None:
    assert droptest3.name == "droptest_fmi3.fmu" and validate_fmu(str(droptest3)) == []
    md3, md2 = read_model_description(str(droptest3)), read_model_description(str(droptest_fmu))
    assert md3.fmiVersion == "3.0" and md3.coSimulation.modelIdentifier == "droptest"
    by_vr3 = {v.valueReference: v for v in md3.modelVariables if v.causality != "independent"}
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    for v2 in md2.modelVariables:  # the same value references, names, types, causalities and starts
        v3 = by_vr3.pop(v2.valueReference)
        assert (v3.name, v3.type, v3.causality, v3.start) == (v2.name, types[v2.type], v2.causality, v2.start)
    assert by_vr3 == {}
    (time,) = [v for v in md3.modelVariables if v.causality == "independent"]
    assert time.name == "time"
    a = next(o for o in md3.outputs if o.variable.name == "a")  # a depends on F_c, by value reference
    assert [d.name for d in a.dependencies] == ["F_c"]
    with zipfile.ZipFile(droptest3) as zf:
        names = zf.namelist()
        build_xml = zf.read("sources/buildDescription.xml").decode()
    assert f"binaries/{fmi3_platform()}/droptest.so" in names and "sources/glue3.c" in names
    assert '<PreprocessorDefinition name="RPSDT_FMI3"' in build_xml
    with zipfile.ZipFile(droptest_fmu) as zf:  # the FMI 2.0 build carries none of the FMI 3.0 layer
        assert not {"sources/glue3.c", "sources/fmi3_abi.h"} & set(zf.namelist())


def test_ensure_fmu_builds_the_fmi3_variant_by_its_name(droptest3: Path) -> None:
    assert ensure_fmu(droptest3) == droptest3 and not needs_build(droptest3)


@pytest.mark.parametrize("integrator", [0, 1, 2])
def test_fmpy_gives_the_same_trajectory_for_both_builds(droptest3: Path, droptest_fmu: Path, integrator: int) -> None:
    kw = {"stop_time": 0.3, "output_interval": 1e-3, "output": ["z", "v", "a", "n_substeps"],
          "start_values": {"integrator": integrator, "F_c": 20.0, "h": 1e-4}}
    r2, r3 = simulate_fmu(str(droptest_fmu), **kw), simulate_fmu(str(droptest3), **kw)
    assert len(r3) == 301 and r3["n_substeps"][-1] == 3000
    for name in ("z", "v", "a"):
        np.testing.assert_array_equal(r3[name], r2[name])
    # and it is the plate: from rest at z0 with a constant upward force, z'' = (F - c v)/m - g
    m, c, g, z0 = 6.5, 5.18, 9.81, 0.205
    k, t = c / m, r3["time"]
    z_exact = z0 + (20.0 / m - g) / k * (t - (1.0 - np.exp(-k * t)) / k)
    # the Euler methods' first-order error |z''| t h / 2 = 1.0e-4 m at 0.3 s with h = 0.1 ms; RK4's round-off
    tol = {0: 1.1e-4, 1: 1e-12, 2: 1.1e-4}[integrator]
    np.testing.assert_allclose(r3["z"], z_exact, atol=tol)


def test_the_fmi3_layer_refuses_what_it_does_not_offer(droptest3: Path, tmp_path: Path) -> None:
    from fmpy import extract

    md = read_model_description(str(droptest3))
    folder = extract(str(droptest3), str(tmp_path / "x"))
    messages: list[str] = []

    def log(_env: object, status: int, category: bytes, message: bytes) -> None:
        messages.append(message.decode())

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="droptest", instanceName="p")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(eventModeUsed=True, logMessage=log)
    assert "has no event mode" in messages[-1]
    fmu.instantiate(logMessage=log)
    try:
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            fmu.getFloat32([0])
        assert "value reference 0 is not a Float32" in messages[-1]
        fmu.reset()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64([0], [2.0])  # m, then state save/restore through the core
        fmu.exitInitializationMode()
        state = fmu.getFMUState()
        fmu.doStep(0.0, 0.01)
        z1 = fmu.getFloat64([8])[0]
        fmu.setFMUState(state)
        fmu.doStep(0.0, 0.01)
        assert fmu.getFloat64([8]) == [z1] and z1 < 0.205
        assert fmu.getFloat64([13, 8]) == [0.01, z1]  # time (the independent variable) from the core's clock
        assert fmu.getInt32([11]) == [50] and fmu.getInt32([6]) == [0]  # n_substeps at h = 0.2 ms, integrator
        data = fmu.serializeFMUState(state)
        fmu.freeFMUState(state)
        restored = fmu.deserializeFMUState(data)
        fmu.setFMUState(restored)
        assert fmu.getFloat64([8]) == [0.205]
        fmu.freeFMUState(restored)
    finally:
        fmu.freeInstance()


def test_the_drop_test_with_the_fmi3_plate_matches_the_fmi2_run(droptest3: Path, tmp_path: Path) -> None:
    # the paper's drop test on the emulated KUKA, shortened to the first impact (at 0.172 s)
    cut = ["run.stop_time_s=0.22", "steps.h_c=1e-3"]
    base = ROOT / "scenarios" / "droptest.toml"
    runs = {}
    for label, fmu in (("fmi2", "../fmus/droptest.fmu"), ("fmi3", "../fmus/droptest_fmi3.fmu")):
        sc = load_checked(base, [*cut, f'substructures.plate.fmu="{fmu}"'])
        assert [s.fmu_path.name for s in sc.substructures] == [Path(fmu).name]
        runs[label] = run_scenario(sc, tmp_path / label, figures=False, progress=False)
    two, three = runs["fmi2"], runs["fmi3"]
    assert two.status == three.status == "completed", (two.message, three.message)
    assert two.history is not None and three.history is not None
    z2, z3 = two.history.series("plate", "z"), three.history.series("plate", "z")
    assert len(z3) == len(z2) > 100 and z3.min() < 0.067  # it reached the ball
    np.testing.assert_allclose(z3, z2, rtol=0.0, atol=1e-12)
    assert three.summary["n_pseudo_steps"] == two.summary["n_pseudo_steps"] > 0
    assert three.summary["peak_contact_force_n"] == pytest.approx(two.summary["peak_contact_force_n"], abs=1e-9)


@pytest.mark.parametrize(("name", "stop_s", "start"), [
    ("hose_drogue", 0.02, {"contact_fz": 50.0}),
    ("receiver", 0.6, {"contact_started": 1.0}),
])
def test_the_aar_models_build_for_fmi3_with_the_same_outputs(name: str, stop_s: float,
                                                              start: dict[str, float]) -> None:
    (two,) = build_models(ROOT, [name])
    (three,) = build_models(ROOT, [name], fmi=3)
    md = read_model_description(str(three.fmu_path))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    kw = {"stop_time": stop_s, "output_interval": 2e-3, "output": outputs, "start_values": start}
    r2, r3 = simulate_fmu(str(two.fmu_path), **kw), simulate_fmu(str(three.fmu_path), **kw)
    assert len(outputs) > 8 and len(r3) == len(r2) > 10
    for out in outputs:
        np.testing.assert_array_equal(r3[out], r2[out], err_msg=out)
    assert np.ptp(r3[outputs[0]]) > 0.0  # something moved


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy compile needs CMake")
def test_fmpy_compile_rebuilds_the_fmi3_fmu_from_its_build_description(droptest3: Path, tmp_path: Path) -> None:
    """FMI 3.0 lists the sources in sources/buildDescription.xml only; fmpy compile builds from it."""
    stripped = tmp_path / "droptest_fmi3.fmu"
    with zipfile.ZipFile(droptest3) as archive, zipfile.ZipFile(stripped, "w") as out:
        for name in archive.namelist():
            if not name.startswith("binaries/"):
                out.writestr(name, archive.read(name))
    subprocess.run([sys.executable, "-m", "fmpy", "compile", str(stripped)], check=True, capture_output=True,
                   timeout=600, cwd=tmp_path)
    kw = {"stop_time": 0.2, "output_interval": 1e-3, "start_values": {"F_c": 20.0, "integrator": 1}}
    ours, rebuilt = simulate_fmu(str(droptest3), **kw), simulate_fmu(str(stripped), **kw)
    assert ours["z"][-1] < 0.205
    for name in ("z", "v"):  # another compiler command, the same C: the same numbers to rounding
        np.testing.assert_allclose(rebuilt[name], ours[name], rtol=1e-12, atol=1e-15)
