"""The FMU build chain: clean builds, up-to-date checks, errors, generated code, and a second model."""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.simulation import instantiate_fmu
from fmpy.validation import validate_fmu

from rpsdt_cosim.errors import FmuError
from rpsdt_cosim.fmu import build
from rpsdt_cosim.fmu.build import BuildResult, build_models, ensure_fmu, find_project_root, fmi_platform
from rpsdt_cosim.fmu.codegen import load_model_spec, model_description

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A clean copy of the project's glue, the droptest model and tools/: nothing built yet."""
    root = tmp_path / "project"
    skip = shutil.ignore_patterns("__pycache__", ".*")
    for part in ("common", "droptest"):
        shutil.copytree(ROOT / "models" / part, root / "models" / part, ignore=skip)
    shutil.copytree(ROOT / "tools", root / "tools", ignore=skip)
    return root


def run_tool(root: Path, *args: str) -> subprocess.CompletedProcess[str]:
    # this checkout's package, not whichever is installed (a relative PYTHONPATH would not survive cwd=root)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, str(root / "tools" / "build_fmu.py"), *args], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def test_clean_build_then_up_to_date_then_rebuild_on_change(project: Path) -> None:
    fmu = project / "fmus" / "droptest.fmu"
    first = run_tool(project, "droptest")
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip() == "droptest: built (fmus/droptest.fmu)"
    assert validate_fmu(str(fmu)) == []
    assert (project / "build" / "droptest" / "model_vars.h").is_file()
    stamp, content = fmu.stat().st_mtime_ns, fmu.read_bytes()

    again = run_tool(project)
    assert again.stdout.strip() == "droptest: up to date (fmus/droptest.fmu)"
    assert (fmu.stat().st_mtime_ns, fmu.read_bytes()) == (stamp, content)
    assert build_models(project) == [BuildResult("droptest", fmu, rebuilt=False)]

    model_c = project / "models" / "droptest" / "model.c"
    model_c.write_text(model_c.read_text() + "\n/* a changed source */\n")
    assert run_tool(project).stdout.strip() == "droptest: built (fmus/droptest.fmu)"
    with zipfile.ZipFile(fmu) as zf:
        assert zf.read("sources/model.c").endswith(b"/* a changed source */\n")
        assert zf.read(build.HASH_MEMBER).decode().strip() == build.source_hash(project, "droptest")
    assert build_models(project, force=True)[0].rebuilt

    three = run_tool(project, "droptest", "--fmi", "3")  # the FMI 3.0 variant beside it, its own hash
    assert three.returncode == 0, three.stderr
    assert three.stdout.strip() == "droptest: built (fmus/droptest_fmi3.fmu)"
    assert run_tool(project, "--fmi", "3").stdout.strip() == "droptest: up to date (fmus/droptest_fmi3.fmu)"
    assert read_model_description(str(project / "fmus" / "droptest_fmi3.fmu")).fmiVersion == "3.0"
    assert run_tool(project).stdout.strip() == "droptest: up to date (fmus/droptest.fmu)"


