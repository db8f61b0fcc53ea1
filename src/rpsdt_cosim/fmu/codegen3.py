"""The FMI 3.0 ``modelDescription.xml`` of a model, from the same ``model.toml`` as the FMI 2.0 one.

The FMI 3.0 build (``tools/build_fmu.py --fmi 3``) compiles the same C model with ``glue3.c`` over
the FMI 2.0 core, so the description maps this project's four types onto FMI 3.0's: Real -> Float64,
Integer -> Int32 (the core's ``int``), Boolean -> Boolean, String -> String; an array of ``count``
stays ``count`` scalars ``name[1]..name[count]`` (flat naming), as in the FMI 2.0 build, so value
references and names are the same in both. Variables are written in the order of model.toml, and
dependencies are value references (FMI 3.0), not indices as in FMI 2.0.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from rpsdt_cosim.fmu.codegen import ModelSpec, Variable, _num, _start_text, add_units_categories_experiment

_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def description_xml3(spec: ModelSpec, categories: list[tuple[str, str]], token: str) -> str:
    """The FMI 3.0 model description text, with ``token`` as the ``instantiationToken``."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": spec.identifier, "instantiationToken": token,
        "description": spec.description, "author": spec.author, "version": spec.version,
        "generationTool": "rpsdt-cosim (rpsdt_cosim.fmu.build, FMI 3.0)", "variableNamingConvention": "flat"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.identifier, "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false"})
    add_units_categories_experiment(root, spec, categories)
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": str(time_value_reference(spec)),
                                         "causality": "independent", "variability": "continuous",
                                         "description": "Simulation time"})
    for v in spec.variables:
        _variable(variables, v)
    structure = ET.SubElement(root, "ModelStructure")
    for v in spec.variables:
        if v.causality == "output":
            ET.SubElement(structure, "Output", _dependencies(spec, v))
    for v in spec.variables:
        if v.causality == "calculatedParameter" or (v.causality == "output" and v.initial in ("approx", "calculated")):
            ET.SubElement(structure, "InitialUnknown", {"valueReference": str(v.vr)})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def time_value_reference(spec: ModelSpec) -> int:
    """The value reference of FMI 3.0's independent variable, time: the first free one after the model's.

    glue3.c answers it from the core's clock (``MODEL_TIME_VR`` in model_vars.h); no model variable holds it.
    """
    return max(v.vr for v in spec.variables) + 1


def _variable(parent: ET.Element, v: Variable) -> None:
    attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
             "causality": v.causality, "variability": v.variability}
    if not v.description:
        del attrs["description"]
    if v.initial_given and v.initial is not None:
        attrs["initial"] = v.initial
    if v.unit is not None:
        attrs["unit"] = v.unit
    for key, bound in (("min", v.min), ("max", v.max)):
        if bound is not None:
            attrs[key] = _num(bound) if v.type == "Real" else str(int(bound))
    if v.start is not None and v.type != "String":
        attrs["start"] = _start_text(v.start)
    element = ET.SubElement(parent, _TYPES[v.type], attrs)
    if v.start is not None and v.type == "String":  # FMI 3.0 strings carry their start in an element
        ET.SubElement(element, "Start", {"value": str(v.start)})


def _dependencies(spec: ModelSpec, v: Variable) -> dict[str, str]:
    attrs = {"valueReference": str(v.vr)}
    if v.depends_on is not None:
        deps = [str(u.vr) for u in spec.variables if u.causality == "input"
                and (u.name in v.depends_on or u.name.split("[")[0] in v.depends_on)]
        attrs["dependencies"] = " ".join(deps)
        if deps:
            attrs["dependenciesKind"] = " ".join(["dependent"] * len(deps))
    return attrs
