"""Build the FMI 3.0 test model ``types3.c`` into an FMU (tests only; nothing here ships in fmus/).

The model description is written here, next to the C code it describes; ``variable_step`` sets the
model's ``canHandleVariableCommunicationStepSize``, so the tests can build the variant that refuses
variable steps from the same source. The C code is compiled against the FMI 3.0 headers installed
with FMPy (``fmpy/c-code``), so the build needs nothing from outside the project and its dependencies.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import zipfile
from pathlib import Path

import fmpy

from rpsdt_cosim.fmu.describe import fmi3_platform

SOURCES = (Path(__file__).with_name("types3.c"), Path(__file__).with_name("types3_unsupported.c"))
TOKEN = "{types3-0001}"

_VARIABLES = """
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float32 name="k" valueReference="1" causality="parameter" variability="tunable" start="2" min="-100" max="100"
             description="gain of x' = k u"/>
    <Int8 name="n0" valueReference="2" causality="parameter" variability="fixed" start="-3" min="-100" max="100"/>
    <UInt64 name="big" valueReference="3" causality="parameter" variability="fixed" start="10000000000"/>
    <Boolean name="flag" valueReference="4" causality="parameter" variability="fixed" start="false"/>
    <Float64 name="gains" valueReference="5" causality="parameter" variability="fixed" start="1 2 3">
      <Dimension start="3"/>
    </Float64>
    <String name="label" valueReference="6" causality="parameter" variability="fixed"><Start value="abc"/></String>
    <Enumeration name="mode" valueReference="7" declaredType="Mode" causality="parameter" variability="fixed"
                 start="1"/>
    <Binary name="blob" valueReference="8" causality="parameter" variability="fixed"><Start value="0a0b"/></Binary>
    <Float64 name="t_end" valueReference="9" causality="parameter" variability="fixed" start="1e9" unit="s"/>
    <Float64 name="y0" valueReference="10" causality="parameter" variability="fixed" start="1"/>
    <Float32 name="u" valueReference="20" causality="input" start="0"/>
    <Int32 name="ui" valueReference="21" causality="input" start="0"/>
    <Boolean name="ub" valueReference="22" causality="input" start="false"/>
    <Float64 name="uv" valueReference="23" causality="input" start="0 0"><Dimension start="2"/></Float64>
    <Float64 name="fz" valueReference="24" causality="input" start="0" unit="N"/>
    <Float32 name="y" valueReference="30" causality="output"/>
    <Int32 name="yi" valueReference="31" causality="output" variability="discrete"/>
    <Boolean name="yb" valueReference="32" causality="output" variability="discrete"/>
    <Float64 name="yv" valueReference="33" causality="output"><Dimension start="3"/></Float64>
    <Float64 name="z" valueReference="34" causality="output" unit="m"/>
    <Float64 name="echo" valueReference="35" causality="output"/>
    <UInt64 name="big_out" valueReference="36" causality="output" variability="discrete"/>
    <Int32 name="code" valueReference="37" causality="output" variability="discrete"/>
"""
_OUTPUTS = (30, 31, 32, 33, 34, 35, 36, 37)


def model_description(variable_step: bool) -> str:
    outputs = "\n".join(f'    <Output valueReference="{vr}"/>' for vr in _OUTPUTS)
    unknowns = "\n".join(f'    <InitialUnknown valueReference="{vr}"/>' for vr in _OUTPUTS)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Types3" instantiationToken="{TOKEN}"
    generationTool="rpsdt-cosim tests" description="every FMI 3.0 type the master maps (tests only)">
  <CoSimulation modelIdentifier="types3" canHandleVariableCommunicationStepSize="{str(variable_step).lower()}"
      canGetAndSetFMUState="true"/>
  <UnitDefinitions><Unit name="s"/><Unit name="N"/><Unit name="m"/></UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Mode"><Item name="slow" value="1"/><Item name="fast" value="2"/></EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>{_VARIABLES}  </ModelVariables>
  <ModelStructure>
{outputs}
{unknowns}
  </ModelStructure>
</fmiModelDescription>
"""


def build_types3(out_dir: Path, variable_step: bool = True) -> Path:
    """Compile ``types3.c`` (and the refusing rest of the API) into ``out_dir/Types3[_fixed].fmu``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    name = "Types3" if variable_step else "Types3_fixed"
    library = out_dir / f"{name}.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    cc = shlex.split(os.environ.get("CC", "cc"))
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter", "-fPIC", "-shared"]
    subprocess.run([*cc, *flags, f"-I{headers}", *map(str, SOURCES), "-o", str(library)],
                   check=True, capture_output=True, timeout=120)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", model_description(variable_step))
        archive.write(library, f"binaries/{fmi3_platform()}/types3.so")
    return fmu