def test_a_compiler_warning_fails_the_build_with_the_compilers_message(project: Path) -> None:
    model_c = project / "models" / "droptest" / "model.c"
    model_c.write_text(model_c.read_text() + "\nstatic void never_called(void) {}\n")
    with pytest.raises(FmuError) as raised:
        build_models(project)
    message = str(raised.value)
    assert "Compiling FMU 'droptest' failed" in message
    assert "never_called" in message and "-Werror" in message
    assert not (project / "fmus" / "droptest.fmu").exists()
    result = run_tool(project)
    assert result.returncode == FmuError.exit_code and "error: Compiling FMU 'droptest' failed" in result.stderr


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ('start = 6.5\n', 'strat = 6.5\n', "unknown key(s) strat"),
        ('vr = 1\n', 'vr = 0\n', "value reference 0 is used by both 'm' and 'c'"),
        ('start = 5.18\n', '', "('c'): start is required for causality 'parameter'"),
        ('unit = "kg"', 'unit = "stone"', "unit 'stone' is unknown"),
        ('depends_on = ["F_c"]', 'depends_on = ["m"]', "output 'a' depends_on 'm', which is not an input"),
        ('causality = "input"\nvariability = "continuous"', 'causality = "input"\nvariability = "fixed"',
         "causality 'input' with variability 'fixed' is not allowed"),
        ('max = 2\n', 'max = 2.5\n', "max of an Integer must be an integer"),
        ('name = "F_c"\n', 'name = "F_c"\ncomputed = true\n', "('F_c'): computed = true is for outputs, locals"),
        ('name = "m"\n', 'name = "m"\nfield = "s->m"\n', "('m'): field must name a ModelState member"),
        ('[model.default_experiment]', '[model.reference]\nstart = { z = 1.0 }\n\n[model.default_experiment]',
         "[model.reference] start: 'z' is not a variable that takes a start value"),
    ],
    ids=["typo", "duplicate-vr", "no-start", "unit", "depends-on", "causality", "integer-bound", "computed-input",
         "bad-field", "reference-start"],
)
def test_a_bad_model_toml_names_the_file_entry_and_key(project: Path, old: str, new: str, expected: str) -> None:
    toml = project / "models" / "droptest" / "model.toml"
    text = toml.read_text()
    assert old in text
    toml.write_text(text.replace(old, new, 1))
    with pytest.raises(FmuError, match=re.escape(expected)) as raised:
        load_model_spec(toml.parent)
    assert str(toml) in str(raised.value)


def test_guid_follows_the_model_description(project: Path) -> None:
    folder = project / "models" / "droptest"
    categories = [("logEvents", "")]
    xml, guid = model_description(load_model_spec(folder), categories)
    assert model_description(load_model_spec(folder), categories) == (xml, guid)  # deterministic
    toml = folder / "model.toml"
    toml.write_text(toml.read_text().replace("start = 0.205", "start = 0.3"))
    assert model_description(load_model_spec(folder), categories)[1] != guid


def test_ensure_fmu_builds_project_fmus_and_passes_others_through(project: Path, tmp_path: Path) -> None:
    fmu = project / "fmus" / "droptest.fmu"
    assert ensure_fmu(fmu) == fmu and validate_fmu(str(fmu)) == []
    stamp = fmu.stat().st_mtime_ns
    assert ensure_fmu(fmu) == fmu and fmu.stat().st_mtime_ns == stamp  # up to date: untouched
    foreign = tmp_path / "elsewhere" / "someone_elses.fmu"
    foreign.parent.mkdir()
    foreign.write_bytes(b"not checked here")
    assert ensure_fmu(foreign) == foreign
    for missing in (tmp_path / "elsewhere" / "missing.fmu", project / "fmus" / "no_such_model.fmu"):
        with pytest.raises(FmuError, match="does not exist, and there is no model source") as raised:
            ensure_fmu(missing)
        assert str(missing) in str(raised.value)


def test_find_project_root_and_unknown_model_names(project: Path, tmp_path: Path) -> None:
    assert find_project_root(project / "models" / "droptest" / "model.c") == project
    assert find_project_root(tmp_path) is None
    with pytest.raises(FmuError, match=r"No model 'nope' in .* \(available: droptest\)"):
        build_models(project, ["nope"])


@pytest.mark.parametrize(
    ("platform", "expected"),
    [("linux", ("linux64", ".so")), ("darwin", ("darwin64", ".dylib")), ("win32", ("win64", ".dll"))],
)
def test_platform_names(monkeypatch: pytest.MonkeyPatch, platform: str, expected: tuple[str, str]) -> None:
    monkeypatch.setattr(sys, "platform", platform)
    assert fmi_platform() == expected


def test_generated_c_header_agrees_with_the_model_description(droptest_fmu: Path) -> None:
    md = read_model_description(str(droptest_fmu))
    with zipfile.ZipFile(droptest_fmu) as zf:
        header = zf.read("sources/model_vars.h").decode()
        names = set(zf.namelist())
    assert dict(re.findall(r"VR_(\w+) = (\d+)", header)) == {v.name: str(v.valueReference) for v in md.modelVariables}
    assert f'#define MODEL_GUID "{md.guid}"' in header
    assert {"sources/buildDescription.xml", "sources/glue.c", "sources/model.c", "sources/model_vars.c",
            "sources/model.toml", f"binaries/{fmi_platform()[0]}/droptest{fmi_platform()[1]}"} <= names


def test_the_fmus_sources_build_elsewhere(droptest_fmu: Path, tmp_path: Path) -> None:
    """sources/ alone (what buildDescription.xml lists) compiles into a working FMI 2.0 library."""
    with zipfile.ZipFile(droptest_fmu) as zf:
        zf.extractall(tmp_path, [n for n in zf.namelist() if n.startswith("sources/")])
    sources = tmp_path / "sources"
    c_files = re.findall(r'<SourceFile name="([^"]+)"', (sources / "buildDescription.xml").read_text())
    assert sorted(c_files) == sorted(p.name for p in sources.glob("*.c"))
    library = tmp_path / "rebuilt.so"
    done = subprocess.run(["cc", *build.CFLAGS, "-fPIC", "-shared", "-o", str(library), *c_files, "-lm"],
                          cwd=sources, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    lib = ctypes.CDLL(str(library))
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert (lib.fmi2GetVersion(), lib.fmi2GetTypesPlatform()) == (b"2.0", b"default")


# ---- a second model, to exercise what the droptest does not use: arrays, Boolean, String -------------

TOY_TOML = '''
[model]
modelIdentifier = "toy"
description = "A model for the build chain's tests: x[i] = gain * i * t, while enabled"

[[variable]]
name = "gain"
vr = 0
type = "Real"
causality = "parameter"
variability = "tunable"
start = 2.0
unit = "m/s"

[[variable]]
name = "enabled"
vr = 1
type = "Boolean"
causality = "input"
variability = "discrete"
start = true

[[variable]]
name = "label"
vr = 2
type = "String"
causality = "parameter"
variability = "fixed"
start = "plain?? ascii"

[[variable]]
name = "x"
vr = 10
count = 3
type = "Real"
causality = "output"
variability = "continuous"
unit = "m"
depends_on = []
'''

TOY_C = r'''
#include "model_api.h"

struct ModelState { double gain, t, x[N_x]; int enabled; char label[32]; };

static fmi2Status step(ModelState *s, double t, double dt, ModelEnv *env) {
    int i;
    (void)t;
    if (s->enabled) s->t += dt;
    for (i = 0; i < N_x; ++i) s->x[i] = s->gain * (i + 1) * s->t;
    model_log(env, fmi2OK, "stepped to %g", s->t);
    return fmi2OK;
}
#include "model_access.h"  /* every get and set, generated from the fields of model.toml */

const ModelDef MODEL_DEF = {.state_size = sizeof(ModelState), .step = step, MODEL_ACCESSORS};
'''


def test_a_second_model_with_arrays_booleans_and_strings(project: Path, tmp_path: Path) -> None:
    toy = project / "models" / "toy"
    toy.mkdir()
    (toy / "model.toml").write_text(TOY_TOML)
    (toy / "model.c").write_text(TOY_C)
    (result,) = build_models(project, ["toy"])
    assert result.rebuilt and validate_fmu(str(result.fmu_path)) == []
    md = read_model_description(str(result.fmu_path))
    assert [(v.name, v.valueReference) for v in md.modelVariables][-3:] == [("x[1]", 10), ("x[2]", 11), ("x[3]", 12)]
    header = (project / "build" / "toy" / "model_vars.h").read_text()
    assert "VR_x = 10," in header and "N_x = 3," in header
    access = (project / "build" / "toy" / "model_access.h").read_text()
    assert "if (IN_ARRAY(vr, VR_x, N_x)) { *value = s->x[vr - VR_x]; return fmi2OK; }" in access
    assert "case VR_enabled: s->enabled = value != 0; return fmi2OK;" in access
    assert not (project / "models" / "toy" / "model_access.h").exists()  # generated into build/ only

    folder = tmp_path / "toy"
    extract(str(result.fmu_path), str(folder))
    messages: list[str] = []
    fmu = instantiate_fmu(str(folder), md, logger=lambda env, name, status, cat, msg: messages.append(msg.decode()))
    try:
        fmu.setupExperiment(startTime=10.0)  # time counts from the start time
        fmu.enterInitializationMode()
        assert fmu.getString([2]) == [b"plain?? ascii"]  # the start value, trigraph-safe
        fmu.setString([2], ["y" * 31])  # label is char[32]: 31 characters and the terminator
        assert fmu.getString([2]) == [b"y" * 31]
        fmu.exitInitializationMode()
        fmu.doStep(10.0, 0.5)
        assert fmu.getReal([10, 11, 12]) == [1.0, 2.0, 3.0]
        fmu.setBoolean([1], [False])
        fmu.setReal([0], [5.0])  # tunable parameter between steps
        fmu.doStep(10.5, 0.25)
        assert fmu.getReal([10, 11, 12]) == [2.5, 5.0, 7.5]
        assert fmu.getBoolean([1]) == [False]
        with pytest.raises(FMICallException):
            fmu.setString([2], ["late"])  # a fixed parameter, after initialization
        assert "value reference 2 (label, causality 'parameter', variability 'fixed') cannot be set" in messages[-1]
        with pytest.raises(FMICallException):
            fmu.getReal([13])
        assert "unknown value reference 13 (valid: 0..2, 10..12)" in messages[-1]
        fmu.reset()
        with pytest.raises(FMICallException):
            fmu.setString([2], ["x" * 32])
        assert "string of 32 characters does not fit (at most 31)" in messages[-2]  # then the glue's line
    finally:
        fmu.freeInstance()


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy compile needs CMake")
def test_fmpy_compile_rebuilds_our_fmu_from_its_sources(tmp_path: Path, droptest_fmu: Path) -> None:
    """The modelDescription lists the C files of sources/ (FMI 2.0 SourceFiles), so an FMI tool rebuilds the
    binary from the FMU alone: with the binary removed, ``fmpy compile`` builds one that gives the same run."""
    import fmpy

    md = read_model_description(str(droptest_fmu))
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    with zipfile.ZipFile(droptest_fmu) as archive:
        names = archive.namelist()
        c_files = [n[len("sources/"):] for n in names if n.startswith("sources/") and n.endswith(".c")]
        assert sorted(files) == sorted(c_files)
        stripped = tmp_path / "droptest.fmu"
        with zipfile.ZipFile(stripped, "w") as out:
            for name in names:
                if not name.startswith("binaries/"):
                    out.writestr(name, archive.read(name))
    subprocess.run([sys.executable, "-m", "fmpy", "compile", str(stripped)], check=True, capture_output=True,
                   timeout=600, cwd=tmp_path)
    start = {"F_c": 20.0, "integrator": 1}
    ours = fmpy.simulate_fmu(str(droptest_fmu), stop_time=0.2, output_interval=1e-3, start_values=start)
    rebuilt = fmpy.simulate_fmu(str(stripped), stop_time=0.2, output_interval=1e-3, start_values=start)
    assert ours["z"][-1] < 0.205  # the plate fell
    for name in ("z", "v"):  # another compiler command, the same C: the same numbers to rounding
        np.testing.assert_allclose(rebuilt[name], ours[name], rtol=1e-12, atol=1e-15)
